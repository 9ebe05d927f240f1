//! End-to-end checks of `hemopinn validate`: a small cohort in both modes, resumed, and the
//! study's clear errors.

mod common;

use common::{generate_cohort, hemopinn, tmp};

/// The arguments of `hemopinn validate` on `cohort` into `out` with 5 Rprop and `iters`
/// SSBroyden2 iterations at 32 interior points per vessel.
fn quick_args<'a>(cohort: &'a std::path::Path, out: &'a std::path::Path, iters: &'a str) -> Vec<&'a str> {
    vec![
        "validate",
        "--cohort",
        cohort.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--rprop",
        "5",
        "--iters",
        iters,
        "--interior-points",
        "32",
        // The tree fitted at the prior: refitting it at answers of 10 iterations is slow and
        // shows nothing (tests/self_consistent.rs and train/tests/self_consistent.rs do).
        "--tree-at-prior",
    ]
}

/// Runs `hemopinn validate` on `cohort` into `out` with a 5 + 5 iteration schedule, 32
/// interior points per vessel and the tree fitted at the prior, plus `extra` arguments; returns the `validation.json` written.
fn validate_quick(cohort: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let mut args = quick_args(cohort, out, "5");
    args.extend_from_slice(extra);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("validation.json")).unwrap()).unwrap()
}

#[test]
fn a_study_in_forward_mode_an_unknown_precision_backend_or_method_and_a_bad_batch_are_clear_errors() {
    let out = tmp("validate-forward");
    let dir = out.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["validate", "--cohort", dir, "--mode", "forward", "--out", dir],
            "use 'validation' or 'clinical'",
        ),
        (
            &["validate", "--cohort", dir, "--batch", "0", "--out", dir],
            "0 is not in 1..=1024",
        ),
        (
            &["validate", "--cohort", dir, "--jobs", "2", "--batch", "4", "--out", dir],
            "'--jobs <JOBS>' cannot be used with '--batch <BATCH>'",
        ),
        (
            &["validate", "--cohort", dir, "--backend", "cuda", "--out", dir],
            "unknown backend 'cuda'",
        ),
        (
            &["validate", "--cohort", dir, "--precision", "f16", "--out", dir],
            "unknown precision 'f16': expected 'f64' or 'f32'",
        ),
        (
            &["invert", "--method", "sideways", "--out", dir],
            "unknown method 'sideways'",
        ),
    ];
    for (args, needle) in cases {
        let o = hemopinn(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!out.join("validation.json").exists(), "nothing is written on failure");
}

