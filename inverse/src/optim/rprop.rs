//! Rprop (resilient backpropagation), the warm-up optimiser: PyTorch `torch.optim.Rprop`
//! defaults (lr 1e-2, etas (0.5, 1.2), step sizes in [1e-6, 50]), exactly as in
//! `docs/optimisers.md`.

use super::{Objective, Outcome, StopReason, stalled};

/// Rprop settings.
#[derive(Debug, Clone, Copy)]
pub struct Rprop {
    /// Initial step per parameter.
    pub lr: f64,
    /// Step factors on a sign change / same sign.
    pub etas: (f64, f64),
    /// Step bounds.
    pub step_bounds: (f64, f64),
}

impl Default for Rprop {
    fn default() -> Self {
        Self {
            lr: 1e-2,
            etas: (0.5, 1.2),
            step_bounds: (1e-6, 50.0),
        }
    }
}

impl Rprop {
    /// Runs `iterations` steps from `x`.
    pub fn run<O: Objective>(&self, obj: &mut O, x: &[f64], iterations: usize) -> Outcome {
        let n = x.len();
        let mut x = x.to_vec();
        let (mut step, mut g_prev, mut g) = (vec![self.lr; n], vec![0.0; n], vec![0.0; n]);
        let (mut best_x, mut best_f) = (x.clone(), f64::INFINITY);
        let mut history = Vec::with_capacity(iterations);
        let mut reason = StopReason::MaxIterations;
        for _ in 0..iterations {
            let f = obj.value_and_gradient(&x, &mut g);
            if !f.is_finite() {
                reason = StopReason::NonFinite;
                break;
            }
            if f < best_f {
                best_f = f;
                best_x.clone_from(&x);
            }
            history.push(f);
            if !obj.accept(&x, f) {
                reason = StopReason::Interrupted;
                break;
            }
            for i in 0..n {
                let s = g[i] * g_prev[i];
                if s > 0.0 {
                    step[i] = (step[i] * self.etas.1).min(self.step_bounds.1);
                } else if s < 0.0 {
                    step[i] = (step[i] * self.etas.0).max(self.step_bounds.0);
                    g[i] = 0.0;
                }
                x[i] -= step[i] * g[i].signum() * f64::from(u8::from(g[i] != 0.0));
                g_prev[i] = g[i];
            }
            if stalled(&history, 50, 0.0) {
                reason = StopReason::Converged;
                break;
            }
        }
        Outcome {
            x: best_x,
            f: best_f,
            iterations: history.len(),
            evaluations: history.len(),
            reason,
            history,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::test_functions::rosenbrock;

    #[test]
    fn rprop_descends_rosenbrock() {
        // A warm-up method: measured 1.6e-4 after 2000 steps from 24.2.
        let out = Rprop::default().run(&mut rosenbrock, &[-1.2, 1.0], 2000);
        assert!(out.f < 1e-3, "{}", out.f);
    }

    #[test]
    fn sign_change_halves_the_step_and_skips_the_move() {
        // f = (x - 0.005)^2 from x = 0: a step of 0.01 overshoots; the next iteration sees a
        // sign change, halves the step and does not move; the one after moves back by 0.005.
        let mut xs = Vec::new();
        let mut f = |x: &[f64], g: &mut [f64]| {
            xs.push(x[0]);
            g[0] = 2.0 * (x[0] - 0.005);
            (x[0] - 0.005).powi(2)
        };
        Rprop::default().run(&mut f, &[0.0], 4);
        assert_eq!(&xs[..3], &[0.0, 0.01, 0.01]);
        assert!((xs[3] - 0.005).abs() < 1e-15, "{xs:?}");
    }
}
