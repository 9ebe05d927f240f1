//! Regression tests of the reliability pass (issue 22): ids that name files, stale cohort
//! files, bounded sizes, closed pipes, a folder that holds one run, readings the model cannot
//! meet, corrupted models, summaries that cannot resolve the waveform. Each failed on the main
//! branch before its fix; the stopped and resumed runs are in `resume.rs`.

mod common;

use std::io::Read as _;
use std::path::Path;
use std::process::Stdio;

use common::{QUICK, command, hemopinn, read_json, stderr, stdout, tmp};

/// Writes the default patient file with each `(line, replacement)` applied once.
fn patient_with(path: &Path, edits: &[(&str, &str)]) {
    let mut text = include_str!("../models/patients/default.toml").to_string();
    for (line, replacement) in edits {
        text = text.replacen(line, replacement, 1);
    }
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// Writes the default patient file with another id.
fn patient_with_id(path: &Path, id: &str) {
    patient_with(path, &[("id = \"default\"", &format!("id = {id:?}"))]);
}

#[test]
fn ids_must_name_a_file_inside_the_output_and_be_unique_in_a_cohort() {
    let dir = tmp("ids");
    let escaping = dir.join("escaping.toml");
    patient_with_id(&escaping, "../../escaped_subject");
    let out = dir.join("run");
    let o = hemopinn(&[
        "invert",
        "--patient",
        escaping.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("patient id \"../../escaped_subject\""),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let cohort = dir.join("cohort");
    patient_with_id(&cohort.join("patients/a.toml"), "twin");
    patient_with_id(&cohort.join("patients/b.toml"), "twin");
    let report = dir.join("report");
    let o = hemopinn(&[
        "validate",
        "--cohort",
        cohort.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(
        !o.status.success() && err.contains("\"twin\" is also the id of") && err.contains("a.toml"),
        "{err}"
    );
    assert!(!report.exists());
}

#[test]
fn cohort_generate_refuses_a_folder_holding_another_cohort() {
    let dir = tmp("stale-cohort");
    let stale = dir.join("patients/subject_003.toml");
    patient_with_id(&stale, "subject_003");
    let out = dir.to_str().unwrap();
    let o = hemopinn(&["cohort", "generate", "--n", "1", "--out", out]);
    assert!(!o.status.success() && stderr(&o).contains("--force"), "{}", stderr(&o));
    assert!(stale.exists());
    let o = hemopinn(&["cohort", "generate", "--n", "1", "--out", out, "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stale.exists(), "a subject of the old cohort was left");
    assert!(dir.join("patients/subject_001.toml").exists());
    // Each subject's radial waveform is written beside it, and its patient file names it.
    let text = std::fs::read_to_string(dir.join("patients/subject_001.toml")).unwrap();
    assert!(text.contains("file = \"subject_001_radial.csv\""), "{text}");
    let csv = std::fs::read_to_string(dir.join("patients/subject_001_radial.csv")).unwrap();
    assert!(csv.starts_with("time_s,pressure_mmhg\n") && csv.lines().count() == 1 + 1024);
    // A clinical run on it uses the cuff alone by default and says the waveform was left out;
    // with --radial it fits the waveform, and the frozen model's card says how well.
    let patient = dir.join("patients/subject_001.toml");
    let card_of = |run: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "invert",
            "--patient",
            patient.to_str().unwrap(),
            "--mode",
            "clinical",
            "--iters",
            "2",
            "--refine-points",
            "0",
            "--out",
            run.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = hemopinn(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let model = std::fs::read_to_string(run.join("model.json")).unwrap();
        let card: serde_json::Value = serde_json::from_str(&model).unwrap();
        (card["card"]["radial"].clone(), stderr(&o))
    };
    let (radial, err) = card_of(&dir.join("run-cuff"), &[]);
    assert!(radial.is_null(), "the default fitted the waveform: {radial}");
    assert!(
        err.contains("radial waveform is not used") && err.contains("--radial"),
        "{err}"
    );
    let (radial, _) = card_of(&dir.join("run"), &["--radial"]);
    assert_eq!(radial["sd_mmhg"], 2.0, "{radial}");
    assert!(radial["rms_mmhg"].as_f64().unwrap() > 0.0, "{radial}");
}

#[test]
fn a_radial_waveform_that_cannot_be_a_recording_is_refused_naming_the_sample() {
    let dir = tmp("bad-waveform");
    let patient = dir.join("p.toml");
    patient_with(
        &patient,
        &[(
            "cuff_dbp_mmhg = 80.0",
            "cuff_dbp_mmhg = 80.0\n\n[radial_waveform]\nfile = \"p.csv\"",
        )],
    );
    // 2 s at 100 Hz with samples 50-59 missing.
    let mut csv = String::from("time_s,pressure_mmhg\n");
    for k in (0..200).filter(|k| !(50..60).contains(k)) {
        let t = k as f64 / 100.0;
        csv.push_str(&format!("{t},{}\n", 100.0 + 20.0 * (6.0 * t).sin()));
    }
    std::fs::write(dir.join("p.csv"), csv).unwrap();
    let out = dir.join("run");
    let o = hemopinn(&[
        "invert",
        "--patient",
        patient.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(
        !o.status.success() && err.contains("gap") && err.contains("sample 51"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written for a refused patient");
    // A recording shorter than one beat (HR 68: 0.882 s).
    let short: String = std::iter::once("time_s,pressure_mmhg\n".to_string())
        .chain((0..80).map(|k| format!("{},{}\n", k as f64 / 100.0, 100.0 + (k % 7) as f64)))
        .collect();
    std::fs::write(dir.join("p.csv"), short).unwrap();
    let o = hemopinn(&[
        "invert",
        "--patient",
        patient.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(
        !o.status.success() && err.contains("less than one heart period"),
        "{err}"
    );
}

#[test]
fn size_arguments_are_bounded() {
    let out = tmp("bounds");
    let dir = out.to_str().unwrap();
    let model = "models/reference/tiny/model.safetensors";
    let cases: [(&[&str], &str); 7] = [
        (
            &["invert", "--interior-points", "1000000000", "--out", dir],
            "interior_points",
        ),
        (
            &["validate", "--cohort", dir, "--jobs", "1000000", "--out", dir],
            "--jobs",
        ),
        (
            &["simulate", "--tree", "boileau_ibif", "--dx-max-mm", "1e9", "--out", dir],
            "dx_max_m",
        ),
        (
            &[
                "simulate",
                "--tree",
                "boileau_ibif",
                "--samples",
                "1000000000",
                "--out",
                dir,
            ],
            "samples_per_cycle",
        ),
        (&["impedance", "--harmonics", "100000000", "--out", dir], "--harmonics"),
        (
            &[
                "eval",
                "--model",
                model,
                "--vessel",
                "1",
                "--grid",
                "--samples",
                "1000000000",
            ],
            "--samples",
        ),
        // Eight samples put the SV at a third of the true one: the summary refuses them.
        (
            &["eval", "--model", model, "--summary", "--samples", "8"],
            "at least 100 samples",
        ),
    ];
    for (args, needle) in cases {
        let o = hemopinn(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    assert!(!out.exists(), "nothing is written on failure");
}

#[test]
fn a_closed_pipe_ends_eval_quietly() {
    let mut child = command(&[
        "eval",
        "--model",
        "models/reference/tiny/model.safetensors",
        "--vessel",
        "1",
        "--grid",
        "--samples",
        "2000",
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let mut first = [0u8; 16];
    child.stdout.as_mut().unwrap().read_exact(&mut first).unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(first.starts_with(b"vessel_id"));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn a_run_folder_holds_one_run() {
    let dir = tmp("one-run");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["invert", "--out", out.to_str().unwrap()];
        args.extend(QUICK);
        args.extend(extra);
        hemopinn(&args)
    };
    assert!(run(&a, &[]).status.success());
    // Another run into the same folder is refused, and replaces it only with --force.
    let o = run(&a, &["--seed", "3"]);
    assert!(!o.status.success() && stderr(&o).contains("holds another run") && stderr(&o).contains("--force"));
    assert_eq!(read_json(&a.join("summary.json"))["pinn"]["settings"]["seed"], 1);
    let o = run(&a, &["--seed", "3", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = read_json(&a.join("summary.json"));
    assert_eq!(s["pinn"]["settings"]["seed"], 3);
    assert_eq!(s["run_id"], read_json(&a.join("checkpoint.json"))["run_id"]);
    // A summary of one run beside the checkpoint of another is never exported.
    assert!(run(&b, &[]).status.success());
    std::fs::copy(a.join("summary.json"), b.join("summary.json")).unwrap();
    let o = hemopinn(&[
        "export",
        "--run",
        b.to_str().unwrap(),
        "--out",
        dir.join("m").to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("belong to different runs"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_reading_the_model_cannot_meet_is_a_warning_with_the_misfit() {
    let dir = tmp("unreachable");
    let patient = dir.join("p.toml");
    patient_with(
        &patient,
        &[
            ("cuff_sbp_mmhg = 128.0", "cuff_sbp_mmhg = 260.0"),
            ("cuff_dbp_mmhg = 80.0", "cuff_dbp_mmhg = 30.0"),
        ],
    );
    let out = dir.join("run");
    // Validation mode: lambda_u alone (the clinical-mode warning is in tests/cli.rs).
    let o = hemopinn(&[
        "invert",
        "--method",
        "classical",
        "--mode",
        "validation",
        "--patient",
        patient.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("WARNING: the answer leaves the cuff reading"),
        "{}",
        stdout(&o)
    );
    let misfit = read_json(&out.join("summary.json"))["cuff_misfit_mmhg"]
        .as_f64()
        .unwrap();
    assert!(misfit > 20.0, "misfit {misfit}");
}

#[test]
fn a_corrupted_model_is_refused_not_evaluated() {
    let dir = tmp("corrupt");
    std::fs::create_dir_all(&dir).unwrap();
    let mut bytes = std::fs::read("models/reference/tiny/model.safetensors").unwrap();
    let end = bytes.len();
    for b in &mut bytes[end - 48..] {
        *b = !*b;
    }
    let model = dir.join("model.safetensors");
    std::fs::write(&model, bytes).unwrap();
    let o = hemopinn(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--vessel",
        "1",
        "--x",
        "0",
        "--t",
        "0",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("content hash"),
        "{}",
        stderr(&o)
    );
    assert!(o.stdout.is_empty());
}
