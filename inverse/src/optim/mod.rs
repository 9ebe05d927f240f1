//! Optimisers over one flat parameter vector (`docs/optimisers.md`).
//!
//! One file each: [`rprop`], [`adam`], [`lbfgs`], [`ssbroyden`] (its inverse Hessian in
//! [`inverse_hessian`]); the strong-Wolfe line search
//! they share is [`line_search`] (argmin's Moré-Thuente).

pub mod adam;
pub mod inverse_hessian;
pub mod lbfgs;
pub mod line_search;
pub mod rprop;
pub mod ssbroyden;

use serde::{Deserialize, Serialize};

/// A differentiable objective: the loss and its gradient at x.
pub trait Objective {
    /// Returns f(x) and writes grad f(x) into `g` (same length as x).
    fn value_and_gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64;

    /// Called once per iteration with the iterate and its loss; returning false stops the run
    /// ([`StopReason::Interrupted`]). The default never stops.
    fn accept(&mut self, _x: &[f64], _f: f64) -> bool {
        true
    }
}

impl<F: FnMut(&[f64], &mut [f64]) -> f64> Objective for F {
    fn value_and_gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self(x, g)
    }
}

/// Why an optimiser stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The iteration budget is spent.
    MaxIterations,
    /// The relative loss change over the last 50 iterations fell below the tolerance.
    Converged,
    /// The gradient vanished (to round-off).
    ZeroGradient,
    /// The loss became NaN or infinite; the best point seen is returned.
    NonFinite,
    /// The line search failed twice in a row (after a reset of the curvature model).
    LineSearchFailed,
    /// The objective asked to stop (e.g. Ctrl-C).
    Interrupted,
    /// The answer settled: CO, central SBP and the multipliers moved less than their
    /// tolerances between two segment ends ([`crate::settle::Settle`]).
    Settled,
}

/// The outcome of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// Best parameters seen.
    pub x: Vec<f64>,
    /// Loss there.
    pub f: f64,
    /// Iterations done.
    pub iterations: usize,
    /// Objective evaluations (line-search trials included).
    pub evaluations: usize,
    /// Why it stopped.
    pub reason: StopReason,
    /// Loss after every iteration.
    pub history: Vec<f64>,
}

/// Relative-change stopping test over a window of iterations.
pub(crate) fn stalled(history: &[f64], window: usize, tol: f64) -> bool {
    if history.len() <= window {
        return false;
    }
    let (old, new) = (history[history.len() - 1 - window], history[history.len() - 1]);
    (old - new).abs() <= tol * old.abs().max(f64::MIN_POSITIVE)
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
pub(crate) mod test_functions {
    /// Rosenbrock f(x, y) = (1 - x)^2 + 100 (y - x^2)^2, minimum 0 at (1, 1).
    pub fn rosenbrock(x: &[f64], g: &mut [f64]) -> f64 {
        let (a, b) = (x[0], x[1]);
        g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
        g[1] = 200.0 * (b - a * a);
        (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
    }

    /// Convex quadratic 0.5 x^T D x - b^T x with D = diag(1..n), minimum -0.5 sum b_i^2 / d_i.
    pub fn quadratic(x: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        for i in 0..x.len() {
            let d = (i + 1) as f64;
            let b = 1.0 / (i as f64 + 1.0).sqrt();
            g[i] = d * x[i] - b;
            f += 0.5 * d * x[i] * x[i] - b * x[i];
        }
        f
    }

    pub fn quadratic_min(n: usize) -> f64 {
        (0..n).map(|i| -0.5 * (1.0 / (i as f64 + 1.0)) / (i as f64 + 1.0)).sum()
    }
}
