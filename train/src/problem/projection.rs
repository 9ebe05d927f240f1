//! The inflow multiplier that fits the cuff best for the network's current field shape.
//!
//! The pressure above the venous one and every velocity follow lambda_u (module docs of
//! [`super`]): at fixed network weights the cuff trace is P(t) = P_v + lambda_u g(t). Its SBP
//! and DBP are then linear in lambda_u, and the least-squares fit of the reading,
//! min over lambda of (P_v + lambda g_max - SBP)^2 + (P_v + lambda g_min - DBP)^2, has the closed
//! form lambda = ((SBP - P_v) g_max + (DBP - P_v) g_min) / (g_max^2 + g_min^2). The
//! Windkessel, junction and (to first order) the PDE residuals are homogeneous in the same
//! scaling, so moving lambda_u there leaves the field nearly a solution, and training goes on
//! from it. The trainer does this at every collocation redraw: with a small cuff weight the
//! gradient moves lambda_u too slowly (measured: a young low-HR patient ended 6.4% above the
//! classical optimum), while the equations alone decide the field's shape.

use hemopinn_models::metrics::PressureSummary;
use hemopinn_models::units::mmhg_to_pa;

use super::multipliers::{Physical, theta_for};
use super::{Mode, Problem};

/// Samples per cycle of the cuff trace the projection fits (as the clinical outputs).
const TRACE_SAMPLES: usize = 512;

impl Problem {
    /// `x` with lambda_u moved to the least-squares fit of the cuff reading for the network's
    /// field shape at `x` (module docs), kept inside its bounds; None in forward mode, or if
    /// the trace is not above the venous pressure (no fit exists).
    pub fn cuff_projection(&self, x: &[f64]) -> Option<Vec<f64>> {
        if self.mode == Mode::Forward {
            return None;
        }
        let i = self.physical.iter().position(|p| *p == Physical::LambdaU)?;
        let (vessel, xi) = self.cuff_site;
        let cuff = PressureSummary::of(&self.pressure_trace(x, vessel, xi, TRACE_SAMPLES));
        let pv = self.tree.venous_pressure_pa;
        let lambda = self.lambdas(x).u;
        let g_max = (mmhg_to_pa(cuff.sbp_mmhg) - pv) / lambda;
        let g_min = (mmhg_to_pa(cuff.dbp_mmhg) - pv) / lambda;
        let (sbp, dbp) = self.cuff_mmhg;
        let fit = ((mmhg_to_pa(sbp) - pv) * g_max + (mmhg_to_pa(dbp) - pv) * g_min) / (g_max * g_max + g_min * g_min);
        if !(g_min > 0.0 && fit.is_finite()) {
            return None;
        }
        let (min, max) = Physical::LambdaU.bounds();
        // Strictly inside the bounds: theta is finite there.
        let margin = 1e-6 * (max - min);
        let fit = fit.clamp(min + margin, max - margin);
        let mut out = x.to_vec();
        out[self.shape.parameters() + i] = theta_for(fit, (min, max));
        Some(out)
    }
}
