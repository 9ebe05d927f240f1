//! Cost and accuracy of the inverse methods' forward solves ([`solver_settings::settings`],
//! revision 1: the wave-speed grid) against revision 0's uniform 1 mm grid, on patient-scaled
//! `reymond8` trees at the population prior: the shipped example patients and a stiff one
//! (the elderly hypertensive at cfPWV 15.5 m/s, as the cohort's subject_037). Accuracy is the
//! worst RMS pressure difference over the re-solve check's sites against a uniform 0.25 mm
//! solve, and the differences of the clinical metrics. Then the cuff-only projections'
//! Jacobian (revision 2, [`solver_settings::jacobian_settings`], 2 mm cells) against revision
//! 1's: one solve's time on each grid, a whole `Linearisation::at` (four solves, two at a
//! time), and its Jacobian against the central differences on the checks' grid (the largest
//! difference in each row over the row's largest derivative, and the angle of the direction
//! the cuff leaves free). `cargo bench -p hemopinn-train --bench forward_solves`.

use std::time::Instant;

use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::patient_tree;
use hemopinn_models::solver::{GridMode, Solution, Solver, SolverConfig};
use hemopinn_models::tree::builtin::{REFERENCE_FULL, REFERENCE_TRUNCATED};
use hemopinn_train::check::{RESOLVE_SITES, rms_difference_mmhg};
use hemopinn_train::posterior::{Linearisation, sensitivity};
use hemopinn_train::problem::Lambdas;
use hemopinn_train::solver_settings;
use nalgebra::Vector3;

/// The unit direction the cuff rows of `j` leave free.
fn free(j: &[[f64; 3]; 4]) -> Vector3<f64> {
    Vector3::from(j[0]).cross(&Vector3::from(j[1])).normalize()
}

/// Solves `tree` with `cfg` `runs` times; the solution and the median wall time, s.
fn timed(tree: &Tree, cfg: &SolverConfig, runs: usize) -> (Solution, f64) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        let sol = Solver::new(tree, cfg)
            .and_then(|mut s| s.run_periodic(&mut |_| true))
            .expect("a patient's reymond8 solves");
        times.push(t0.elapsed().as_secs_f64());
        last = Some(sol);
    }
    times.sort_by(f64::total_cmp);
    (last.expect("at least one run"), times[times.len() / 2])
}

/// The worst RMS pressure difference over the re-solve sites, mmHg.
fn worst_rms(a: &Solution, b: &Solution) -> f64 {
    RESOLVE_SITES
        .iter()
        .map(|site| {
            rms_difference_mmhg(
                &a.trace_labelled(site).unwrap().p_pa,
                &b.trace_labelled(site).unwrap().p_pa,
            )
        })
        .fold(0.0, f64::max)
}

fn main() {
    let full = Tree::named_or_file(REFERENCE_FULL).unwrap();
    let base = Tree::named_or_file(REFERENCE_TRUNCATED).unwrap();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/patients");
    let mut patients: Vec<Patient> = ["default", "young_low_hr", "high_hr", "elderly_hypertensive"]
        .iter()
        .map(|id| Patient::load(std::path::Path::new(&format!("{dir}/{id}.toml"))).unwrap())
        .collect();
    let mut stiff = patients[3].clone();
    stiff.id = "elderly_hypertensive, stiffer".into();
    stiff.cfpwv_m_s = 15.5;
    patients.push(stiff);
    let uniform = SolverConfig::default();
    let reference = SolverConfig {
        grid: GridMode::Uniform,
        dx_max_m: 2.5e-4,
        ..SolverConfig::default()
    };
    println!(
        "| patient | uniform 1 mm (rev. 0): s, cells, worst RMS | wave-speed (rev. 1): s, cells, worst RMS | rev. 1 - rev. 0: cuff SBP, cSBP, CO |"
    );
    println!("|---|---|---|---|");
    for p in &patients {
        let (tree, _) = patient_tree(&full, &base, p, 1.0, 1.0, None).unwrap();
        let (fine, _) = timed(&tree, &reference, 1);
        let (u, tu) = timed(&tree, &uniform, 3);
        let (w, tw) = timed(&tree, solver_settings::settings(), 3);
        let (mu, mw) = (ClinicalMetrics::of(&tree, &u), ClinicalMetrics::of(&tree, &w));
        let cells = |s: &Solution| s.cells.iter().sum::<usize>();
        println!(
            "| {} (cfPWV {:.1}) | {tu:.2}, {}, {:.3} mmHg | {tw:.2}, {}, {:.3} mmHg | {:+.3} mmHg, {:+.3} mmHg, {:+.4} L/min |",
            p.id,
            p.cfpwv_m_s,
            cells(&u),
            worst_rms(&u, &fine),
            cells(&w),
            worst_rms(&w, &fine),
            mw.cuff.unwrap().sbp_mmhg - mu.cuff.unwrap().sbp_mmhg,
            mw.central.sbp_mmhg - mu.central.sbp_mmhg,
            mw.co_l_min - mu.co_l_min,
        );
    }
    println!(
        "\n| patient | one solve, 1 mm / 2 mm (s) | linearisation, 2 mm (s) | Jacobian: worst row difference | free direction |"
    );
    println!("|---|---|---|---|---|");
    let l = Lambdas {
        u: 1.0,
        rt: 1.0,
        ct: 1.0,
    };
    for p in &patients {
        let (tree, _) = patient_tree(&full, &base, p, 1.0, 1.0, None).unwrap();
        let (_, t1) = timed(&tree, solver_settings::settings(), 3);
        let (_, t2) = timed(&tree, solver_settings::jacobian_settings(), 3);
        let t0 = Instant::now();
        let forward = Linearisation::at(&tree, l, None).unwrap();
        let tl = t0.elapsed().as_secs_f64();
        let central = sensitivity(&tree, l, None).unwrap();
        let worst = forward
            .jacobian
            .iter()
            .zip(&central.jacobian)
            .map(|(f, c)| {
                let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                (0..3).map(|k| (f[k] - c[k]).abs() / scale).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let angle = free(&forward.jacobian)
            .dot(&free(&central.jacobian))
            .abs()
            .min(1.0)
            .acos();
        println!(
            "| {} | {t1:.2} / {t2:.2} | {tl:.2} | {:.2}% | {:.2} degrees |",
            p.id,
            100.0 * worst,
            angle.to_degrees()
        );
    }
}
