//! One patient's inverse problem as the methods without a network read it: the patient-scaled
//! truncated tree, the mode, the cuff reading, the radial beat and the prior. The PINN's
//! `Problem` (hemopinn-train) is built on the same tree and hands its own case to the
//! posterior.

use hemopinn_models::Tree;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::answer_tree::{FitPoint, patient_tree_fitted_at};
use hemopinn_models::patient::beat::Beat;
use hemopinn_models::patient::scaling::{Scaling, patient_tree};
use hemopinn_models::tree::builtin::{REFERENCE_FULL, REFERENCE_TRUNCATED};

use crate::InverseError;
use crate::mode::Mode;
use crate::posterior::Prior;

/// One patient's inverse problem without a network.
#[derive(Debug, Clone)]
pub struct Case {
    /// The patient-scaled truncated tree (its inflow is the template at lambda_u = 1).
    pub tree: Tree,
    /// What is learned.
    pub mode: Mode,
    /// Cuff SBP, DBP, mmHg.
    pub cuff_mmhg: (f64, f64),
    /// Clinical mode: the patient's radial beat, calibrated to the cuff, when the patient file
    /// carries a radial waveform; None otherwise, and in the other modes.
    pub beat: Option<Beat>,
    /// The prior of the multipliers and the data's error model.
    pub prior: Prior,
}

impl Case {
    /// The case of `patient` (as `mode` sees it, [`Mode::seen`]) on `tree`.
    pub fn on_tree(tree: Tree, patient: &Patient, mode: Mode, prior: Prior) -> Result<Self, InverseError> {
        let patient = &mode.seen(patient);
        let beat = match mode {
            Mode::Clinical => patient.radial_beat()?,
            _ => None,
        };
        Ok(Self {
            tree,
            mode,
            cuff_mmhg: (patient.cuff_sbp_mmhg, patient.cuff_dbp_mmhg),
            beat,
            prior,
        })
    }

    /// The tree of `patient`'s inverse: the built-in `reymond8` scaled to the patient (the
    /// multipliers computed on the full `reymond96`), with the inflow template at the prior SV.
    /// Validation and forward modes keep the Windkessels at the patient's known lambda_RT,
    /// lambda_CT (the prior when none are given); clinical mode starts from the prior and never
    /// sees `[known]`. The lumped outlets are fitted to the patient's full tree at the prior SV
    /// and the tree's multipliers, or at `at` (an answer's SV and multipliers) when given.
    pub fn patient_tree(patient: &Patient, mode: Mode, at: Option<FitPoint>) -> Result<(Tree, Scaling), InverseError> {
        let patient = &mode.seen(patient);
        let full = Tree::named_or_file(REFERENCE_FULL)?;
        let base = Tree::named_or_file(REFERENCE_TRUNCATED)?;
        let (lrt, lct) = match mode {
            Mode::Clinical => (1.0, 1.0),
            _ => patient.known_lambdas(),
        };
        Ok(match at {
            Some(at) => patient_tree_fitted_at(&full, &base, patient, lrt, lct, at)?,
            None => patient_tree(&full, &base, patient, lrt, lct, None)?,
        })
    }

    /// The case of `patient` on its own tree ([`Case::patient_tree`]).
    pub fn for_patient_at(
        patient: &Patient,
        mode: Mode,
        prior: Prior,
        at: Option<FitPoint>,
    ) -> Result<(Self, Scaling), InverseError> {
        let (tree, scaling) = Self::patient_tree(patient, mode, at)?;
        Ok((Self::on_tree(tree, patient, mode, prior)?, scaling))
    }

    /// [`Case::for_patient_at`] with the outlets fitted at the prior.
    pub fn for_patient(patient: &Patient, mode: Mode, prior: Prior) -> Result<(Self, Scaling), InverseError> {
        Self::for_patient_at(patient, mode, prior, None)
    }
}
