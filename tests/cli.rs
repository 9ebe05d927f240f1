//! End-to-end checks of the `hemopinn` command line.

mod common;

use common::{hemopinn, tmp};

#[test]
fn simulate_default_patient_writes_outputs() {
    let out = tmp("sim");
    let o = hemopinn(&["simulate", "--tree", "reymond8", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["patient"]["id"], "default");
    let co = summary["metrics"]["co_l_min"].as_f64().unwrap();
    assert!(co > 3.0 && co < 8.0, "CO {co}");
    assert!(std::fs::metadata(out.join("pressure_flow.png")).unwrap().len() > 10_000);
    let csv = std::fs::read_to_string(out.join("waveforms.csv")).unwrap();
    assert!(csv.starts_with("vessel_id,vessel_name,site,xi,t_s,p_mmhg,q_ml_s,u_m_s,a_m2"));
    assert_eq!(
        summary["solver"]["junction_pressure"], "static",
        "the summary carries its settings"
    );
    // Total-pressure junctions: the option reaches the solver and moves the cuff reading.
    let total = tmp("sim_total");
    let o = hemopinn(&[
        "simulate",
        "--tree",
        "reymond8",
        "--junction-pressure",
        "total",
        "--out",
        total.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let other: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(total.join("summary.json")).unwrap()).unwrap();
    assert_eq!(other["solver"]["junction_pressure"], "total");
    let sbp = |s: &serde_json::Value| s["metrics"]["cuff"]["sbp_mmhg"].as_f64().unwrap();
    let moved = sbp(&other) - sbp(&summary);
    assert!(
        moved.abs() > 0.05 && moved.abs() < 3.0,
        "cuff SBP moved by {moved} mmHg"
    );
}

#[test]
fn bad_patient_file_is_a_clear_error() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("p.toml");
    std::fs::write(
        &f,
        "schema_version = 1\nid = \"x\"\nage_years = 40.0\nsex = \"male\"\nheight_m = 1.8\nheart_rate_bpm = 20.0\n\
         cfpwv_m_s = 8.0\ncuff_sbp_mmhg = 120.0\ncuff_dbp_mmhg = 80.0\n",
    )
    .unwrap();
    let o = hemopinn(&[
        "simulate",
        "--patient",
        f.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("heart_rate_bpm") && err.contains("[30, 220]"), "{err}");
    assert!(!dir.join("o/summary.json").exists(), "no output on error");
}

#[test]
fn cohort_generate_writes_patients_table_and_plot() {
    let generate = |cuff_error_sd: &'static str, out: &std::path::Path| {
        hemopinn(&[
            "cohort",
            "generate",
            "--n",
            "2",
            "--seed",
            "5",
            "--cuff-error-sd",
            cuff_error_sd,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let out = tmp("cohort");
    let o = generate("0", &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("cohort.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",ok,")));
    for id in ["subject_001", "subject_002"] {
        let p = hemopinn_models::patient::Patient::load(&out.join(format!("patients/{id}.toml"))).unwrap();
        assert!(p.known.unwrap().co_l_min.is_some());
    }
    assert!(out.join("pairplot.png").exists());
    // The same cohort with a seeded device error: the same subjects and truth, each reading
    // moved by the error cohort.csv lists.
    let noisy = tmp("cohort-noisy");
    let o = generate("5", &noisy);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(noisy.join("cohort.csv")).unwrap();
    let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (row, id) in rows.lines().skip(1).zip(["subject_001", "subject_002"]) {
        let f: Vec<&str> = row.split(',').collect();
        let error = |name: &str| f[col(name)].parse::<f64>().unwrap();
        let load = |dir: &std::path::Path| {
            hemopinn_models::patient::Patient::load(&dir.join(format!("patients/{id}.toml"))).unwrap()
        };
        let (clean, moved) = (load(&out), load(&noisy));
        // The truth but lambda_RT, which is relative to the prior the reading implies.
        let (c, m) = (clean.known.as_ref().unwrap(), moved.known.as_ref().unwrap());
        assert_eq!(
            (c.co_l_min, c.csbp_mmhg, c.lambda_ct),
            (m.co_l_min, m.csbp_mmhg, m.lambda_ct)
        );
        let map = |p: &hemopinn_models::patient::Patient| p.cuff_map_mmhg();
        let rt = m.lambda_rt.unwrap() / c.lambda_rt.unwrap();
        assert!((rt - map(&clean) / map(&moved)).abs() < 1e-9, "{rt}");
        let (es, ed) = (error("cuff_error_sbp_mmhg"), error("cuff_error_dbp_mmhg"));
        assert!(es != 0.0 && ed != 0.0 && es.abs() < 25.0 && ed.abs() < 25.0, "{row}");
        assert!((moved.cuff_sbp_mmhg - clean.cuff_sbp_mmhg - es).abs() < 0.006, "{row}");
        assert!((moved.cuff_dbp_mmhg - clean.cuff_dbp_mmhg - ed).abs() < 0.006, "{row}");
    }
    let bad = tmp("cohort-bad-sd");
    let o = generate("20", &bad);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--cuff-error-sd") && err.contains("between 0"),
        "{err}"
    );
    assert!(!bad.join("cohort.csv").exists(), "no output on error");
}

#[test]
fn invert_writes_outputs_checkpoints_and_resumes() {
    let out = tmp("invert");
    let dir = out.to_str().unwrap();
    // From a Xavier draw: six iterations from it are no solution of the equations.
    let o = hemopinn(&[
        "invert",
        "--init",
        "xavier",
        "--rprop",
        "3",
        "--iters",
        "3",
        "--checkpoint-every",
        "2",
        "--out",
        dir,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("iteration 0: loss") && stdout.contains("momentum"),
        "{stdout}"
    );
    for f in [
        "summary.json",
        "history.csv",
        "waveforms.csv",
        "convergence.png",
        "waveforms.png",
        "checkpoint.json",
        "report.html",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The report page stands alone: both figures inline, every check with its figure, the
    // verdict (six iterations from a Xavier draw are not trusted).
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(page.matches("data:image/png;base64,").count(), 2, "two figures inline");
    assert!(
        page.contains("forward re-solve") && page.contains("NOT TRUSTED"),
        "{page}"
    );
    assert!(
        !page.contains("src=\"http") && !page.contains("<script"),
        "no external resource"
    );
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(f)).unwrap()).unwrap()
    };
    let s = read("summary.json");
    assert_eq!(s["pinn"]["iterations"], 6);
    // The default patient has no known Windkessels: a real patient, inverted in clinical mode.
    assert_eq!(s["mode"], "clinical");
    assert!(
        stdout.contains("mode clinical: the Windkessels are unknown"),
        "{stdout}"
    );
    let co = s["clinical"]["co_l_min"].as_f64().unwrap();
    assert!(s["uncertainty"]["co_l_min"]["low"].as_f64().unwrap() < co);
    assert!(co > 0.5 && co < 15.0, "CO {co}");
    for term in [
        "momentum",
        "continuity",
        "mass",
        "pressure",
        "windkessel",
        "inlet",
        "cuff",
        "total",
    ] {
        assert!(s["pinn"]["loss"][term].as_f64().unwrap().is_finite(), "{term}");
    }
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 7);
    // Six iterations are no solution of the equations: the physics check says so, loudly, and
    // the re-solve's traces are written; `simulate --from-run` runs the inferred patient.
    assert_eq!(s["pinn"]["trusted"], false);
    assert_eq!(s["pinn"]["physics_check"]["passed"], false);
    assert!(stdout.contains("WARNING: physics check failed"), "{stdout}");
    let resolve = std::fs::read_to_string(out.join("resolve.csv")).unwrap();
    assert!(resolve.starts_with("site,t_s,p_forward_mmhg,p_pinn_mmhg") && resolve.contains("\nradial,"));
    let sim = tmp("simulate-from-run");
    let o = hemopinn(&["simulate", "--from-run", dir, "--out", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let simulated: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("summary.json")).unwrap()).unwrap();
    let (co_sim, co_run) = (simulated["metrics"]["co_l_min"].as_f64().unwrap(), co);
    assert!(
        (co_sim - co_run).abs() < 1e-3 * co_run,
        "simulate {co_sim} vs run {co_run}"
    );
    let resolved = s["pinn"]["physics_check"]["resolve"]["csbp_mmhg"].as_f64().unwrap();
    let simulated_csbp = simulated["metrics"]["central"]["sbp_mmhg"].as_f64().unwrap();
    assert!(
        (simulated_csbp - resolved).abs() < 1e-6,
        "{simulated_csbp} vs {resolved}"
    );
    // The run exported itself; exporting again elsewhere gives the same bytes.
    let again = tmp("export-again");
    let o = hemopinn(&["export", "--run", dir, "--out", again.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["model.safetensors", "model.onnx", "model.f64.onnx", "model.json"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
    // The candle runtime evaluates the exported model.
    let model = out.join("model.safetensors");
    let m = model.to_str().unwrap();
    let o = hemopinn(&["eval", "--model", m, "--summary"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(e["co_root_flow_l_min"].as_f64().unwrap() > 0.0 && e["cuff"]["sbp_mmhg"].as_f64().unwrap() > 0.0);
    // The C kernel from the run and from its model file: the same two files.
    let (c_run, c_model) = (tmp("export-c-run"), tmp("export-c-model"));
    for (flag, source, folder) in [("--run", dir, &c_run), ("--model", m, &c_model)] {
        let o = hemopinn(&[
            "export",
            flag,
            source,
            "--format",
            "c",
            "--out",
            folder.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in ["hemopinn_model.h", "hemopinn_model.c"] {
        let text = std::fs::read_to_string(c_run.join(f)).unwrap();
        assert_eq!(text, std::fs::read_to_string(c_model.join(f)).unwrap(), "{f}");
        assert!(
            text.contains("hemopinn_summary_f32"),
            "{f}: the run's model has the summary's sites"
        );
    }
    // The model card travels in the file: the run's estimates next to their 90% intervals and
    // every check with its figure, as in summary.json and model.json; trusted only if all pass.
    let card = &e["card"];
    assert_eq!(read("model.json")["card"], *card);
    assert_eq!(card["cardiac_output_l_min"]["value"], s["clinical"]["co_l_min"]);
    assert_eq!(
        card["cardiac_output_l_min"]["interval_90"][0],
        s["uncertainty"]["co_l_min"]["low"]
    );
    assert_eq!(
        card["central_sbp_mmhg"]["interval_90"][1],
        s["uncertainty"]["central_sbp_mmhg"]["high"]
    );
    assert_eq!(card["lambda_ct"]["learned"], true);
    assert!(
        card.get("radial").is_none(),
        "the default patient has no radial waveform"
    );
    let checks = card["checks"].as_array().unwrap();
    assert_eq!(checks.len(), 5);
    let mass = checks.iter().find(|c| c["name"] == "mass conservation").unwrap();
    assert_eq!(mass["figure"], s["pinn"]["physics_check"]["mass"]["worst"]);
    assert_eq!(mass["passed"], s["pinn"]["physics_check"]["mass"]["passed"]);
    let all = checks.iter().all(|c| c["passed"] == true);
    assert_eq!(card["trusted"], all);
    assert_eq!(card["trusted"], s["pinn"]["trusted"]);
    let o = hemopinn(&["eval", "--model", m, "--summary", "--format", "text"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("cardiac output") && text.contains("90% interval") && text.contains("check  forward re-solve"),
        "{text}"
    );
    assert!(text.contains("NOT TRUSTED"), "{text}");
    let o = hemopinn(&["eval", "--model", m, "--site", "cuff", "--format", "text"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--format text is for --summary"));
    let o = hemopinn(&["eval", "--model", m, "--summary", "--format", "csv"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--summary is JSON or text"));
    let o = hemopinn(&["eval", "--model", m, "--site", "cuff", "--samples", "8", "--cycle", "2"]);
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 17);
    let o = hemopinn(&["eval", "--model", m, "--vessel", "8", "--grid", "--samples", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 1 + 101 * 3);
    let o = hemopinn(&["eval", "--model", m, "--vessel", "7", "--x", "5", "--t", "0"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside [0,"));
    let o = hemopinn(&["eval", "--model", m]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("say what to evaluate"));
    let o = hemopinn(&["eval", "--model", m, "--site", "ankle"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("the model's sites are"));
    let o = hemopinn(&["eval", "--model", m, "--vessel", "99", "--grid"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no vessel '99'"));
    // An untrusted run is no network to start others from; nothing is written.
    let pre = out.join("pretrained.json");
    let o = hemopinn(&["pretrain", "--from-run", dir, "--out", pre.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--from-run") && err.contains("not trusted"),
        "{err}"
    );
    assert!(!pre.exists());
    // Resume with a larger budget: continues at iteration 7.
    let o = hemopinn(&["invert", "--resume", dir, "--iters", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = read("summary.json");
    assert_eq!(s["pinn"]["iterations"], 8);
    assert_eq!(read("checkpoint.json")["iteration"], 8);
    // Nothing left to do is an error that says how to ask for more.
    let o = hemopinn(&["invert", "--resume", dir, "--iters", "5"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--iters"));
}

#[test]
fn invert_classical_fits_the_cuff_by_forward_solves() {
    let out = tmp("classical");
    let o = hemopinn(&[
        "invert",
        "--method",
        "classical",
        "--mode",
        "validation",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["method"], "classical");
    // The default patient's cuff 128/80: SBP and DBP cannot both be met with lambda_u alone,
    // but the fitted cuff lies between the prior's (140.4/75.2) and the target.
    let sbp = s["clinical"]["cuff"]["sbp_mmhg"].as_f64().unwrap();
    assert!(sbp < 140.0 && sbp > 120.0, "cuff SBP {sbp}");
    assert!(s["classical"]["forward_solves"].as_u64().unwrap() >= 5);
    // The tree was refitted at the answer until it settled, and the full tree at the answer
    // reproduces it.
    let c = &s["self_consistency"];
    assert_eq!(c["settled"], true, "{c}");
    assert!(!c["refits"].as_array().unwrap().is_empty());
    for q in ["cuff_sbp_mmhg", "cuff_dbp_mmhg", "central_sbp_mmhg", "central_dbp_mmhg"] {
        assert!(c["full_tree"][q].as_f64().unwrap().abs() < 1.0, "{q}: {c}");
    }
}

#[test]
fn a_reading_out_of_the_priors_reach_is_a_warning_with_its_misfit() {
    // The default patient with a pulse pressure of 110 mmHg, its multipliers held within 5%
    // of the population's and no model-form term (the model's own family: a pulse gain of
    // 0.44 in ln PP explains this pulse, and the scaling meets any mean): the posterior mode
    // cannot come near the reading, and says so.
    let dir = tmp("unreachable");
    std::fs::create_dir_all(&dir).unwrap();
    let patient = dir.join("p.toml");
    let text = include_str!("../models/patients/default.toml")
        .replace("cuff_sbp_mmhg = 128.0", "cuff_sbp_mmhg = 170.0")
        .replace("cuff_dbp_mmhg = 80.0", "cuff_dbp_mmhg = 60.0");
    std::fs::write(&patient, text).unwrap();
    let out = dir.join("run");
    let mut args = vec![
        "invert",
        "--method",
        "classical",
        "--patient",
        patient.to_str().unwrap(),
    ];
    args.extend(["--prior-sd-u", "0.05", "--prior-sd-rt", "0.05", "--prior-sd-ct", "0.05"]);
    args.extend(["--model-pulse-sd", "0", "--out", out.to_str().unwrap()]);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["mode"], "clinical");
    let misfit = s["cuff_misfit_mmhg"].as_f64().unwrap();
    assert!(misfit > 10.0, "misfit {misfit}");
    assert!(
        stdout.contains("WARNING: the reading cannot be reached within the prior")
            && stdout.contains(&format!("leaves the cuff {misfit:.1} mmHg away")),
        "{stdout}"
    );
    assert_eq!(s["prior"]["log_sd_u"], 0.05);
}

#[test]
fn invert_bad_arguments_are_clear_errors() {
    let out = tmp("invert-bad");
    let dir = out.to_str().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (&["invert", "--mode", "sideways", "--out", dir], "sideways"),
        (
            &["invert", "--mode", "clinical", "--model-pulse-sd=-1", "--out", dir],
            "--model-pulse-sd -1: must be a finite number >= 0",
        ),
        (
            &[
                "invert",
                "--mode",
                "clinical",
                "--model-amplification-sd",
                "NaN",
                "--out",
                dir,
            ],
            "--model-amplification-sd NaN: must be a finite number >= 0",
        ),
        (
            &["invert", "--backend", "wgpu", "--precision", "f64", "--out", dir],
            "precision f32",
        ),
        (&["invert", "--backend", "wgpu", "--out", dir], "--features wgpu"),
        (
            &["invert", "--method", "classical", "--mode", "forward", "--out", dir],
            "inverse method",
        ),
        (&["invert", "--iters", "0", "--out", dir], "--iters"),
        (
            &["invert", "--patient", "/nonexistent/p.toml", "--out", dir],
            "/nonexistent/p.toml",
        ),
        (&["invert", "--resume", "/nonexistent/run"], "/nonexistent/run"),
    ];
    for (args, needle) in cases {
        let o = hemopinn(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn export_of_a_missing_or_unfinished_run_is_a_clear_error() {
    let out = tmp("export-bad");
    let target = out.join("model");
    let o = hemopinn(&["export", "--run", "/nonexistent/run", "--out", target.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no such folder"));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoint.json"), "{\"schema_version\": 9}").unwrap();
    let o = hemopinn(&[
        "export",
        "--run",
        out.to_str().unwrap(),
        "--out",
        target.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("checkpoint"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!target.exists(), "nothing is written on failure");
    let o = hemopinn(&[
        "export",
        "--model",
        "/nonexistent/model.safetensors",
        "--format",
        "c",
        "--out",
        target.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--model /nonexistent/model.safetensors"),
        "{err}"
    );
    assert!(!target.exists(), "nothing is written on failure");
}

#[test]
fn parity_case_is_deterministic_and_bad_arguments_are_clear_errors() {
    let out = tmp("parity");
    std::fs::create_dir_all(&out).unwrap();
    let (a, b) = (out.join("a.safetensors"), out.join("b.safetensors"));
    for f in [&a, &b] {
        let o = hemopinn(&[
            "parity-case",
            "--mode",
            "clinical",
            "--perturb",
            "0.1",
            "--out",
            f.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "same arguments, other bytes"
    );
    let bad = out.join("bad.safetensors");
    let cases: [(&[&str], &str); 3] = [
        (&["--perturb=-1"], "--perturb"),
        (&["--mode", "sideways"], "unknown mode"),
        (&["--patient", "/nonexistent.toml"], "--patient"),
    ];
    for (args, expect) in cases {
        let mut all = vec!["parity-case", "--out", bad.to_str().unwrap()];
        all.extend_from_slice(args);
        let o = hemopinn(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(expect), "{args:?}: {err}");
        assert!(!bad.exists(), "{args:?} wrote a file");
    }
}
