//! The patient at a run's answer ([`Summary::at_answer`]): what a forward solve of the run's
//! inferred parameters needs, as `hemopinn simulate --from-run` and the run's own physics
//! check solve it.

use hemopinn_models::Tree;
use hemopinn_models::patient::scaling::{Scaling, patient_tree, patient_tree_known};
use hemopinn_models::patient::{Known, Patient};
use hemopinn_models::solver::SolverConfig;
use hemopinn_models::tree::builtin::REFERENCE_FULL;

use super::summary::Summary;
use crate::TrainError;
use crate::problem::{Lambdas, Mode, scaled_tree};

/// A run's patient at its answer.
#[derive(Debug, Clone, PartialEq)]
pub struct AtAnswer {
    /// The run's base tree (a patient-scaled tree is named `base@patient`).
    pub base_tree: String,
    /// The patient, its `[known]` SV and multipliers the answer's.
    pub patient: Patient,
    /// A clinical answer's multipliers, which act on the lumped outlets of the tree scaled at
    /// the prior (as its physics check re-solves it); none for a validation answer, whose
    /// multipliers act on the full tree's terminals before truncation (as a cohort's truth).
    pub lumped: Option<Lambdas>,
    /// The solver settings of the run's own solves.
    pub solver: SolverConfig,
}

impl Summary {
    /// The patient at this run's answer.
    pub fn at_answer(&self) -> AtAnswer {
        let l = self.clinical.lambdas;
        let patient = Patient {
            known: Some(Known {
                sv_ml: Some(self.clinical.sv_ml),
                co_l_min: None,
                lambda_rt: Some(l.rt),
                lambda_ct: Some(l.ct),
                ..self.patient.known.clone().unwrap_or_default()
            }),
            ..self.patient.clone()
        };
        AtAnswer {
            base_tree: self.tree.split('@').next().unwrap_or(&self.tree).to_string(),
            patient,
            lumped: (self.mode == Mode::Clinical).then_some(l),
            solver: self.forward_solver.clone(),
        }
    }
}

/// `base` scaled to `patient` (its `[known]` SV and multipliers, or the prior's), or, with
/// `lumped` multipliers, scaled at the prior and its lumped outlets multiplied.
pub fn scaled_for(base: &Tree, patient: &Patient, lumped: Option<Lambdas>) -> Result<(Tree, Scaling), TrainError> {
    let full = Tree::named_or_file(REFERENCE_FULL)?;
    Ok(match lumped {
        Some(l) => {
            let (prior, scaling) = patient_tree(&full, base, patient, 1.0, 1.0, None)?;
            (scaled_tree(&prior, l), scaling)
        }
        None => patient_tree_known(&full, base, patient)?,
    })
}
