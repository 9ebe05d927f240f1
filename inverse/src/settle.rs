//! When a PINN answer has settled ([`Settle`]): the answers at segment ends ([`SegmentEnd`])
//! compared over a window of iterations, so that training stops once CO, central SBP and the
//! multipliers no longer move by more than the rule's tolerances.

use serde::{Deserialize, Serialize};

use crate::lambdas::Lambdas;

/// When an answer has settled: between a segment end (the segment-best iterate, each segment
/// after a projection of the multipliers) and the latest one at least `window` iterations
/// earlier, CO changed by less than `co_relative`, central SBP by less than `csbp_mmhg` and
/// each multiplier by less than `lambda_relative`. The window in iterations (not in segments)
/// keeps the rule the same for any redraw interval: a drift of the answer is judged over the
/// same stretch of training.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Settle {
    /// Largest relative change of CO.
    pub co_relative: f64,
    /// Largest change of central SBP, mmHg.
    pub csbp_mmhg: f64,
    /// Largest relative change of each multiplier.
    pub lambda_relative: f64,
    /// Iterations over which the changes are taken.
    pub window: usize,
}

/// The default tolerances of the PINN trainer's settled stop (hemopinn-train's
/// `Schedule::stop_settled`): half the agreement the
/// answer is held to against the classical inverse (1%, 1 mmHg; issue 17). A fifth of it
/// ([`SETTLE_STRICT`], the rule of earlier versions) never stopped a stiff subject: its
/// answer wanders in a band of 0.2-0.5% in lambda_RT and 0.2-0.3 mmHg in central SBP between
/// segment ends 500 iterations apart (subject_037 of the clinical study, 4000 iterations, far
/// inside its 90% interval of x1.47 in lambda_RT), and half of it stops that band as well as
/// a drift of the same size (BENCHMARKS.md, "A stop rule and a cheaper linearisation").
pub const SETTLE: Settle = Settle {
    co_relative: 0.005,
    csbp_mmhg: 0.5,
    lambda_relative: 0.005,
    window: 500,
};

/// The tolerances before [`SETTLE`]: a fifth of the agreement with the classical inverse. A
/// schedule recorded without its own rule was run with these.
pub const SETTLE_STRICT: Settle = Settle {
    co_relative: 0.002,
    csbp_mmhg: 0.2,
    lambda_relative: 0.002,
    window: 500,
};

/// [`SETTLE_STRICT`], for records that predate a schedule's own rule (hemopinn-train's
/// `Schedule::settle`, the serde default).
pub fn settle_strict() -> Settle {
    SETTLE_STRICT
}

impl Settle {
    /// Whether the last of `ends` has settled against the latest end at least
    /// [`Settle::window`] iterations before it.
    pub fn settled(&self, ends: &[SegmentEnd]) -> bool {
        let Some((last, earlier)) = ends.split_last() else {
            return false;
        };
        earlier
            .iter()
            .rev()
            .find(|e| e.iteration + self.window <= last.iteration)
            .is_some_and(|e| last.settled_since(e, self))
    }
}

/// The answer at one segment end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentEnd {
    /// Iteration at the end of the segment.
    pub iteration: usize,
    /// Wall time since the start of this run, s.
    pub wall_s: f64,
    /// The segment-best iterate's loss on the selection design.
    pub selection_loss: f64,
    /// Its multipliers.
    pub lambdas: Lambdas,
    /// Its cardiac output, L/min.
    pub co_l_min: f64,
    /// Its central (aortic root) SBP, mmHg.
    pub csbp_mmhg: f64,
}

impl SegmentEnd {
    /// Whether the answer moved less than `settle` from `earlier`.
    pub fn settled_since(&self, earlier: &Self, settle: &Settle) -> bool {
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        let (l, e) = (self.lambdas, earlier.lambdas);
        rel(self.co_l_min, earlier.co_l_min) < settle.co_relative
            && (self.csbp_mmhg - earlier.csbp_mmhg).abs() < settle.csbp_mmhg
            && [(l.u, e.u), (l.rt, e.rt), (l.ct, e.ct)]
                .into_iter()
                .all(|(a, b)| rel(a, b) < settle.lambda_relative)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settling_compares_co_central_sbp_and_every_multiplier() {
        let end = |co: f64, csbp: f64, rt: f64| SegmentEnd {
            iteration: 500,
            wall_s: 0.0,
            selection_loss: 1.0,
            lambdas: Lambdas {
                u: co / 4.0,
                rt,
                ct: 1.0,
            },
            co_l_min: co,
            csbp_mmhg: csbp,
        };
        let a = end(4.0, 120.0, 1.0);
        assert!(end(4.004, 120.1, 1.001).settled_since(&a, &SETTLE_STRICT));
        assert!(!end(4.02, 120.0, 1.0).settled_since(&a, &SETTLE_STRICT), "CO 0.5%");
        assert!(!end(4.0, 120.3, 1.0).settled_since(&a, &SETTLE_STRICT), "cSBP 0.3 mmHg");
        assert!(!end(4.0, 120.0, 1.01).settled_since(&a, &SETTLE_STRICT), "lambda_RT 1%");
        // The window: an end 250 iterations after `a` is not compared with it.
        let b = SegmentEnd {
            iteration: 750,
            ..end(4.0, 120.0, 1.0)
        };
        let c = SegmentEnd {
            iteration: 1000,
            ..end(4.0, 120.0, 1.0)
        };
        assert!(!SETTLE_STRICT.settled(&[a, b]));
        assert!(SETTLE_STRICT.settled(&[a, b, c]));
        assert!(!SETTLE_STRICT.settled(&[]) && !SETTLE_STRICT.settled(&[a]));
        // The default rule: half the agreement with the classical inverse.
        assert!(end(4.018, 120.45, 1.0045).settled_since(&a, &SETTLE));
        assert!(!end(4.022, 120.0, 1.0).settled_since(&a, &SETTLE), "CO 0.55%");
        assert!(!end(4.0, 120.55, 1.0).settled_since(&a, &SETTLE), "cSBP 0.55 mmHg");
        assert!(!end(4.0, 120.0, 1.0055).settled_since(&a, &SETTLE), "lambda_RT 0.55%");
    }
}
