//! A posteriori checks of a trained network, none of which is a loss term.
//!
//! - [`FitCheck`]: the loss terms on an independent, denser design (does the network satisfy
//!   the equations between its collocation points?) and the dense cuff trace.
//! - [`FieldCheck`]: the fit check, mass conservation and the re-solve together: the checks of
//!   the field itself, which the settled stop asks before it ends a run.
//! - [`PhysicsCheck`]: is the answer a solution of its own equations, and the one nearest to
//!   the reading? Mass conservation of the trained field on a dense grid ([`MassCheck`]), the
//!   forward 1-D solver on the same tree at the inferred multipliers ([`ResolveCheck`]) and
//!   at neighbouring multipliers ([`OptimalityCheck`]).
//!
//! A network is trusted when both pass ([`trusted`]).

mod field;
mod fit;
mod mass;
mod optimality;
mod resolve;

pub use field::{FieldCheck, field_passes};
pub use fit::{
    CUFF_MISFIT_TOLERANCE_MMHG, CUFF_SAMPLING_TOLERANCE_MMHG, FitCheck, PDE_RATIO_TOLERANCE, cuff_misfit_mmhg,
    cuff_sampling_passes, pde_ratio_passes,
};
pub use mass::{Balance, MASS_POSITIONS, MASS_TIMES, MASS_TOLERANCE, MassCheck, VesselFlow};
pub use optimality::{OPTIMALITY_TOLERANCE_MMHG, OptimalityCheck};
pub use resolve::{
    RESOLVE_SITES, RESOLVE_TOLERANCE_MMHG, ResolveCheck, ResolveTraces, SiteAgreement, resolve, rms_difference_mmhg,
};

use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::posterior::{Sensitivity, Solved, sensitivity_around};
use crate::problem::Problem;
use hemopinn_models::units::pa_to_mmhg;

/// Is a trained network a solution of its own equations?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicsCheck {
    /// Mean-flow conservation along vessels, at junctions and outlets, and in total.
    pub mass: MassCheck,
    /// The forward re-solve at the inferred multipliers.
    pub resolve: ResolveCheck,
    /// No neighbouring multipliers fit the reading clearly better.
    pub optimality: OptimalityCheck,
    /// Whether all three passed.
    pub passed: bool,
}

impl PhysicsCheck {
    /// Checks the network of `problem` at `x`; also returns the re-solve's traces and the
    /// forward solver's sensitivity at the inferred multipliers (the re-solve is its centre,
    /// its moved points the optimality check's neighbours: seven solves in all).
    pub fn of(problem: &Problem, x: &[f64]) -> Result<(Self, ResolveTraces, Sensitivity), TrainError> {
        let (resolve, traces) = resolve(problem, x)?;
        Self::with(problem, x, MassCheck::of(problem, x), resolve, traces)
    }

    /// [`PhysicsCheck::of`] with the mass check and the re-solve (and its traces) of `x`
    /// already made (six solves then: the sensitivity's moved points).
    pub fn with(
        problem: &Problem,
        x: &[f64],
        mass: MassCheck,
        resolve: ResolveCheck,
        traces: ResolveTraces,
    ) -> Result<(Self, ResolveTraces, Sensitivity), TrainError> {
        let cuff_at = resolve
            .sites
            .iter()
            .find(|s| s.site == "cuff")
            .map(|s| s.forward)
            .expect("the re-solve compares the cuff site");
        let l = problem.lambdas(x);
        let radial_mmhg = traces
            .sites
            .iter()
            .find(|(name, _, _)| *name == "radial")
            .map(|(_, forward, _)| forward.iter().map(|&p| pa_to_mmhg(p)).collect())
            .unwrap_or_default();
        let centre = Solved {
            values: [cuff_at.sbp_mmhg, cuff_at.dbp_mmhg, resolve.csbp_mmhg, resolve.co_l_min],
            radial_mmhg,
        };
        let s = sensitivity_around(&problem.tree, l, Some(centre), problem.beat.as_ref())?;
        let optimality = OptimalityCheck::of(problem, l, &cuff_at, &s);
        let passed = mass.passed && resolve.passed && optimality.passed;
        Ok((
            Self {
                mass,
                resolve,
                optimality,
                passed,
            },
            traces,
            s,
        ))
    }

    /// One line naming what failed, with the numbers and the limits ("" when passed).
    pub fn failures(&self) -> String {
        let mut out = vec![];
        if !self.mass.passed {
            out.push(format!(
                "mean flow not conserved: {:.2}% at {} (limit {:.1}%)",
                100.0 * self.mass.worst,
                self.mass.worst_at,
                100.0 * MASS_TOLERANCE
            ));
        }
        if !self.resolve.passed {
            out.push(format!(
                "the forward solver at the inferred parameters differs by RMS {} mmHg (limit {RESOLVE_TOLERANCE_MMHG})",
                self.resolve.rms_by_site()
            ));
        }
        let o = &self.optimality;
        if !o.passed {
            out.push(format!(
                "not the physical solution nearest to the reading: the forward solver at {} misses it by RMS {:.2} mmHg against {:.2} at the inferred parameters (limit {OPTIMALITY_TOLERANCE_MMHG} mmHg better)",
                o.best_neighbour, o.best_neighbour_rms_mmhg, o.misfit_rms_mmhg
            ));
        }
        out.join("; ")
    }
}

/// Whether a network with these checks is trusted: it satisfies the equations between its
/// points and is a solution of them.
pub fn trusted(fit: &FitCheck, physics: &PhysicsCheck) -> bool {
    fit.passed && physics.passed
}

#[cfg(test)]
mod tests;