#[test]
fn validate_a_three_subject_cohort_end_to_end_and_resume() {
    let dir = tmp("validate");
    let cohort = dir.join("cohort");
    let out = dir.join("report");
    generate_cohort(&cohort, 3, 4);
    let v = validate_quick(&cohort, &out, &["--refine-points", "64"]);
    assert_eq!(v["subjects"], 3);
    assert_eq!(v["per_subject"].as_array().unwrap().len(), 3);
    // Ten iterations give no solution of the equations: every subject fails the physics check
    // and is trained again with the refinement's points; the rejected first fit's checks are
    // kept in the record.
    assert_eq!(v["refined_subjects"], 3);
    let failing = v["per_subject"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["pinn"]["fit_check"]["passed"] == false || s["pinn"]["physics_check"]["passed"] == false)
        .count();
    assert_eq!(v["failing_final_check"], failing);
    for s in v["per_subject"].as_array().unwrap() {
        assert_eq!(s["pinn"]["interior_points"], 64);
        // The record says how the final network's training ran: 5 Rprop + 5 SSBroyden2.
        assert_eq!(s["pinn"]["iterations"], 10);
        assert!(s["pinn"]["stop_reason"].is_string(), "{}", s["pinn"]);
        assert_eq!(s["pinn"]["rejected"]["physics_check"]["passed"], false);
        assert!(
            s["pinn"]["rejected"]["physics_check"]["mass"]["worst"]
                .as_f64()
                .unwrap()
                > 0.005
        );
        assert!(s["pinn"]["rejected"]["fit_check"]["cuff_misfit_mmhg"].as_f64().unwrap() > 2.0);
        assert!(s["pinn"]["fit_check"]["pde_ratio"].as_f64().unwrap() > 0.0);
    }
    // The classical baseline converges even on this budget: CO within 10% of the truth.
    let rel = v["classical"]["co"]["mean_relative_error_pct"].as_f64().unwrap();
    assert!(rel < 10.0, "classical CO error {rel}%");
    assert_eq!(v["classical_unconverged"], 0);
    assert!(
        v["per_subject"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["classical_converged"] == true)
    );
    // Validation mode learns no Windkessel multipliers, so the report has no rows for them.
    assert!(v["pinn"].get("lambda_rt").is_none());
    for method in ["pinn", "classical"] {
        for q in ["co", "csbp"] {
            let r = v[method][q]["pearson_r"].as_f64().unwrap();
            assert!((-1.0..=1.0).contains(&r), "{method} {q} r = {r}");
            assert!(v[method][q]["loa_high"].as_f64().unwrap() >= v[method][q]["loa_low"].as_f64().unwrap());
        }
    }
    let md = std::fs::read_to_string(out.join("VALIDATION.md")).unwrap();
    assert!(md.contains("| pinn | co (L/min) |") && md.contains("subject_003"));
    assert!(md.contains("Wall time ") && !md.contains("lambda_RT"));
    assert!(std::fs::metadata(out.join("correlation.png")).unwrap().len() > 10_000);
    assert!(out.join("bland_altman.png").exists());
    // A rerun finds every subject done (their files untouched) and rebuilds the same figures.
    let stamp = |f: &str| {
        std::fs::metadata(out.join("subjects").join(f))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before = stamp("subject_001.json");
    let again = validate_quick(&cohort, &out, &["--refine-points", "64"]);
    assert_eq!(stamp("subject_001.json"), before, "a finished subject was redone");
    for q in ["co", "csbp"] {
        let (a, b) = (
            again["pinn"][q]["bias"].as_f64().unwrap(),
            v["pinn"][q]["bias"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{q}: {a} vs {b}");
    }
    let md = std::fs::read_to_string(out.join("VALIDATION.md")).unwrap();
    assert!(md.contains("Report only: every subject was finished by an earlier invocation"));
    // Records of other settings are never mixed in: another schedule on the same folder is an
    // error naming the record.
    let mut args = quick_args(&cohort, &out, "6");
    args.extend(["--refine-points", "64"]);
    let o = hemopinn(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("other study settings") && err.contains("subject_00"),
        "{err}"
    );
    // Nor records of another precision (the study ran at the default f32).
    let mut args = quick_args(&cohort, &out, "5");
    args.extend(["--refine-points", "64", "--precision", "f64"]);
    let o = hemopinn(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("other study settings") && err.contains("subject_00"),
        "{err}"
    );
    // Nor records of another hemopinn version, even at the same settings.
    let record = out.join("subjects/subject_002.json");
    let mut r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    assert_eq!(r["version"], env!("CARGO_PKG_VERSION"));
    r["version"] = "0.0.1-old".into();
    std::fs::write(&record, r.to_string()).unwrap();
    let mut args = quick_args(&cohort, &out, "5");
    args.extend(["--refine-points", "64"]);
    let o = hemopinn(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("another hemopinn version") && err.contains("subject_002"),
        "{err}"
    );
    let o = hemopinn(&["validate", "--cohort", "/nonexistent", "--out", out.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("cohort generate"));
    let o = hemopinn(&[
        "validate",
        "--cohort",
        cohort.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--classical-iters",
        "0",
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--classical-iters"));
}

#[test]
fn validate_clinical_mode_reports_the_windkessel_multipliers() {
    let dir = tmp("validate-clinical");
    let cohort = dir.join("cohort");
    let out = dir.join("report");
    generate_cohort(&cohort, 2, 5);
    let v = validate_quick(
        &cohort,
        &out,
        &["--mode", "clinical", "--refine-points", "0", "--classical-iters", "10"],
    );
    assert_eq!(v["mode"], "clinical");
    let subjects = v["per_subject"].as_array().unwrap();
    for s in subjects {
        // The truth comes from the cohort's patient file.
        let id = s["id"].as_str().unwrap();
        let patient: toml::Value =
            toml::from_str(&std::fs::read_to_string(cohort.join("patients").join(format!("{id}.toml"))).unwrap())
                .unwrap();
        for q in ["lambda_rt", "lambda_ct"] {
            let truth = patient["known"][q].as_float().unwrap();
            assert_eq!(s[format!("true_{q}")].as_f64().unwrap(), truth, "{id} {q}");
            // Both methods learn the multipliers inside the PINN's bounds.
            for method in ["pinn", "classical"] {
                let l = s[method][q].as_f64().unwrap();
                assert!(l > 0.0 && l.is_finite(), "{id} {method} {q} = {l}");
            }
        }
    }
    let unconverged = subjects.iter().filter(|s| s["classical_converged"] == false).count();
    assert_eq!(v["classical_unconverged"], unconverged);
    for method in ["pinn", "classical"] {
        for q in ["lambda_rt", "lambda_ct"] {
            let a = &v[method][q];
            assert!(a["mae"].as_f64().unwrap() >= 0.0);
            assert!(a["loa_high"].as_f64().unwrap() >= a["loa_low"].as_f64().unwrap());
        }
    }
    // Every answer carries its 90% intervals; their coverage of the truth is reported.
    for method in ["pinn", "classical"] {
        for q in ["co_coverage_90", "csbp_coverage_90", "lambda_rt_coverage_90"] {
            let c = v[method]["coverage"][q].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&c), "{method} {q} {c}");
        }
    }
    assert!(v["pinn_minus_classical"]["co"]["mae"].as_f64().unwrap() >= 0.0);
    let md = std::fs::read_to_string(out.join("VALIDATION.md")).unwrap();
    assert!(md.contains("| pinn | lambda_rt (-) |") && md.contains("| classical lambda_RT |"));
    assert!(md.contains("Coverage: the share of subjects") && md.contains("PINN - classical"));
    assert!(md.contains("at most 10 iterations"));
}
