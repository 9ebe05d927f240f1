//! Is the answer the physical solution nearest to the reading? A network can be a solution of
//! its equations (mass conserved, forward re-solve within 1 mmHg) at an inflow multiplier the
//! cuff has not finished steering: the equations alone do not fix lambda_u, and a small cuff
//! weight pulls it slowly. The forward solver decides: the cuff misfit of the re-solve at the
//! inferred multipliers against re-solves with each learned multiplier moved by a factor
//! e^-+[`LOG_STEP`] (~0.99 and ~1.01): the sensitivity's own moved points
//! ([`Sensitivity::moved`]), so the check solves nothing of its own. If a neighbour fits the
//! reading clearly better, the answer is not the nearest physical solution. In clinical mode the
//! answer is the posterior's mode (`docs/posterior.md`), which leaves some misfit on purpose, so
//! the neighbours are compared by the posterior in the same units:
//! sqrt(RMS^2 + (sd_cuff^2 / 2) sum (ln lambda_k / sd_k)^2), with a measured radial beat's
//! term sd_cuff^2 (N / 2) (RMS_beat / sd_radial)^2 too (N compared phases); the cuff's RMS is
//! then the posterior's, with the model-form term ([`Rows::cuff`]).

use hemopinn_models::metrics::PressureSummary;
use serde::{Deserialize, Serialize};

use crate::posterior::{LOG_STEP, Rows, Sensitivity, moved};
use crate::problem::{Lambdas, Mode, Problem};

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

/// RMS of the SBP and DBP errors of cuff pressures (SBP, DBP) at multipliers `l` against
/// `problem`'s reading, mmHg; in clinical mode with the prior's term and, when measured, the
/// radial beat's (its RMS misfit `radial_rms`; module docs).
fn rms(problem: &Problem, l: Lambdas, (cuff_sbp, cuff_dbp): (f64, f64), radial_rms: Option<f64>) -> f64 {
    let (sbp, dbp) = problem.cuff_mmhg;
    let p = problem.settings.prior;
    let (data, prior) = match problem.mode {
        Mode::Clinical => (
            p.cuff_sd_mmhg.powi(2) * Rows::cuff(&p, (cuff_sbp, cuff_dbp), [[0.0; 3]; 2], problem.cuff_mmhg).cost(),
            p.cuff_sd_mmhg.powi(2) * p.prior_cost([l.u.ln(), l.rt.ln(), l.ct.ln()]),
        ),
        _ => (0.5 * ((cuff_sbp - sbp).powi(2) + (cuff_dbp - dbp).powi(2)), 0.0),
    };
    let radial = match (radial_rms, &problem.beat) {
        (Some(r), Some(b)) => p.cuff_sd_mmhg.powi(2) * p.radial_cost(r, b.mmhg.len()),
        _ => 0.0,
    };
    (data + prior + radial).sqrt()
}

impl OptimalityCheck {
    /// Checks the multipliers `l` of `problem`, whose re-solve gave the cuff pressures
    /// `cuff_at`, against the neighbours in `s` (the sensitivity at `l`; forward mode learns
    /// none: passed).
    pub fn of(problem: &Problem, l: Lambdas, cuff_at: &PressureSummary, s: &Sensitivity) -> Self {
        let radial = s.radial.as_ref();
        let at = rms(
            problem,
            l,
            (cuff_at.sbp_mmhg, cuff_at.dbp_mmhg),
            radial.map(|r| r.rms_mmhg),
        );
        let learned: &[(usize, &str)] = match problem.mode {
            Mode::Forward => &[],
            Mode::Validation => &[(0, "lambda_u")],
            Mode::Clinical => &[(0, "lambda_u"), (1, "lambda_rt"), (2, "lambda_ct")],
        };
        let mut best = (at, "none".to_string());
        for (j, sign) in [-1.0, 1.0].into_iter().enumerate() {
            for &(k, name) in learned {
                let out = s.moved[k][j];
                let f = rms(
                    problem,
                    moved(l, k, sign),
                    (out[0], out[1]),
                    radial.map(|r| r.moved_rms_mmhg[k][j]),
                );
                // A failed or missing solve is no better neighbour.
                if f.is_finite() && f < best.0 {
                    best = (f, format!("{name} x {:.2}", (sign * LOG_STEP).exp()));
                }
            }
        }
        Self {
            misfit_rms_mmhg: at,
            best_neighbour_rms_mmhg: best.0,
            best_neighbour: best.1,
            passed: at - best.0 <= OPTIMALITY_TOLERANCE_MMHG,
        }
    }
}
