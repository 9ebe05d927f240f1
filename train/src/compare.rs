//! The PINN against the forward 1-D solver on the same tree: the ground truth of the
//! validation tests and benchmarks (`docs/pinn.md`).

use hemopinn_models::SolverError;
use hemopinn_models::Tree;
use hemopinn_models::metrics::{ClinicalMetrics, PressureSummary};
use hemopinn_models::solver::{Solution, Solver};

use crate::problem::Problem;

/// A forward solution of the problem's tree.
pub struct Truth {
    /// The tree solved (the problem's, inflow x lambda_u).
    pub tree: Tree,
    /// Its periodic solution.
    pub solution: Solution,
    /// CO, central and cuff pressures.
    pub metrics: ClinicalMetrics,
}

impl Truth {
    /// Cuff SBP/DBP of the forward solution, mmHg.
    pub fn cuff(&self) -> PressureSummary {
        self.metrics.cuff.expect("reymond8 has a cuff site")
    }
}

/// Solves the problem's tree with the inflow template scaled by `lambda_u` (the inverse
/// methods' solver settings, [`crate::solver_settings::settings`]).
pub fn forward_truth(problem: &Problem, lambda_u: f64) -> Result<Truth, SolverError> {
    let mut tree = problem.tree.clone();
    tree.inflow = tree.inflow.scaled(lambda_u);
    let solution = Solver::new(&tree, crate::solver_settings::settings())?.run_periodic(&mut |_| true)?;
    let metrics = ClinicalMetrics::of(&tree, &solution);
    Ok(Truth {
        tree,
        solution,
        metrics,
    })
}

/// Relative L2 errors of the PINN fields against the forward solution over every recorded
/// probe (inlet, midpoint and outlet of each vessel, and the sites) and every sample time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FieldErrors {
    /// ||P_pinn - P|| / ||P||.
    pub pressure: f64,
    /// ||Q_pinn - Q|| / ||Q||.
    pub flow: f64,
    /// Worst per-probe pressure error (same norm per probe).
    pub worst_probe_pressure: f64,
    /// Worst per-probe flow error.
    pub worst_probe_flow: f64,
}

/// Field errors of the PINN at `x` against `truth`.
pub fn field_errors(problem: &Problem, x: &[f64], truth: &Truth) -> FieldErrors {
    let sol = &truth.solution;
    let (mut dp, mut np, mut dq, mut nq) = (0.0, 0.0, 0.0, 0.0);
    let (mut worst_p, mut worst_q) = (0.0f64, 0.0f64);
    for (probe, trace) in sol.probes.iter().zip(&sol.traces) {
        let n = sol.time_s.len();
        let f = problem.fields(x, &vec![probe.vessel; n], &vec![probe.xi; n], &sol.time_s);
        let (mut a, mut b, mut c, mut d) = (0.0, 0.0, 0.0, 0.0);
        for ((fi, p), q) in f.iter().zip(&trace.p_pa).zip(&trace.q_m3_s) {
            a += (fi[1] - p).powi(2);
            b += p.powi(2);
            c += (fi[3] - q).powi(2);
            d += q.powi(2);
        }
        worst_p = worst_p.max((a / b).sqrt());
        worst_q = worst_q.max((c / d).sqrt());
        (dp, np, dq, nq) = (dp + a, np + b, dq + c, nq + d);
    }
    FieldErrors {
        pressure: (dp / np).sqrt(),
        flow: (dq / nq).sqrt(),
        worst_probe_pressure: worst_p,
        worst_probe_flow: worst_q,
    }
}
