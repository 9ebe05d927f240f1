//! Adam (Kingma & Ba 2015) with bias correction, PyTorch defaults (betas 0.9, 0.999,
//! eps 1e-8).

use super::{Objective, Outcome, StopReason};

/// Adam settings.
#[derive(Debug, Clone, Copy)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// Moment decay rates.
    pub betas: (f64, f64),
    /// Denominator guard.
    pub eps: f64,
}

impl Default for Adam {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            betas: (0.9, 0.999),
            eps: 1e-8,
        }
    }
}

impl Adam {
    /// Runs `iterations` steps from `x`.
    pub fn run<O: Objective>(&self, obj: &mut O, x: &[f64], iterations: usize) -> Outcome {
        let n = x.len();
        let mut x = x.to_vec();
        let (mut m, mut v, mut g) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut best_x, mut best_f) = (x.clone(), f64::INFINITY);
        let mut history = Vec::with_capacity(iterations);
        let mut reason = StopReason::MaxIterations;
        let (b1, b2) = self.betas;
        for k in 1..=iterations {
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
            let (c1, c2) = (1.0 - b1.powi(k as i32), 1.0 - b2.powi(k as i32));
            for i in 0..n {
                m[i] = b1 * m[i] + (1.0 - b1) * g[i];
                v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
                x[i] -= self.lr * (m[i] / c1) / ((v[i] / c2).sqrt() + self.eps);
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
    use crate::optim::test_functions::{quadratic, quadratic_min};

    #[test]
    fn adam_minimises_a_convex_quadratic() {
        let out = Adam {
            lr: 1e-2,
            ..Default::default()
        }
        .run(&mut quadratic, &[0.0; 10], 5000);
        assert!(
            (out.f - quadratic_min(10)).abs() < 1e-8,
            "{} vs {}",
            out.f,
            quadratic_min(10)
        );
    }
}
