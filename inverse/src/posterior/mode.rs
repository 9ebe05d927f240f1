//! The posterior mode by Gauss-Newton steps: the step both methods take on the negative log
//! posterior of `docs/posterior.md` (the PINN at each collocation redraw with its own cuff
//! values, the classical baseline at each iterate of its forward solves), and the baseline's
//! damped iteration to the mode.
//!
//! Hand-written rather than argmin's `GaussNewton`: that solver asks for the residuals and the
//! Jacobian separately, while [`sensitivity()`] gets both from one batch of seven forward solves
//! run in parallel, and the PINN needs the bare step with values that are not the solver's.

use hemopinn_models::Tree;
use hemopinn_models::patient::beat::Beat;
use nalgebra::Vector3;

use super::prior::Prior;
use super::rows::Rows;
use super::sensitivity::{Sensitivity, Solved, sensitivity, sensitivity_around, solve_outputs};
use crate::InverseError;
use crate::lambdas::{LAMBDA_CT_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_U_BOUNDS, Lambdas};

/// The iteration has converged when the step left moves no log multiplier by more than this
/// (0.05%). The forward solver's periodic state is converged to 0.1 mmHg cycle to cycle, and
/// near the mode its Jacobian's noise proposes steps of ~1e-4 (default patient: 1.3e-4 at the
/// third iterate, where the cost is flat to 1e-6).
pub const STEP_TOLERANCE: f64 = 5e-4;

/// A step is accepted unless it raises the cost (in squared SDs) by more than this: the
/// cost's noise from the periodic solves, ~1e-6 near the mode.
const COST_NOISE: f64 = 1e-5;

/// Halvings of a step that raised the posterior cost before the iteration gives up on it.
const MAX_HALVINGS: usize = 6;

/// theta = (ln lambda_u, ln lambda_RT, ln lambda_CT) of `l`.
pub fn log_multipliers(l: Lambdas) -> Vector3<f64> {
    Vector3::new(l.u.ln(), l.rt.ln(), l.ct.ln())
}

/// The multipliers at log multipliers `theta`, each clamped inside its bounds (by a relative
/// margin of 1e-6 of its range, where the PINN's arctan map is finite).
pub fn multipliers_at(theta: &Vector3<f64>) -> Lambdas {
    let at = |t: f64, (lo, hi): (f64, f64)| {
        let margin = 1e-6 * (hi - lo);
        t.exp().clamp(lo + margin, hi - margin)
    };
    Lambdas {
        u: at(theta[0], LAMBDA_U_BOUNDS),
        rt: at(theta[1], LAMBDA_RT_BOUNDS),
        ct: at(theta[2], LAMBDA_CT_BOUNDS),
    }
}

