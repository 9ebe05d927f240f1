//! Regression tests of the reliability pass (issue 22): stopped and resumed runs, ids that
//! name files, stale cohort files, bounded sizes, closed pipes, summaries that cannot resolve
//! the waveform. Each failed on the main branch before its fix.

mod common;

use std::io::Read as _;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{command, hemopinn, read_json, tmp};

/// A short PINN schedule on the smallest design (8 interior points per vessel), in
/// validation mode (no posterior solves at its end).
const QUICK: [&str; 8] = [
    "--mode",
    "validation",
    "--rprop",
    "2",
    "--iters",
    "4",
    "--interior-points",
    "8",
];

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Waits until `dir/checkpoint.json` records at least `iteration` iterations.
fn wait_for_checkpoint(dir: &Path, iteration: u64) {
    let start = Instant::now();
    loop {
        let done = std::fs::read_to_string(dir.join("checkpoint.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|c| c["iteration"].as_u64());
        if done.is_some_and(|d| d >= iteration) {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no checkpoint in {}",
            dir.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn sigterm_checkpoints_the_run_and_exits_non_zero() {
    let out = tmp("sigterm");
    let dir = out.to_str().unwrap();
    let mut child = command(&[
        "invert",
        "--mode",
        "validation",
        "--rprop",
        "2",
        "--iters",
        "100000",
        "--interior-points",
        "8",
        "--checkpoint-every",
        "1",
        "--out",
        dir,
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    wait_for_checkpoint(&out, 3);
    // SAFETY: signalling our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let status = child.wait().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted after") && err.contains("--resume"), "{err}");
    assert!(!out.join("summary.json").exists());
    let c = read_json(&out.join("checkpoint.json"));
    let done = c["iteration"].as_u64().unwrap();
    assert!(done >= 3 && c["records"].as_array().unwrap().len() as u64 == done);
    // Resumed with a budget just above what is done, it finishes.
    let iters = (done - 2 + 1).to_string();
    let o = hemopinn(&["invert", "--resume", dir, "--iters", &iters]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&out.join("summary.json"))["pinn"]["iterations"], done + 1);
}

#[test]
fn resume_keeps_the_saved_schedule_and_finishes_a_run_stopped_before_its_summary() {
    let out = tmp("resume-schedule");
    let dir = out.to_str().unwrap();
    let mut args = vec!["invert", "--out", dir];
    args.extend(QUICK);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let finished = read_json(&out.join("summary.json"));
    assert_eq!(finished["pinn"]["iterations"], 6);
    // A run stopped after 3 of its 6 iterations (the checkpoint of that moment).
    let mut c = read_json(&out.join("checkpoint.json"));
    c["iteration"] = 3.into();
    c["records"].as_array_mut().unwrap().truncate(3);
    std::fs::write(out.join("checkpoint.json"), c.to_string()).unwrap();
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("3 of 6 iterations done (2 Rprop + 4 SSBroyden2, its own schedule)"),
        "{}",
        stdout(&o)
    );
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["pinn"]["iterations"], 6);
    assert_eq!(s["pinn"]["schedule"]["ssbroyden"], 4);
    // Wall time: this invocation's, and all invocations' (the first one's three iterations
    // included).
    let (this, total) = (
        s["wall_time_s"].as_f64().unwrap(),
        s["total_wall_time_s"].as_f64().unwrap(),
    );
    let first = c["records"][2]["wall_s"].as_f64().unwrap();
    assert!(
        total >= this + first - 1e-9 && first > 0.0,
        "{this} + {first} vs {total}"
    );
    // A kill between the last checkpoint and the summary: the run is finished, not trained on.
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("finishing it"), "{}", stdout(&o));
    let again = read_json(&out.join("summary.json"));
    assert_eq!(again["pinn"]["iterations"], 6);
    assert_eq!(again["clinical"]["co_l_min"], s["clinical"]["co_l_min"]);
    let o = hemopinn(&["export", "--run", dir, "--out", out.join("exported").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Finished with its summary: nothing to do unless more is asked for; never fewer than done.
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(!o.status.success() && stderr(&o).contains("has finished") && stderr(&o).contains("--iters"));
    let o = hemopinn(&["invert", "--resume", dir, "--iters", "1"]);
    assert!(
        !o.status.success() && stderr(&o).contains("fewer than the 4"),
        "{}",
        stderr(&o)
    );
}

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

/// The folder's files: every one complete (a JSON file parses, the checkpoint's records match
/// its iteration count), and no temporary left once a run has finished.
fn assert_no_half_written_file(dir: &Path, finished: bool) {
    for e in std::fs::read_dir(dir).unwrap().filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            assert!(!finished, "temporary {name} left after the run finished");
            continue;
        }
        if name.ends_with(".json") {
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap())
                .unwrap_or_else(|err| panic!("{name} is not complete JSON: {err}"));
            if name == "checkpoint.json" {
                assert_eq!(
                    v["records"].as_array().unwrap().len() as u64,
                    v["iteration"].as_u64().unwrap()
                );
            }
        }
    }
}

#[test]
fn a_run_killed_at_random_points_resumes_to_the_uninterrupted_answer() {
    // Validation mode, whose resume difference RESUME_CO_TOLERANCE documents; from the
    // pre-trained network (no Rprop) with a redraw, and so a projection of lambda_u, every 10
    // iterations, so that the kills fall inside segments whose fields the next projection reads.
    let schedule = [
        "--mode",
        "validation",
        "--iters",
        "40",
        "--redraw-every",
        "10",
        "--all-iters",
        "--interior-points",
        "8",
        "--checkpoint-every",
        "1",
    ];
    let reference = tmp("kill-reference");
    let mut args = vec!["invert", "--out", reference.to_str().unwrap()];
    args.extend(schedule);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = read_json(&reference.join("summary.json"));
    // Kill points from a fixed seed (an LCG): after 1 to 8 iterations of each invocation.
    let mut state: u64 = 22;
    let mut next_kill = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        1 + (state >> 33) % 8
    };
    let out = tmp("kill");
    let dir = out.to_str().unwrap();
    let mut kills = 0;
    for attempt in 0..3 {
        let args = if attempt == 0 {
            let mut a = vec!["invert", "--out", dir];
            a.extend(schedule);
            a
        } else {
            vec!["invert", "--resume", dir, "--checkpoint-every", "1"]
        };
        let before = std::fs::read_to_string(out.join("checkpoint.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .map_or(0, |c| c["iteration"].as_u64().unwrap());
        let mut child = command(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        wait_for_checkpoint(&out, before + next_kill());
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        assert_no_half_written_file(&out, false);
    }
    let o = hemopinn(&["invert", "--resume", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_no_half_written_file(&out, true);
    let got = read_json(&out.join("summary.json"));
    assert_eq!(kills, 3);
    assert_eq!(got["pinn"]["iterations"], want["pinn"]["iterations"]);
    assert_eq!(got["pinn"]["settings"], want["pinn"]["settings"]);
    // Each resume restarts the optimisers' state (docs/optimisers.md), so the iterates differ
    // from the uninterrupted run's; the answer agrees to the documented resume difference.
    let (a, b) = (
        got["clinical"]["co_l_min"].as_f64().unwrap(),
        want["clinical"]["co_l_min"].as_f64().unwrap(),
    );
    eprintln!(
        "CO {a} after three kills, {b} uninterrupted: {:.3}%",
        100.0 * (a / b - 1.0)
    );
    assert!(
        (a - b).abs() <= RESUME_CO_TOLERANCE * b,
        "CO {a} after kills, {b} uninterrupted"
    );
}

/// Largest accepted relative CO difference between a run killed and resumed three times and
/// the same run uninterrupted, on the 40-iteration schedule above (docs/optimisers.md;
/// measured: 0.18%; 0.027% on session 13's 44-iteration schedule from a Xavier draw, whose one
/// projection came before the first kill).
const RESUME_CO_TOLERANCE: f64 = 0.02;
