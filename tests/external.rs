//! `hemopinn cohort external` on two subjects: the PWDB network builds and solves, each
//! subject's patient file, radial recording and record are written into its half, a rerun
//! resumes without solving again, and a folder made with other settings is refused.

mod common;

use common::{hemopinn, tmp};
use hemopinn_models::patient::Patient;

#[test]
fn the_external_generator_writes_two_subjects_resumes_and_refuses_other_settings() {
    let out = tmp("external");
    let dir = out.to_str().unwrap();
    let o = hemopinn(&["cohort", "external", "--first", "2", "--out", dir]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Subjects 1 (odd: calibration) and 14 (even: held out), both PWDB's 25-year-olds.
    for (half, id) in [("calibration", "pwdb_0001"), ("held_out", "pwdb_0014")] {
        let p = Patient::load(&out.join(half).join("patients").join(format!("{id}.toml"))).unwrap();
        assert_eq!(p.age_years, 25.0);
        let k = p.known.clone().unwrap();
        // Truth from the subject's own network: PWDB's SV less its reverse flow (66.3 - 0.7 ml).
        assert!((k.sv_ml.unwrap() - 65.6).abs() < 0.2, "{k:?}");
        assert!((90.0..120.0).contains(&k.csbp_mmhg.unwrap()), "{k:?}");
        assert!(k.lambda_rt.is_none() && k.lambda_ct.is_none());
        // cfPWV foot to foot: a 25-year-old's (Reference Values 2010: 6.2 m/s median).
        assert!((4.5..8.0).contains(&p.cfpwv_m_s), "{}", p.cfpwv_m_s);
        // The radial recording calibrates to the cuff.
        assert!(p.radial_beat().unwrap().is_some());
        assert!(out.join(half).join("TRUTH.txt").exists());
    }
    let csv = std::fs::read_to_string(out.join("external.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",ok,")), "{csv}");
    // The same command again: nothing to solve.
    let o = hemopinn(&["cohort", "external", "--first", "2", "--out", dir]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && said.contains("2 of 2 subjects already solved"),
        "{said}"
    );
    // Another seed is another cohort: not mixed into this folder.
    let o = hemopinn(&["cohort", "external", "--first", "2", "--seed", "2", "--out", dir]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("other settings"), "{err}");
    // Bad settings are named, and nothing is written.
    for (args, needle) in [
        (["--first", "0"], "--first"),
        (["--cuff-error-sd", "20"], "--cuff-error-sd"),
        (["--radial-noise-sd", "11"], "--radial-noise-sd"),
    ] {
        let fresh = tmp(&format!("external-bad{}", args[0]));
        let mut all = vec!["cohort", "external", "--out", fresh.to_str().unwrap()];
        all.extend_from_slice(&args);
        let o = hemopinn(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle), "{args:?}: {err}");
        assert!(!fresh.join("settings.json").exists(), "{args:?}");
    }
}

#[test]
fn the_adan56_family_writes_two_held_out_subjects_resumes_and_names_bad_settings() {
    let out = tmp("adan56");
    let dir = out.to_str().unwrap();
    let o = hemopinn(&["cohort", "adan56", "--n", "2", "--out", dir]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let draws = hemopinn_models::cohort::draw(2, 1);
    for (i, d) in draws.iter().enumerate() {
        let id = format!("adan56_{:03}", i + 1);
        let p = Patient::load(&out.join("held_out/patients").join(format!("{id}.toml"))).unwrap();
        assert_eq!((p.age_years, p.heart_rate_bpm), (d.age_years, d.heart_rate_bpm));
        let k = p.known.clone().unwrap();
        // The truth is the network's own: the drawn SV less ADAN56's small reverse flow.
        assert!((k.sv_ml.unwrap() - d.sv_ml).abs() < 0.05 * d.sv_ml, "{k:?} {d:?}");
        assert!((70.0..200.0).contains(&k.csbp_mmhg.unwrap()), "{k:?}");
        assert!(k.lambda_rt.is_none() && k.lambda_ct.is_none());
        // The moduli follow the drawn cfPWV, which the clinic measures foot to foot.
        assert!(
            (p.cfpwv_m_s / d.cfpwv_m_s - 1.0).abs() < 0.15,
            "{} {}",
            p.cfpwv_m_s,
            d.cfpwv_m_s
        );
        assert!(p.radial_beat().unwrap().is_some());
    }
    assert!(!out.join("calibration").exists(), "ADAN56 is never calibrated on");
    let csv = std::fs::read_to_string(out.join("adan56.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",ok,")), "{csv}");
    let o = hemopinn(&["cohort", "adan56", "--n", "2", "--out", dir]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && said.contains("2 of 2 subjects already solved"),
        "{said}"
    );
    let o = hemopinn(&["cohort", "adan56", "--n", "3", "--out", dir]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("other settings"), "{err}");
    let fresh = tmp("adan56-bad");
    let o = hemopinn(&["cohort", "adan56", "--n", "0", "--out", fresh.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--n 0"), "{err}");
    assert!(!fresh.join("settings.json").exists());
}
