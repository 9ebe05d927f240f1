//! The checks of a trained field itself ([`FieldCheck`]): the fit check, mass conservation and
//! the forward re-solve, all of [`super::trusted`] but the optimality check, whose neighbour
//! solves judge the multipliers rather than the field. The settled stop asks them before it
//! ends a run, and the assessment of the answer it stopped at reuses them rather than solving
//! the same tree at the same multipliers again.

use super::{FitCheck, MassCheck, ResolveCheck, ResolveTraces, resolve};
use crate::TrainError;
use crate::problem::Problem;

/// The field checks of one network.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldCheck {
    /// Mean-flow conservation of the field.
    pub mass: MassCheck,
    /// The forward re-solve at the network's multipliers.
    pub resolve: ResolveCheck,
    /// The re-solve's and the network's traces at the compared sites.
    pub traces: ResolveTraces,
    /// Held-out residuals and the dense cuff misfit.
    pub fit: FitCheck,
}

impl FieldCheck {
    /// Checks the field of `problem` at `x` (one forward solve).
    pub fn of(problem: &Problem, x: &[f64]) -> Result<Self, TrainError> {
        let mass = MassCheck::of(problem, x);
        let (resolve, traces) = resolve(problem, x)?;
        let clinical = problem.clinical(x);
        let terms = problem.evaluate(x).terms;
        let fit = FitCheck::of(problem, x, &clinical, &terms)?;
        Ok(Self {
            mass,
            resolve,
            traces,
            fit,
        })
    }

    /// Whether all three passed.
    pub fn passed(&self) -> bool {
        self.mass.passed && self.resolve.passed && self.fit.passed
    }
}

/// Whether the field of `problem` at `x` passes its checks ([`FieldCheck`]); an error of any
/// check counts as a failure.
pub fn field_passes(problem: &Problem, x: &[f64]) -> bool {
    FieldCheck::of(problem, x).is_ok_and(|c| c.passed())
}
