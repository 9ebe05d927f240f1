//! How far a patient's truncated tree is from the same patient's full tree: both scaled to the
//! patient ([`crate::patient::scaling::patient_tree`], known multipliers and stroke volume where the
//! patient file has them, as the cohort's truth was made), both forward-solved at the same
//! inflow, their SBP, DBP and MAP compared at the aortic root and at the cuff (issue 20).
//!
//! The inverse methods fit the truncated tree to a reading the whole tree produced, so this
//! difference becomes their error.

use crate::metrics::ClinicalMetrics;
use crate::patient::Patient;
use crate::patient::scaling::patient_tree_known;
use crate::solver::{Solution, Solver, SolverConfig};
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

/// Central SBP, DBP, MAP and cuff SBP, DBP, MAP of `tree`'s periodic solution with `cfg`, mmHg,
/// in [`QUANTITIES`]' order.
pub fn site_pressures(tree: &Tree, cfg: &SolverConfig) -> Result<[f64; 6], TruncationCheckError> {
    site_pressures_of(tree, &Solver::new(tree, cfg)?.run_periodic(&mut |_| true)?)
}

/// [`site_pressures`] of `solution`, a periodic solution of `tree`.
pub fn site_pressures_of(tree: &Tree, solution: &Solution) -> Result<[f64; 6], TruncationCheckError> {
    let m = ClinicalMetrics::of(tree, solution);
    let k = m
        .cuff
        .ok_or_else(|| TruncationCheckError::NoCuff { tree: tree.id.clone() })?;
    let c = m.central;
    Ok([c.sbp_mmhg, c.dbp_mmhg, c.map_mmhg, k.sbp_mmhg, k.dbp_mmhg, k.map_mmhg])
}

/// Solves `full` and its truncation `truncated`, both scaled to `patient`, with `cfg`.
pub fn truncation_difference(
    full: &Tree,
    truncated: &Tree,
    patient: &Patient,
    cfg: &SolverConfig,
) -> Result<TruncationDifference, TruncationCheckError> {
    let pressures = |reference: &Tree| -> Result<[f64; 6], TruncationCheckError> {
        site_pressures(&patient_tree_known(full, reference, patient)?.0, cfg)
    };
    let (a, b) = (pressures(full)?, pressures(truncated)?);
    let d = |i: usize| b[i] - a[i];
    Ok(TruncationDifference {
        central: [d(0), d(1), d(2)],
        cuff: [d(3), d(4), d(5)],
    })
}

/// Over `rows` (one [`TruncationDifference::all`] per patient), each quantity's mean, mean
/// absolute and worst (largest in magnitude) difference, mmHg; zeros when `rows` is empty.
pub fn summarise(rows: &[[f64; 6]]) -> [[f64; 3]; 6] {
    let n = rows.len().max(1) as f64;
    std::array::from_fn(|k| {
        let col = rows.iter().map(|r| r[k]);
        let worst = col.clone().fold(0.0_f64, |w, v| if v.abs() > w.abs() { v } else { w });
        [col.clone().sum::<f64>() / n, col.map(f64::abs).sum::<f64>() / n, worst]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_gives_mean_mean_absolute_and_signed_worst() {
        let rows = [[1.0, -2.0, 0.0, 0.5, 0.0, 0.0], [-3.0, 1.0, 0.0, 0.5, 0.0, 0.0]];
        let s = summarise(&rows);
        assert_eq!(s[0], [-1.0, 2.0, -3.0]);
        assert_eq!(s[1], [-0.5, 1.5, -2.0]);
        assert_eq!(s[3], [0.5, 0.5, 0.5]);
        assert_eq!(summarise(&[])[0], [0.0, 0.0, 0.0]);
    }
}
