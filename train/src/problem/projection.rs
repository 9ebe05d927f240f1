//! The inflow multiplier that fits the cuff best for the network's current field.
//!
//! The pressure above the venous one and every velocity follow lambda_u (module docs of
//! [`super`]): at fixed network weights the cuff trace is P(t) = P_v + lambda_u g(t). The
//! trainer sets lambda_u at every collocation redraw by one Gauss-Newton step on the cuff
//! misfit r = (SBP_fit - SBP, DBP_fit - DBP) of the network's dense cuff trace,
//! lambda_u <- lambda_u - (J . r) / (J . J), and holds it while the segment trains the fields:
//! with a small cuff weight the gradient moves lambda_u too slowly and the equations' own
//! preference for a flow level wins (measured: a young low-HR patient ended 6.4% above the
//! classical optimum).
//!
//! J is how the physical cuff SBP and DBP change with lambda_u. At fixed weights it is g's
//! extremes, and the step is then the closed-form least-squares fit for the field's shape; but
//! the shape of the physical solution changes with the flow level too (the Reymond wall
//! stiffens with pressure: the elderly patient's cuff SBP rises 196 mmHg per unit lambda_u where
//! g_max is 176), and with a misfit of 10+ mmHg that shifts the optimum by about 1% (forward
//! solves: fixed point of the shape-only fit at lambda_u 0.955, least-squares optimum 0.947).
//! So J comes from the forward solver when given ([`crate::classical::cuff_sensitivity`]):
//! the field gives the values, the solver the sensitivity. Both are needed at the optimum
//! (J . r = 0); the answer's own numbers are still the network's.

use hemopinn_models::metrics::PressureSummary;
use hemopinn_models::units::pa_to_mmhg;

use super::multipliers::Physical;
use super::{Mode, Problem};
use crate::posterior::{Linearisation, Rows, gauss_newton_step, log_multipliers, multipliers_at};
use hemopinn_inverse::lambdas::theta_for;

/// Samples per cycle of the cuff trace the projection fits (as the clinical outputs).
const TRACE_SAMPLES: usize = 512;

impl Problem {
    /// `x` with lambda_u moved by one Gauss-Newton step on the network's cuff misfit (module
    /// docs), kept inside its bounds. `sensitivity` is (dSBP, dDBP) per unit lambda_u, mmHg;
    /// None takes the field's own scaling (the least-squares fit for its shape). None in
    /// forward mode, or if the step is not defined (no sensitivity, a trace not above the
    /// venous pressure).
    pub fn cuff_projection(&self, x: &[f64], sensitivity: Option<(f64, f64)>) -> Option<Vec<f64>> {
        if self.mode == Mode::Forward {
            return None;
        }
        let i = self.physical.iter().position(|p| *p == Physical::LambdaU)?;
        let (vessel, xi) = self.cuff_site;
        let cuff = PressureSummary::of(&self.pressure_trace(x, vessel, xi, TRACE_SAMPLES));
        let lambda = self.lambdas(x).u;
        let pv_mmhg = pa_to_mmhg(self.tree.venous_pressure_pa);
        let (js, jd) = sensitivity.unwrap_or(((cuff.sbp_mmhg - pv_mmhg) / lambda, (cuff.dbp_mmhg - pv_mmhg) / lambda));
        let (sbp, dbp) = self.cuff_mmhg;
        let (rs, rd) = (cuff.sbp_mmhg - sbp, cuff.dbp_mmhg - dbp);
        let fit = lambda - (js * rs + jd * rd) / (js * js + jd * jd);
        if !(cuff.dbp_mmhg > pv_mmhg && fit.is_finite()) {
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

    /// Clinical mode: `x` with (lambda_u, lambda_RT, lambda_CT) moved by one Gauss-Newton step
    /// on the negative log posterior (`docs/posterior.md`: the network's cuff misfit in units
    /// of the cuff's SD, its radial beat's misfit in units of the beat's SD when a waveform was
    /// measured, and the log-normal prior of the settings), with the forward solver's
    /// linearisation `s` within its step of the current multipliers, each kept inside its
    /// bounds. None outside clinical mode or if the step is not defined.
    ///
    /// The multipliers are held while a segment trains the fields, so this step is where the
    /// data set them; a waveform term in the loss would only pull the field, at held
    /// multipliers, away from its equations. The radial rows take the forward solver's aligned
    /// beat (the sensitivity's, carried to the current multipliers by its Jacobian) rather
    /// than the network's: the network's radial shape moves by a few tenths of a mmHg from one
    /// design to the next, and 32 rows along the direction the cuff leaves free turn that into
    /// a 1% jitter of lambda_CT between redraws (measured: issue 25's note), so the answer
    /// never settled. The re-solve check holds the network's radial trace to the solver's.
    pub fn posterior_projection(&self, x: &[f64], s: &Linearisation) -> Option<Vec<f64>> {
        if self.mode != Mode::Clinical {
            return None;
        }
        let (vessel, xi) = self.cuff_site;
        let cuff = PressureSummary::of(&self.pressure_trace(x, vessel, xi, TRACE_SAMPLES));
        let theta = log_multipliers(self.lambdas(x));
        let prior = &self.settings.prior;
        let mut rows = Rows::cuff(
            prior,
            (cuff.sbp_mmhg, cuff.dbp_mmhg),
            [s.jacobian[0], s.jacobian[1]],
            self.cuff_mmhg,
        );
        if let Some(beat) = &self.beat {
            let r = s.radial.as_ref()?;
            let d = theta - log_multipliers(s.lambdas);
            let model: Vec<f64> = r
                .values
                .iter()
                .zip(&r.jacobian)
                .map(|(v, j)| v + j[0] * d[0] + j[1] * d[1] + j[2] * d[2])
                .collect();
            rows = rows.with_radial(prior, &model, &r.jacobian, beat);
        }
        let step = gauss_newton_step(prior, &theta, &rows)?;
        let fit = multipliers_at(&(theta + step));
        let mut out = x.to_vec();
        let base = self.shape.parameters();
        for (i, p) in self.physical.iter().enumerate() {
            let v = match p {
                Physical::LambdaU => fit.u,
                Physical::LambdaRt => fit.rt,
                Physical::LambdaCt => fit.ct,
            };
            out[base + i] = theta_for(v, p.bounds());
        }
        Some(out)
    }
}
