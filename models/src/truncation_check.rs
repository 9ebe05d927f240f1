//! How far a patient's truncated tree is from the same patient's full tree: both scaled to the
//! patient ([`crate::patient::scaling::patient_tree`], known multipliers and stroke volume where the
//! patient file has them, as the cohort's truth was made), both forward-solved at the same
//! inflow, their SBP, DBP and MAP compared at the aortic root and at the cuff (issue 20).
//!
//! The inverse methods fit the truncated tree to a reading the whole tree produced, so this
//! difference becomes their error.

use crate::metrics::{ClinicalMetrics, PressureSummary};
use crate::patient::Patient;
use crate::patient::scaling::patient_tree_known;
use crate::solver::{Solver, SolverConfig};
use crate::tree::Tree;
use crate::{SolverError, TreeError};

/// Truncated minus full, mmHg, for one patient.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TruncationDifference {
    /// At the aortic root: SBP, DBP, MAP.
    pub central: [f64; 3],
    /// At the cuff site: SBP, DBP, MAP.
    pub cuff: [f64; 3],
}

impl TruncationDifference {
    /// The six differences in the order central SBP, DBP, MAP, cuff SBP, DBP, MAP.
    pub fn all(&self) -> [f64; 6] {
        let [a, b, c] = self.central;
        let [d, e, f] = self.cuff;
        [a, b, c, d, e, f]
    }
}

/// Names of [`TruncationDifference::all`]'s entries.
pub const QUANTITIES: [&str; 6] = [
    "central SBP",
    "central DBP",
    "central MAP",
    "cuff SBP",
    "cuff DBP",
    "cuff MAP",
];

/// Why a comparison failed.
#[derive(Debug, thiserror::Error)]
pub enum TruncationCheckError {
    /// Scaling either tree failed.
    #[error(transparent)]
    Tree(#[from] TreeError),
    /// A forward solve failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// A tree has no cuff site.
    #[error("tree '{tree}' has no `cuff` site: both trees must have one to be compared")]
    NoCuff {
        /// Tree id.
        tree: String,
    },
}

/// Solves `full` and its truncation `truncated`, both scaled to `patient`, with `cfg`.
pub fn truncation_difference(
    full: &Tree,
    truncated: &Tree,
    patient: &Patient,
    cfg: &SolverConfig,
) -> Result<TruncationDifference, TruncationCheckError> {
    let pressures = |reference: &Tree| -> Result<(PressureSummary, PressureSummary), TruncationCheckError> {
        let (tree, _) = patient_tree_known(full, reference, patient)?;
        let solution = Solver::new(&tree, cfg)?.run_periodic(&mut |_| true)?;
        let m = ClinicalMetrics::of(&tree, &solution);
        let cuff = m
            .cuff
            .ok_or_else(|| TruncationCheckError::NoCuff { tree: tree.id.clone() })?;
        Ok((m.central, cuff))
    };
    let ((c0, k0), (c1, k1)) = (pressures(full)?, pressures(truncated)?);
    let d = |a: &PressureSummary, b: &PressureSummary| {
        [
            b.sbp_mmhg - a.sbp_mmhg,
            b.dbp_mmhg - a.dbp_mmhg,
            b.map_mmhg - a.map_mmhg,
        ]
    };
    Ok(TruncationDifference {
        central: d(&c0, &c1),
        cuff: d(&k0, &k1),
    })
}
