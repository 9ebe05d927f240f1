//! How self-consistent a method's answers are over a study: the refits each took and how far
//! the full tree at each answer is from the answer ([`crate::inversion::self_consistent`]).

use serde::Serialize;

use super::{Estimate, SubjectResult};
use crate::inversion::self_consistent::FULL_TREE_TOLERANCE_MMHG;

/// The self-consistency of one method's answers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConsistencySummary {
    /// Subjects whose answer was refitted and checked.
    pub subjects: usize,
    /// Of them, those whose refits ran out before the answer settled.
    pub unsettled: usize,
    /// Mean refits per subject.
    pub mean_refits: f64,
    /// Subjects whose full tree at the answer is within [`FULL_TREE_TOLERANCE_MMHG`] of the
    /// answer's cuff and central SBP and DBP.
    pub within_tolerance: usize,
    /// The largest difference over the subjects, mmHg.
    pub worst_mmhg: f64,
    /// The median of each subject's largest difference, mmHg.
    pub median_mmhg: f64,
}

impl ConsistencySummary {
    /// The summary of `get`'s estimates of `results`; None when no estimate carries one.
    pub fn of(results: &[SubjectResult], get: fn(&SubjectResult) -> &Estimate) -> Option<Self> {
        let checked: Vec<_> = results
            .iter()
            .filter_map(|r| get(r).self_consistency.as_ref())
            .collect();
        if checked.is_empty() {
            return None;
        }
        let mut worst: Vec<f64> = checked.iter().map(|c| c.full_tree.worst_mmhg()).collect();
        worst.sort_by(f64::total_cmp);
        Some(Self {
            subjects: checked.len(),
            unsettled: checked.iter().filter(|c| !c.settled).count(),
            mean_refits: checked.iter().map(|c| c.refits.len() as f64).sum::<f64>() / checked.len() as f64,
            within_tolerance: worst.iter().filter(|&&w| w <= FULL_TREE_TOLERANCE_MMHG).count(),
            worst_mmhg: *worst.last().expect("not empty"),
            median_mmhg: worst[worst.len() / 2],
        })
    }
}
