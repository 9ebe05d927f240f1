//! The size of the model-form term of the posterior (issue 51, item 2): how much pulse per
//! ml another model family makes, relative to ours, at the same inputs.
//!
//! For each subject of the external cohort's calibration half (PWDB, odd subject numbers), our
//! patient-scaled full `reymond96` is solved at the subject's own age, HR, SV, foot-to-foot
//! cfPWV and true cuff SBP/DBP (the patient scaling's prior Windkessels: lambda_RT =
//! lambda_CT = 1), and
//! delta = ln(cuff PP of PWDB's network / cuff PP of ours).
//! The posterior's pulse-gain discrepancy has zero mean and the RMS of delta as its SD
//! (`docs/posterior.md`): another family may differ from ours by as much as PWDB does, in
//! either direction. The held-out half is not read.
//!
//! It also reports what the gain leaves of the central pressure: the posterior moves central
//! SBP by ln g (cSBP - MAP) (MAP by the one-third rule on the cuff), so with
//! delta_c = ln((cSBP - MAP) of PWDB's network / (cSBP - MAP) of ours), epsilon = delta_c -
//! delta is the part of the central pulse no cuff gain explains: the size a second,
//! amplification term would take.
//!
//! `cargo run --release -p hemopinn-models --example pulse_discrepancy -- COHORT/external.csv`

use hemopinn_models::Tree;
use hemopinn_models::cohort::solver_config;
use hemopinn_models::external::table::{ExternalTable, Row};
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::scaling::patient_tree;
use hemopinn_models::patient::{Known, PATIENT_SCHEMA_VERSION, Patient, Sex};
use hemopinn_models::solver::Solver;
use rayon::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: pulse_discrepancy COHORT/external.csv")?;
    let table = ExternalTable::read(std::path::Path::new(&path))?;
    let col = |name: &str| table.column(name);
    let (n_c, half_c) = (col("number")?, col("half")?);
    let (age_c, hr_c, sv_c, pwv_c, bs_c, bd_c) = (
        col("age_years")?,
        col("hr_bpm")?,
        col("sv_ml")?,
        col("cfpwv_m_s")?,
        col("cuff_sbp_true_mmhg")?,
        col("cuff_dbp_true_mmhg")?,
    );
    let calibration: Vec<Row> = table
        .solved()?
        .into_iter()
        .filter(|r| r.text(half_c) == "calibration")
        .collect();
    let full = Tree::named_or_file("reymond96")?;
    let cfg = solver_config(&full);
    let cs_c = col("csbp_mmhg")?;
    let deltas: Vec<(u32, f64, f64, f64)> = calibration
        .par_iter()
        .filter_map(|r| {
            let v = |c| r.value(c);
            let (sbp, dbp) = (v(bs_c), v(bd_c));
            let p = Patient {
                schema_version: PATIENT_SCHEMA_VERSION,
                id: format!("pwdb_{}", r.text(n_c)),
                age_years: v(age_c),
                sex: Sex::Male,
                height_m: 1.70,
                weight_kg: None,
                heart_rate_bpm: v(hr_c),
                cfpwv_m_s: v(pwv_c),
                cuff_sbp_mmhg: sbp,
                cuff_dbp_mmhg: dbp,
                radial_waveform: None,
                known: None::<Known>,
            };
            let (tree, _) = patient_tree(&full, &full, &p, 1.0, 1.0, Some(v(sv_c))).ok()?;
            let sol = Solver::new(&tree, &cfg).ok()?.run_periodic(&mut |_| true).ok()?;
            let metrics = ClinicalMetrics::of(&tree, &sol);
            let cuff = metrics.cuff?;
            let map = |s: f64, d: f64| d + (s - d) / 3.0;
            let theirs_c = v(cs_c) - map(sbp, dbp);
            let ours_c = metrics.central.sbp_mmhg - map(cuff.sbp_mmhg, cuff.dbp_mmhg);
            let delta = ((sbp - dbp) / cuff.pp_mmhg).ln();
            Some((
                r.text(n_c).parse().ok()?,
                v(age_c),
                delta,
                (theirs_c / ours_c).ln() - delta,
            ))
        })
        .collect();
    let n = deltas.len() as f64;
    let mean = deltas.iter().map(|d| d.2).sum::<f64>() / n;
    let rms = (deltas.iter().map(|d| d.2 * d.2).sum::<f64>() / n).sqrt();
    let sd = (deltas.iter().map(|d| (d.2 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let mean_rms = |a: &[f64]| {
        let n = a.len() as f64;
        (
            a.iter().sum::<f64>() / n,
            (a.iter().map(|d| d * d).sum::<f64>() / n).sqrt(),
        )
    };
    println!("| age | n | mean delta | RMS | mean epsilon | RMS |\n|---|---|---|---|---|---|");
    for age in [25.0, 35.0, 45.0, 55.0, 65.0, 75.0] {
        let (a, e): (Vec<f64>, Vec<f64>) = deltas.iter().filter(|d| d.1 == age).map(|d| (d.2, d.3)).unzip();
        let ((m, r), (me, re)) = (mean_rms(&a), mean_rms(&e));
        println!("| {age:.0} | {} | {m:+.3} | {r:.3} | {me:+.3} | {re:.3} |", a.len());
    }
    let eps: Vec<f64> = deltas.iter().map(|d| d.3).collect();
    let (eps_mean, eps_rms) = mean_rms(&eps);
    println!("epsilon = ln((cSBP - MAP)_pwdb / (cSBP - MAP)_ours) - delta: mean {eps_mean:+.4}, RMS {eps_rms:.4}");
    println!(
        "calibration half: {} of {} subjects solved; delta = ln(PP_pwdb / PP_ours): mean {mean:+.4}, SD {sd:.4}, RMS {rms:.4}",
        deltas.len(),
        calibration.len()
    );
    Ok(())
}
