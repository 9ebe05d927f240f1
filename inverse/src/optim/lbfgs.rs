//! L-BFGS (Nocedal & Wright Alg. 7.4, two-loop recursion) with the strong-Wolfe line search:
//! history 100 pairs, first step min(1, 1/||g||_1), a pair stored only if y.s > 1e-10
//! (PyTorch `LBFGS(line_search_fn="strong_wolfe")` behaviour, `docs/optimisers.md`).

use std::collections::VecDeque;

use super::line_search::strong_wolfe;
use super::{Objective, Outcome, StopReason, dot, stalled};

/// L-BFGS settings.
#[derive(Debug, Clone, Copy)]
pub struct Lbfgs {
    /// Pairs kept.
    pub history: usize,
    /// Relative loss change over 50 iterations that stops the run.
    pub tolerance: f64,
}

impl Default for Lbfgs {
    fn default() -> Self {
        Self {
            history: 100,
            tolerance: 1e-15,
        }
    }
}

impl Lbfgs {
    /// Runs up to `iterations` iterations from `x`.
    pub fn run<O: Objective>(&self, obj: &mut O, x: &[f64], iterations: usize) -> Outcome {
        let n = x.len();
        let mut x = x.to_vec();
        let mut g = vec![0.0; n];
        let mut f = obj.value_and_gradient(&x, &mut g);
        let mut evaluations = 1;
        let mut pairs: VecDeque<(Vec<f64>, Vec<f64>, f64)> = VecDeque::new();
        let mut history = Vec::new();
        let mut reason = StopReason::MaxIterations;
        if !f.is_finite() {
            return Outcome {
                x,
                f,
                iterations: 0,
                evaluations,
                reason: StopReason::NonFinite,
                history,
            };
        }
        for k in 0..iterations {
            if g.iter().all(|v| *v == 0.0) {
                reason = StopReason::ZeroGradient;
                break;
            }
            // Two-loop recursion: p = -H g.
            let mut q = g.clone();
            let mut alphas = Vec::with_capacity(pairs.len());
            for (s, y, rho) in pairs.iter().rev() {
                let a = rho * dot(s, &q);
                q.iter_mut().zip(y).for_each(|(qi, yi)| *qi -= a * yi);
                alphas.push(a);
            }
            if let Some((s, y, _)) = pairs.back() {
                let gamma = dot(s, y) / dot(y, y);
                q.iter_mut().for_each(|v| *v *= gamma);
            }
            for ((s, y, rho), a) in pairs.iter().zip(alphas.iter().rev()) {
                let b = rho * dot(y, &q);
                q.iter_mut().zip(s).for_each(|(qi, si)| *qi += (a - b) * si);
            }
            let p: Vec<f64> = q.iter().map(|v| -v).collect();
            let alpha0 = if k == 0 {
                (1.0 / g.iter().map(|v| v.abs()).sum::<f64>()).min(1.0)
            } else {
                1.0
            };
            let Some(acc) = strong_wolfe(obj, &x, f, &g, &p, alpha0, (1e-4, 0.9), &mut evaluations) else {
                reason = StopReason::LineSearchFailed;
                break;
            };
            let s: Vec<f64> = acc.x.iter().zip(&x).map(|(a, b)| a - b).collect();
            let y: Vec<f64> = acc.g.iter().zip(&g).map(|(a, b)| a - b).collect();
            let ys = dot(&y, &s);
            if ys > 1e-10 {
                if pairs.len() == self.history {
                    pairs.pop_front();
                }
                pairs.push_back((s, y, 1.0 / ys));
            }
            (x, f, g) = (acc.x, acc.f, acc.g);
            history.push(f);
            if !obj.accept(&x, f) {
                reason = StopReason::Interrupted;
                break;
            }
            if stalled(&history, 50, self.tolerance) {
                reason = StopReason::Converged;
                break;
            }
        }
        Outcome {
            x,
            f,
            iterations: history.len(),
            evaluations,
            reason,
            history,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::test_functions::{quadratic, quadratic_min, rosenbrock};

    #[test]
    fn lbfgs_solves_rosenbrock_to_1e10() {
        let out = Lbfgs::default().run(&mut rosenbrock, &[-1.2, 1.0], 500);
        assert!(
            out.f <= 1e-10,
            "f = {:e} after {} iterations ({:?})",
            out.f,
            out.iterations,
            out.reason
        );
    }

    #[test]
    fn lbfgs_solves_a_convex_quadratic() {
        let out = Lbfgs::default().run(&mut quadratic, &[0.0; 50], 500);
        assert!((out.f - quadratic_min(50)).abs() < 1e-12, "{}", out.f);
    }
}
