//! Is the answer the physical solution nearest to the reading? A network can be a solution of
//! its equations (mass conserved, forward re-solve within 1 mmHg) at an inflow multiplier the
//! cuff has not finished steering: the equations alone do not fix lambda_u, and a small cuff
//! weight pulls it slowly. The forward solver decides: the cuff misfit of the re-solve at the
//! inferred multipliers against re-solves with each learned multiplier moved by
//! +-[`OPTIMALITY_STEP`]. If a neighbour fits the reading clearly better, the answer is not the
//! nearest physical solution. In clinical mode the answer is the posterior's mode
//! (`docs/posterior.md`), which leaves some misfit on purpose, so the neighbours are compared
//! by the posterior in the same units: sqrt(RMS^2 + (sd_cuff^2 / 2) sum (ln lambda_k / sd_k)^2).

use hemopinn_models::metrics::{ClinicalMetrics, PressureSummary};
use hemopinn_models::solver::{Solver, SolverConfig};
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::classical::scaled_tree;
use crate::problem::{Lambdas, Mode, Problem};

/// Relative step of each learned multiplier.
pub const OPTIMALITY_STEP: f64 = 0.01;

/// Largest accepted improvement of the re-solve's RMS cuff misfit by a neighbour, mmHg.
pub const OPTIMALITY_TOLERANCE_MMHG: f64 = 0.25;

/// The optimality check of one answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimalityCheck {
    /// RMS of the re-solve's cuff SBP and DBP errors at the inferred multipliers, mmHg (in
    /// clinical mode with the prior's term, module docs).
    pub misfit_rms_mmhg: f64,
    /// The lowest RMS misfit among the neighbours, mmHg.
    pub best_neighbour_rms_mmhg: f64,
    /// Which neighbour that is (e.g. `lambda_u x 0.99`).
    pub best_neighbour: String,
    /// Whether no neighbour improves the misfit by more than [`OPTIMALITY_TOLERANCE_MMHG`].
    pub passed: bool,
}

/// RMS of the SBP and DBP errors of a cuff summary at multipliers `l` against `problem`'s
/// reading, mmHg; in clinical mode with the prior's term (module docs).
fn rms(problem: &Problem, l: Lambdas, cuff: &PressureSummary) -> f64 {
    let (sbp, dbp) = problem.cuff_mmhg;
    let data = 0.5 * ((cuff.sbp_mmhg - sbp).powi(2) + (cuff.dbp_mmhg - dbp).powi(2));
    let prior = match problem.mode {
        Mode::Clinical => {
            let p = problem.settings.prior;
            p.cuff_sd_mmhg.powi(2) * p.prior_cost([l.u.ln(), l.rt.ln(), l.ct.ln()])
        }
        _ => 0.0,
    };
    (data + prior).sqrt()
}

/// RMS cuff misfit of a forward solve of `problem`'s tree at `l`, mmHg (infinite if the solve
/// fails: no better neighbour).
fn misfit(problem: &Problem, l: Lambdas) -> Result<f64, TrainError> {
    let tree = scaled_tree(&problem.tree, l);
    let sol = Solver::new(&tree, &SolverConfig::default())?.run_periodic(&mut |_| true);
    let Ok(sol) = sol else { return Ok(f64::INFINITY) };
    Ok(ClinicalMetrics::of(&tree, &sol)
        .cuff
        .map_or(f64::INFINITY, |c| rms(problem, l, &c)))
}

impl OptimalityCheck {
    /// Checks the multipliers `l` of `problem`, whose re-solve gave the cuff pressures
    /// `cuff_at` (forward mode learns none: passed).
    pub fn of(problem: &Problem, l: Lambdas, cuff_at: &PressureSummary) -> Result<Self, TrainError> {
        let at = rms(problem, l, cuff_at);
        let mut neighbours: Vec<(String, Lambdas)> = vec![];
        for factor in [1.0 - OPTIMALITY_STEP, 1.0 + OPTIMALITY_STEP] {
            let mut add = |name: &str, m: Lambdas| neighbours.push((format!("{name} x {factor}"), m));
            match problem.mode {
                Mode::Forward => {}
                Mode::Validation => add("lambda_u", Lambdas { u: l.u * factor, ..l }),
                Mode::Clinical => {
                    add("lambda_u", Lambdas { u: l.u * factor, ..l });
                    add("lambda_rt", Lambdas { rt: l.rt * factor, ..l });
                    add("lambda_ct", Lambdas { ct: l.ct * factor, ..l });
                }
            }
        }
        let mut best = (at, "none".to_string());
        for (name, m) in neighbours {
            let f = misfit(problem, m)?;
            if f < best.0 {
                best = (f, name);
            }
        }
        Ok(Self {
            misfit_rms_mmhg: at,
            best_neighbour_rms_mmhg: best.0,
            best_neighbour: best.1,
            passed: at - best.0 <= OPTIMALITY_TOLERANCE_MMHG,
        })
    }
}
