//! The PINN against the forward 1-D solver (issue 5's accuracy study); `cargo bench -p
//! hemopinn-train --bench accuracy` (about 30 min on 2 cores: seven full solves).
//!
//! 1. Forward mode (lambda_u known) on the default patient: field L2 errors, CO, cSBP.
//! 2. Inverse, validation mode, three patients of different age: cuff SBP/DBP from the forward
//!    solver on the same `reymond8` tree at a known SV; CO and cSBP errors.
//! 3. Inverse with the cuff values of the full `reymond96` tree (the truncation adds error).
//! 4. The default inverse solve in f32.
//!
//! Every solve prints its wall time, iterations and evaluations.

use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::Scaling;
use hemopinn_models::patient::template::inflow_template;
use hemopinn_models::solver::Solver;
use hemopinn_models::units::M3_PER_ML;
use hemopinn_train::compare::{Truth, field_errors, forward_truth};
use hemopinn_train::network::Precision;
use hemopinn_train::problem::{Mode, Problem, Settings};
use hemopinn_train::trainer::{Schedule, Unmonitored, train};

fn patient(id: &str, age: f64, hr: f64, cfpwv: f64) -> Patient {
    Patient {
        id: id.into(),
        age_years: age,
        heart_rate_bpm: hr,
        cfpwv_m_s: cfpwv,
        ..Patient::default_patient()
    }
}

/// Trains and prints one line; returns (CO error %, cSBP error mmHg).
fn solve(label: &str, problem: &Problem, truth_co: f64, truth_csbp: f64, truth: Option<&Truth>) -> (f64, f64) {
    let trained = train(problem, problem.initial(), 0, &Schedule::default(), &mut Unmonitored);
    let c = problem.clinical(&trained.x);
    let co = 100.0 * (c.co_l_min - truth_co) / truth_co;
    let csbp = c.central.sbp_mmhg - truth_csbp;
    let fields = truth.map(|t| field_errors(problem, &trained.x, t));
    println!(
        "{label}: CO {:.3} vs {truth_co:.3} L/min ({co:+.2}%), cSBP {:.2} vs {truth_csbp:.2} ({csbp:+.2} mmHg), \
         cuff {:.2}/{:.2} (target {:.2}/{:.2}){}; loss {:.3e} ({:?}), {} iterations, {} evaluations, {:.1} s \
         ({:.1} ms/iteration)",
        c.co_l_min,
        c.central.sbp_mmhg,
        c.cuff.sbp_mmhg,
        c.cuff.dbp_mmhg,
        problem.cuff_mmhg.0,
        problem.cuff_mmhg.1,
        fields.map_or(String::new(), |e| format!(
            ", field L2 P {:.3}% Q {:.2}% (worst probe {:.2}% / {:.2}%)",
            100.0 * e.pressure,
            100.0 * e.flow,
            100.0 * e.worst_probe_pressure,
            100.0 * e.worst_probe_flow
        )),
        trained.loss,
        trained.reason,
        trained.records.len(),
        trained.evaluations,
        trained.wall_s,
        1e3 * trained.wall_s / trained.records.len() as f64
    );
    (co, csbp)
}

/// Inverse solve of `p` with cuff values from the forward solver at `lambda_true` x prior SV.
fn inverse(label: &str, p: &Patient, lambda_true: f64, precision: Precision) -> (f64, f64) {
    let settings = Settings {
        precision,
        ..Settings::default()
    };
    let (prior, _) = Problem::for_patient(p, Mode::Forward, settings).unwrap();
    let truth = forward_truth(&prior, lambda_true).unwrap();
    let cuff = truth.cuff();
    let measured = Patient {
        cuff_sbp_mmhg: cuff.sbp_mmhg,
        cuff_dbp_mmhg: cuff.dbp_mmhg,
        ..p.clone()
    };
    let problem = Problem::new(prior.tree.clone(), &measured, Mode::Validation, settings, 1.0).unwrap();
    let m = &truth.metrics;
    solve(label, &problem, m.co_l_min, m.central.sbp_mmhg, Some(&truth))
}

fn main() {
    let default = Patient::default_patient();
    // 1. Forward mode.
    let (fwd, _) = Problem::for_patient(&default, Mode::Forward, Settings::default()).unwrap();
    let truth = forward_truth(&fwd, 1.0).unwrap();
    let m = &truth.metrics;
    solve(
        "forward, default patient",
        &fwd,
        m.co_l_min,
        m.central.sbp_mmhg,
        Some(&truth),
    );
    // 2. Inverse, three ages.
    let mut worst: (f64, f64) = (0.0, 0.0);
    for (p, lambda) in [
        (patient("age30", 30.0, 62.0, 6.2), 0.9),
        (patient("age50", 50.0, 70.0, 8.4), 1.1),
        (patient("age70", 70.0, 74.0, 11.0), 1.25),
    ] {
        let (co, csbp) = inverse(&format!("inverse, {} (SV x{lambda})", p.id), &p, lambda, Precision::F64);
        worst = (worst.0.max(co.abs()), worst.1.max(csbp.abs()));
    }
    println!(
        "inverse on reymond8 truth, 3 patients: worst |CO error| {:.2}%, worst |cSBP error| {:.2} mmHg",
        worst.0, worst.1
    );
    // 3. Cuff values from the full reymond96 tree at the prior SV.
    let full = Tree::named_or_file("reymond96").unwrap();
    let s = Scaling::for_patient(&full, &default, 1.0, 1.0).unwrap();
    let mut tree96 = s.apply(&full).unwrap();
    tree96.inflow = inflow_template(&full.inflow, default.heart_rate_bpm, s.sv_prior_ml * M3_PER_ML);
    let cfg = hemopinn_models::cohort::solver_config(&full);
    let sol = Solver::new(&tree96, &cfg).unwrap().run_periodic(&mut |_| true).unwrap();
    let m96 = ClinicalMetrics::of(&tree96, &sol);
    let cuff96 = m96.cuff.unwrap();
    let measured = Patient {
        cuff_sbp_mmhg: cuff96.sbp_mmhg,
        cuff_dbp_mmhg: cuff96.dbp_mmhg,
        ..default.clone()
    };
    let problem = Problem::new(fwd.tree.clone(), &measured, Mode::Validation, Settings::default(), 1.0).unwrap();
    solve(
        "inverse, default patient, cuff from reymond96",
        &problem,
        m96.co_l_min,
        m96.central.sbp_mmhg,
        None,
    );
    // 4. f32.
    inverse(
        "inverse, default patient (SV x1.15), f32",
        &default,
        1.15,
        Precision::F32,
    );
}
