//! A posteriori check of a trained network: does it satisfy the equations between its
//! collocation points, and does its cuff trace peak between its training cuff times?
//!
//! The PINN's cuff term sees the cuff pressure only at the training times, and the equations
//! only at the training points. With too few points the optimiser can meet the cuff SBP with a
//! narrow, unphysical pressure spike in the arm that the collocation misses (measured: subject
//! 72 y, cuff 217/51 mmHg, 256 points per vessel: dense cuff trace 274.6 mmHg, cSBP 139 against
//! 212 mmHg true; with 1024 points the spike is gone and cSBP is 209.8). Both symptoms are
//! visible on an independent dense design, which this module evaluates. A fit can also meet
//! the cuff and still break the equations between its points elsewhere (measured: held-out
//! PDE residual 1e4 times the training one, cSBP 6.4 mmHg low): the held-out ratio catches it.
//!
//! The dense trace's misfit to the reading is reported, not judged: a reading the model cannot
//! meet (fixed Windkessels, one free inflow) leaves a misfit at its physical optimum, and a
//! network that meets it anyway is caught by the physics check ([`super::PhysicsCheck`]).

use serde::{Deserialize, Serialize};

use hemopinn_models::metrics::PressureSummary;

use crate::TrainError;
use crate::problem::{Clinical, Problem, Terms};

/// Largest cuff misfit (|model - reading| of SBP or DBP) an answer leaves without a warning,
/// mmHg: the mean error a validated cuff device may have (ISO 81060-2: mean <= 5 mmHg, SD
/// <= 8 mmHg). Not a failed check: the answer is still the physical solution nearest to the
/// reading, but the model at that answer does not reproduce it.
pub const CUFF_MISFIT_TOLERANCE_MMHG: f64 = 5.0;

/// Largest |model - reading| of the cuff SBP and DBP, mmHg: `model` the answer's cuff
/// pressures, `(sbp, dbp)` the reading. The one definition of the misfit for both methods.
pub fn cuff_misfit_mmhg(model: &PressureSummary, (sbp, dbp): (f64, f64)) -> f64 {
    (model.sbp_mmhg - sbp).abs().max((model.dbp_mmhg - dbp).abs())
}

/// Largest accepted difference between the cuff SBP/DBP of the trained network over a dense
/// trace (512 samples per cycle) and over its training cuff times, mmHg: a larger one is a
/// peak the training times miss.
pub const CUFF_SAMPLING_TOLERANCE_MMHG: f64 = 2.0;

/// Largest accepted ratio of the held-out to the training PDE residual (momentum +
/// continuity). A network that satisfies the equations between its points has a ratio near 1
/// (measured 1.1-3.1 on good fits in a 12-subject study); fits that only satisfy their
/// training points had 9.4-6e4 (one with 1.0e4 had cSBP 6.4 mmHg low while its dense cuff
/// trace was fine; one with 9.4 had cSBP 7.5 mmHg high). Chosen from that study, so a larger
/// one should confirm it.
pub const PDE_RATIO_TOLERANCE: f64 = 5.0;

/// The check of one trained network.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitCheck {
    /// Loss terms on the held-out design ([`Problem::held_out_terms`]).
    pub held_out_terms: Terms<f64>,
    /// Held-out over training PDE residual (momentum + continuity).
    pub pde_ratio: f64,
    /// Largest |fitted - measured| of the cuff SBP and DBP, the fit taken over 512 samples per
    /// cycle, mmHg. Not a criterion: where the model cannot meet the reading, the answer is
    /// the physical solution nearest to it and this is what remains.
    pub cuff_misfit_mmhg: f64,
    /// Largest difference of the cuff SBP and DBP over the dense trace and over the training
    /// cuff times, mmHg.
    #[serde(default)]
    pub cuff_sampling_mmhg: f64,
    /// Whether the cuff sampling difference is within [`CUFF_SAMPLING_TOLERANCE_MMHG`] and the
    /// PDE ratio within [`PDE_RATIO_TOLERANCE`].
    pub passed: bool,
}

impl FitCheck {
    /// Checks the network at `x`, whose clinical outputs are `clinical` and training terms
    /// `terms`.
    pub fn of(problem: &Problem, x: &[f64], clinical: &Clinical, terms: &Terms<f64>) -> Result<Self, TrainError> {
        let held_out_terms = problem.held_out_terms(x)?;
        let dense = &clinical.cuff;
        let cuff_misfit_mmhg = cuff_misfit_mmhg(dense, problem.cuff_mmhg);
        let (vessel, xi) = problem.cuff_site();
        let trained = PressureSummary::of(&problem.pressure_trace(x, vessel, xi, problem.settings.cuff_times));
        let cuff_sampling_mmhg = (dense.sbp_mmhg - trained.sbp_mmhg)
            .abs()
            .max((dense.dbp_mmhg - trained.dbp_mmhg).abs());
        let pde_ratio = held_out_terms.pde() / terms.pde();
        Ok(Self {
            held_out_terms,
            pde_ratio,
            cuff_misfit_mmhg,
            cuff_sampling_mmhg,
            passed: cuff_sampling_passes(cuff_sampling_mmhg) && pde_ratio_passes(pde_ratio),
        })
    }
}

/// Whether a held-out over training PDE residual ratio is within [`PDE_RATIO_TOLERANCE`].
pub fn pde_ratio_passes(ratio: f64) -> bool {
    ratio <= PDE_RATIO_TOLERANCE
}

/// Whether a cuff sampling difference is within [`CUFF_SAMPLING_TOLERANCE_MMHG`].
pub fn cuff_sampling_passes(mmhg: f64) -> bool {
    mmhg <= CUFF_SAMPLING_TOLERANCE_MMHG
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{Mode, Settings};
    use hemopinn_models::patient::Patient;

    #[test]
    fn the_initial_network_is_checked_on_an_independent_design() {
        let settings = Settings {
            interior_points: 32,
            boundary_times: 16,
            cuff_times: 16,
            ..Settings::default()
        };
        let (p, _) = Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings).unwrap();
        let x = p.initial();
        let e = p.evaluate(&x);
        let c = FitCheck::of(&p, &x, &p.clinical(&x), &e.terms).unwrap();
        // Same network, other points: the PDE residual is of the same size but not identical.
        assert!(c.pde_ratio > 0.3 && c.pde_ratio < 3.0 && c.pde_ratio != 1.0, "{c:?}");
        // The untrained network's flat pressure misses the 128/80 reading by far; it is smooth,
        // so its dense and training-time extremes agree.
        assert!(c.cuff_misfit_mmhg > 10.0, "{c:?}");
        assert!(c.cuff_sampling_mmhg < CUFF_SAMPLING_TOLERANCE_MMHG, "{c:?}");
        assert!(c.held_out_terms.cuff > 0.0);
    }
}
