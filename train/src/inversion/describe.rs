//! A summary in words ([`Summary::describe`]): the lines `hemopinn invert` prints of a
//! finished inversion, the checks and their limits among them.

use super::summary::{PinnRun, Summary};
use crate::check::{CUFF_SAMPLING_TOLERANCE_MMHG, MASS_TOLERANCE, PDE_RATIO_TOLERANCE, RESOLVE_TOLERANCE_MMHG};
use crate::problem::Mode;

impl Summary {
    /// The answer in words, a line each: the estimate, the checks (warnings first-worded
    /// "WARNING" or "warning"), the intervals. The cuff misfit's warning is
    /// [`Summary::cuff_misfit_warning`]'s.
    pub fn describe(&self) -> Vec<String> {
        let mut lines = vec![];
        if let Some(c) = &self.self_consistency {
            for (k, r) in c.refits.iter().enumerate() {
                lines.push(format!("refit {}: {}", k + 1, r.describe()));
            }
            let f = &c.full_tree;
            lines.push(format!(
                "the full tree at the answer minus the answer: cuff {:+.2}/{:+.2}, central {:+.2}/{:+.2} mmHg{}",
                f.cuff_sbp_mmhg,
                f.cuff_dbp_mmhg,
                f.central_sbp_mmhg,
                f.central_dbp_mmhg,
                if c.settled {
                    ""
                } else {
                    " (WARNING: the answer had not settled when the refits ran out)"
                }
            ));
        }
        let (k, p) = (&self.clinical, &self.patient);
        let estimate = format!(
            "CO {:.2} L/min (SV {:.1} ml), cSBP/cDBP {:.1}/{:.1} mmHg, cuff {:.1}/{:.1} mmHg (target {:.1}/{:.1})",
            k.co_l_min,
            k.sv_ml,
            k.central.sbp_mmhg,
            k.central.dbp_mmhg,
            k.cuff.sbp_mmhg,
            k.cuff.dbp_mmhg,
            p.cuff_sbp_mmhg,
            p.cuff_dbp_mmhg
        );
        match (&self.pinn, &self.classical) {
            (Some(pinn), _) => self.describe_pinn(pinn, &estimate, &mut lines),
            (None, Some(c)) => {
                lines.push(format!(
                    "classical inverse: {} forward solves in {:.1} s: {estimate}",
                    c.forward_solves, self.wall_time_s
                ));
                if let Some(u) = &self.uncertainty {
                    lines.push(u.describe());
                }
                if !c.converged {
                    lines.push(
                        "WARNING: the optimiser stopped at its iteration budget before meeting its tolerance".into(),
                    );
                }
            }
            (None, None) => lines.push(estimate),
        }
        lines
    }

    fn describe_pinn(&self, pinn: &PinnRun, estimate: &str, lines: &mut Vec<String>) {
        let (c, p) = (&self.clinical, &self.patient);
        lines.push(format!(
            "{} iterations ({:?}) in {:.1} s: {estimate}, loss {:.3e}",
            pinn.iterations, pinn.stop_reason, self.wall_time_s, pinn.loss.total
        ));
        if let Some(r) = &pinn.rejected {
            let said = |passed: bool| if passed { "passed" } else { "failed" };
            lines.push(format!(
                "the first network failed its checks (fit {}, physics {}); this answer is the second training's, on {} interior points per vessel",
                said(r.fit_check.passed),
                said(r.physics_check.passed),
                pinn.settings.interior_points
            ));
        }
        let check = &pinn.fit_check;
        if !check.passed {
            lines.push(format!(
                "warning: fit check failed: the dense cuff trace peaks {:.1} mmHg away from its training times (limit {CUFF_SAMPLING_TOLERANCE_MMHG}), \
                 the held-out PDE residual is {:.1}x the training one (limit {PDE_RATIO_TOLERANCE}): the network may fit its collocation \
                 points but not the equations between them; train it again with more interior points per vessel (e.g. {})",
                check.cuff_sampling_mmhg,
                check.pde_ratio,
                4 * pinn.settings.interior_points
            ));
        }
        let what = match self.mode {
            Mode::Clinical => "the posterior mode's balance of the cuff's error against the prior",
            _ => "what the physical solution nearest to the reading leaves",
        };
        lines.push(format!(
            "cuff misfit {:.1} mmHg (the model's cuff {:.1}/{:.1} against the reading {:.1}/{:.1}: {what})",
            check.cuff_misfit_mmhg, c.cuff.sbp_mmhg, c.cuff.dbp_mmhg, p.cuff_sbp_mmhg, p.cuff_dbp_mmhg
        ));
        if let Some(r) = &c.radial {
            lines.push(format!(
                "radial beat misfit RMS {:.2} mmHg (the network's radial trace, calibrated to the cuff, against the recorded beat; delay {:.3} s)",
                r.rms_mmhg, r.delay_s
            ));
        }
        if let Some(u) = &self.uncertainty {
            lines.push(u.describe());
        }
        let physics = &pinn.physics_check;
        lines.push(format!(
            "physics check: mean flow conserved to {:.2}% (worst at {}; limit {:.1}%), forward re-solve at the inferred parameters RMS {} mmHg (limit {RESOLVE_TOLERANCE_MMHG}), cSBP {:+.1} mmHg against it; its misfit RMS {:.2} mmHg (in clinical mode the whole posterior in cuff mmHg), best neighbour {:.2} ({})",
            100.0 * physics.mass.worst,
            physics.mass.worst_at,
            100.0 * MASS_TOLERANCE,
            physics.resolve.rms_by_site(),
            physics.resolve.csbp_difference_mmhg,
            physics.optimality.misfit_rms_mmhg,
            physics.optimality.best_neighbour_rms_mmhg,
            physics.optimality.best_neighbour
        ));
        if !physics.passed {
            lines.push(format!(
                "WARNING: physics check failed: this answer is not a solution of the model's equations ({}); do not use it",
                physics.failures()
            ));
        }
    }
}