/// The Gauss-Newton step on the negative log posterior at `theta` with the whitened data rows
/// `rows` (the cuff's, and a radial beat's when measured): the solution of the normal
/// equations of the residuals (rows, theta / sd_theta). None if it is not finite.
pub fn gauss_newton_step(prior: &Prior, theta: &Vector3<f64>, rows: &Rows) -> Option<Vector3<f64>> {
    let mut h = prior.precision();
    let mut g = h * theta;
    for (r, j) in rows.residuals.iter().zip(&rows.jacobian) {
        let j = Vector3::from(*j);
        h += j * j.transpose();
        g += j * *r;
    }
    let step = -h.lu().solve(&g)?;
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// The negative log posterior at multipliers `l` whose forward solve gave `centre`; infinite
/// if its radial trace cannot be aligned with the beat.
fn trial_cost(prior: &Prior, l: Lambdas, centre: &Solved, reading: (f64, f64), beat: Option<&Beat>) -> f64 {
    let t = log_multipliers(l);
    let radial = match beat {
        Some(b) => match b.align(&centre.radial_mmhg) {
            Some(a) => prior.radial_cost(a.rms_mmhg, a.mmhg.len()),
            None => return f64::INFINITY,
        },
        None => 0.0,
    };
    let cuff = Rows::cuff(prior, (centre.values[0], centre.values[1]), [[0.0; 3]; 2], reading).cost();
    cuff + radial + prior.prior_cost([t[0], t[1], t[2]])
}

/// The negative log posterior at a sensitivity's point.
fn cost(prior: &Prior, s: &Sensitivity, reading: (f64, f64), beat: Option<&Beat>) -> f64 {
    let t = log_multipliers(s.lambdas);
    Rows::at(prior, s, reading, beat).cost() + prior.prior_cost([t[0], t[1], t[2]])
}

/// Where the iteration ended.
#[derive(Debug, Clone)]
pub struct PosteriorMode {
    /// The sensitivity at the mode (the Laplace approximation's input).
    pub at: Sensitivity,
    /// Gauss-Newton iterations taken.
    pub iterations: usize,
    /// Forward solves used.
    pub solves: usize,
    /// Whether the step left at `at` is below [`STEP_TOLERANCE`] in every log multiplier
    /// (false: the budget ran out or no step lowered the cost).
    pub converged: bool,
}

/// The posterior mode of `tree`'s multipliers for the cuff `reading` (and the measured radial
/// `beat`, when given) under `prior`, by damped
/// Gauss-Newton from `start` (the prior's centre, or an earlier answer): at each iterate one [`sensitivity()`] (seven forward
/// solves) gives the cuff and its Jacobian; the iterate is the mode when the step it proposes,
/// or the step accepted after halvings, is below [`STEP_TOLERANCE`]; a step that raises the
/// cost beyond its noise is halved (up to six times; one solve per trial). At most
/// `max_iters` steps.
pub fn posterior_mode(
    tree: &Tree,
    prior: &Prior,
    reading: (f64, f64),
    beat: Option<&Beat>,
    max_iters: usize,
    start: Lambdas,
) -> Result<PosteriorMode, InverseError> {
    let mut at = sensitivity(tree, multipliers_at(&log_multipliers(start)), beat)?;
    let mut solves = super::SOLVES;
    let mut here = cost(prior, &at, reading, beat);
    for iterations in 1..=max_iters {
        let theta = log_multipliers(at.lambdas);
        let Some(mut step) = gauss_newton_step(prior, &theta, &Rows::at(prior, &at, reading, beat)) else {
            return Ok(PosteriorMode {
                at,
                iterations: iterations - 1,
                solves,
                converged: false,
            });
        };
        if step.amax() < STEP_TOLERANCE {
            return Ok(PosteriorMode {
                at,
                iterations: iterations - 1,
                solves,
                converged: true,
            });
        }
        // Each trial costs one solve; only the accepted point gets its sensitivity (six more).
        let mut accepted = None;
        for _ in 0..=MAX_HALVINGS {
            let l = multipliers_at(&(theta + step));
            solves += 1;
            if let Some(centre) = solve_outputs(tree, l, crate::solver_settings::settings()) {
                let c = trial_cost(prior, l, &centre, reading, beat);
                if c <= here + COST_NOISE {
                    accepted = Some((l, centre, c));
                    break;
                }
            }
            step *= 0.5;
        }
        let Some((l, centre, c)) = accepted else {
            return Ok(PosteriorMode {
                at,
                iterations,
                solves,
                converged: false,
            });
        };
        at = sensitivity_around(tree, l, Some(centre), beat)?;
        solves += super::SOLVES - 1;
        here = c;
        // A step halved below the tolerance has located the mode to within it along the
        // direction the linearisation proposes: near the mode the solves' noise (a periodic
        // state converged to 0.1 mmHg) biases the finite-difference gradient, and the step it
        // proposes stays at ~0.1% (measured with a radial beat) without lowering the cost.
        if step.amax() < STEP_TOLERANCE {
            return Ok(PosteriorMode {
                at,
                iterations,
                solves,
                converged: true,
            });
        }
    }
    Ok(PosteriorMode {
        at,
        iterations: max_iters,
        solves,
        converged: false,
    })
}
