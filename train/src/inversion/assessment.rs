//! What a trained network's answer is worth: its clinical outputs, its fit and physics checks
//! and the posterior at it ([`Assessment`], [`assess`]), and the checks of a first network that
//! was trained again ([`Rejected`]).

use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::check::{FieldCheck, FitCheck, PhysicsCheck, ResolveTraces, trusted};
use crate::posterior::{Identifiability, Uncertainty, uncertainty};
use crate::problem::{Clinical, Mode, Problem, Terms};

/// What a trained network gives, checked: its clinical outputs, its loss and terms on the
/// training design, its fit check on an independent denser one and its physics check (mass
/// conservation, forward re-solve).
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// CO, SV, central and cuff pressures, multipliers, totals.
    pub clinical: Clinical,
    /// Weighted loss at the network's parameters.
    pub loss: f64,
    /// Unweighted loss terms there.
    pub terms: Terms<f64>,
    /// Held-out residuals and the dense cuff misfit.
    pub fit_check: FitCheck,
    /// Mass conservation and the forward re-solve.
    pub physics_check: PhysicsCheck,
    /// The re-solve's and the network's pressure traces at the compared sites.
    pub resolve_traces: ResolveTraces,
    /// 90% credible intervals at the answer (Laplace approximation from the forward solver's
    /// sensitivity at the inferred multipliers, `docs/posterior.md`), central SBP's centred
    /// on the network's.
    pub uncertainty: Uncertainty,
    /// What the cuff identifies at the answer.
    pub identifiability: Identifiability,
}

impl Assessment {
    /// Whether the answer is trusted ([`crate::check::trusted`]).
    pub fn trusted(&self) -> bool {
        trusted(&self.fit_check, &self.physics_check)
    }

    /// The checks of a rejected first fit.
    pub fn rejected(&self) -> Rejected {
        Rejected {
            fit_check: self.fit_check,
            physics_check: self.physics_check.clone(),
        }
    }
}

/// The checks of a first network that was not trusted and trained again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rejected {
    /// Its fit check.
    pub fit_check: FitCheck,
    /// Its physics check.
    pub physics_check: PhysicsCheck,
}

/// Assesses the network of `problem` at `x`, with the field checks of `x` when they were made
/// already (by the settled stop, [`crate::trainer::Trained::field_check`]: the re-solve is then not solved
/// again).
pub fn assess(problem: &Problem, x: &[f64], field: Option<FieldCheck>) -> Result<Assessment, TrainError> {
    let clinical = problem.clinical(x);
    let e = problem.evaluate(x);
    let (fit_check, (physics_check, resolve_traces, s)) = match field {
        Some(f) => (f.fit, PhysicsCheck::with(problem, x, f.mass, f.resolve, f.traces)?),
        None => (
            FitCheck::of(problem, x, &clinical, &e.terms)?,
            PhysicsCheck::of(problem, x)?,
        ),
    };
    let uncertainty = uncertainty(
        &s,
        &problem.settings.prior,
        problem.mode == Mode::Clinical,
        problem.cuff_mmhg,
    )?
    .with_central_sbp(clinical.central.sbp_mmhg);
    Ok(Assessment {
        clinical,
        loss: e.loss,
        terms: e.terms,
        fit_check,
        physics_check,
        resolve_traces,
        uncertainty,
        identifiability: Identifiability::of(&s, &problem.settings.prior, problem.mode == Mode::Clinical),
    })
}
