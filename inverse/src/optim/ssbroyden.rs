//! SSBroyden2: the self-scaled Broyden-class quasi-Newton method of Urban, Stefanou & Pons
//! (J. Comput. Phys. 2025), following Al-Baali & Khalfan, with a dense inverse-Hessian
//! approximation H and the strong-Wolfe line search — exactly the algorithm of
//! `docs/optimisers.md` (step numbers refer to it).
//!
//! H is an [`InverseHessian`]: the packed upper triangle, f64 entries by default
//! ([`Storage`]). Per iteration it is read and written once: one pass applies the last
//! iteration's update (deferred) and yields H g_{k+1}, from which H y = H g_{k+1} - H g_k;
//! the new update is deferred to the next pass, and the next search direction H_new g_{k+1}
//! follows from H g_{k+1} and the update's three vectors ([`Rank3::times`]).

use nalgebra::DVector;

use super::inverse_hessian::{InverseHessian, Rank3, Storage};

use super::line_search::strong_wolfe;
use super::{Objective, Outcome, StopReason, dot, stalled};

/// SSBroyden2 settings.
#[derive(Debug, Clone, Copy)]
pub struct SsBroyden {
    /// Relative loss change over 50 iterations that stops the run.
    pub tolerance: f64,
    /// Symmetrise and test H for positive definiteness every this many iterations.
    pub check_every: usize,
    /// The precision of H's entries (for a run that starts without a carried H).
    pub storage: Storage,
}

impl Default for SsBroyden {
    fn default() -> Self {
        Self {
            tolerance: 1e-15,
            check_every: 500,
            storage: Storage::default(),
        }
    }
}

/// Step 4: the self-scaled Broyden update of H with s = x_{k+1} - x_k, y = g_{k+1} - g_k,
/// step length `alpha` and old gradient `g_old`, deferred to H's next pass. Returns false (H
/// untouched) when y.s <= eps or a scalar is not finite.
pub fn update(h: &mut InverseHessian, s: &DVector<f64>, y: &DVector<f64>, alpha: f64, g_old: &DVector<f64>) -> bool {
    let hy = DVector::from_vec(h.product(y.as_slice()));
    match broyden_update(s, y, &hy, alpha, g_old) {
        Some(up) => {
            h.defer(up);
            true
        }
        None => false,
    }
}

/// The iteration's matrix work, as [`SsBroyden::run`] does it: one pass that applies the
/// deferred update and yields H g_new, H y from it and `hg_old` = H g_old, then the new update
/// deferred. Returns the next search direction's H_new g_new (H g_new when the update is
/// skipped).
pub fn iteration_work(
    h: &mut InverseHessian,
    s: &DVector<f64>,
    y: &DVector<f64>,
    alpha: f64,
    g_old: &DVector<f64>,
    hg_old: &DVector<f64>,
    g_new: &[f64],
) -> DVector<f64> {
    let hg_new = h.product(g_new);
    let hy = DVector::from_column_slice(&hg_new) - hg_old;
    DVector::from_vec(match broyden_update(s, y, &hy, alpha, g_old) {
        Some(up) => {
            let next = up.times(&hg_new, g_new);
            h.defer(up);
            next
        }
        None => hg_new,
    })
}

/// The update with H y given: H_new = (1/tau) [H - Hy Hy^T / yHy + phi yHy v v^T] + rho s s^T
/// as one rank-3 update (three separate rank-1 updates would read and write the matrix three
/// times). None when y.s <= eps or a scalar is not finite.
fn broyden_update(
    s: &DVector<f64>,
    y: &DVector<f64>,
    hy: &DVector<f64>,
    alpha: f64,
    g_old: &DVector<f64>,
) -> Option<Rank3> {
    let n = s.len() as f64;
    let ys = y.dot(s);
    if ys.is_nan() || ys <= f64::EPSILON {
        return None;
    }
    let rho = 1.0 / ys;
    let yhy = y.dot(hy);
    let hh = yhy * rho;
    let b = -alpha * rho * s.dot(g_old);
    let a = (b * hh - 1.0).max(1e-300);
    let c = (a / (1.0 + a)).sqrt();
    let rho_m = (hh * (1.0 - c)).min(1.0);
    let th_m = (rho_m - 1.0) / a;
    let th_p = 1.0 / rho_m;
    let theta = th_m.max(th_p.min((1.0 - b) / b));
    let sigma = 1.0 + theta * a;
    let rt = (1.0 / b).min(1.0);
    let pow = sigma.abs().powf(1.0 / (1.0 - n));
    let tau = if theta <= 0.0 {
        (rt * pow).min(sigma)
    } else {
        rt * pow.min(1.0 / theta)
    };
    let phi = (1.0 - theta) / (1.0 + a * theta);
    if ![yhy, b, a, tau, phi, theta].iter().all(|v| v.is_finite()) || tau <= 0.0 {
        return None;
    }
    let v = s * rho - hy / yhy;
    Some(Rank3 {
        beta: 1.0 / tau,
        terms: [
            (-1.0 / (tau * yhy), hy.as_slice().to_vec()),
            (phi * yhy / tau, v.as_slice().to_vec()),
            (rho, s.as_slice().to_vec()),
        ],
    })
}

/// An inverse Hessian carried from one run to the next, with the number of
/// iterations since it last passed step 5's positive-definiteness check: the next run checks
/// it when that reaches [`SsBroyden::check_every`], not on arrival (a Cholesky factorisation
/// of the PINN's H takes ~1.5 s, as long as ~50 iterations).
#[derive(Debug, Clone)]
pub struct InverseHessianCarry {
    /// The matrix.
    pub h: InverseHessian,
    since_check: usize,
}

impl InverseHessianCarry {
    /// A matrix from elsewhere: checked before its first use.
    pub fn unchecked(h: InverseHessian) -> Self {
        Self {
            h,
            since_check: usize::MAX,
        }
    }
}

impl SsBroyden {
    /// Runs up to `iterations` iterations from `x`.
    pub fn run<O: Objective>(&self, obj: &mut O, x0: &[f64], iterations: usize) -> Outcome {
        self.run_from(obj, x0, iterations, None).0
    }

    /// Runs up to `iterations` iterations from `x`, starting from the inverse Hessian `h0`
    /// (of an earlier run on a nearby objective, e.g. before a multiplier update) when it is
    /// given and of the right size, else from I; the line search starts afresh. A carried H
    /// that fails the positive-definiteness check when it is due is replaced by I. Returns the
    /// outcome and the final inverse Hessian.
    pub fn run_from<O: Objective>(
        &self,
        obj: &mut O,
        x0: &[f64],
        iterations: usize,
        h0: Option<InverseHessianCarry>,
    ) -> (Outcome, InverseHessianCarry) {
        let n = x0.len();
        let mut x = x0.to_vec();
        let mut g = vec![0.0; n];
        let mut f = obj.value_and_gradient(&x, &mut g);
        let mut evaluations = 1;
        let mut history = Vec::new();
        let (mut h, mut since_check) = match h0 {
            Some(c) if c.h.n() == n => (c.h, c.since_check),
            _ => (InverseHessian::identity(n, self.storage), 0),
        };
        if !f.is_finite() {
            let outcome = Outcome {
                x,
                f,
                iterations: 0,
                evaluations,
                reason: StopReason::NonFinite,
                history,
            };
            return (outcome, InverseHessianCarry { h, since_check });
        }
        let norm = |g: &[f64]| dot(g, g).sqrt();
        // f_{k-1} at a (re)start: f_0 + ||g_0|| / 2, so that alpha0 = min(1, 1.01 / ||g_0||).
        let mut f_prev = f + 0.5 * norm(&g);
        let mut reason = StopReason::MaxIterations;
        let mut failed_once = false;
        let mut k = 0;
        // H g for the current point: carried over from the fused update pass when possible.
        let mut hg = DVector::from_vec(h.product(&g));
        while k < iterations {
            // Step 5: H is symmetric by construction (one triangle); check positive
            // definiteness every `check_every` iterations.
            if since_check >= self.check_every {
                since_check = 0;
                if !h.is_positive_definite() {
                    h.set_identity();
                    f_prev = f + 0.5 * norm(&g);
                    hg = DVector::from_column_slice(&g);
                }
            }
            if g.iter().all(|v| *v == 0.0) {
                reason = StopReason::ZeroGradient;
                break;
            }
            // Step 1: p = -H g, reset when not a descent direction.
            let gv = DVector::from_column_slice(&g);
            let mut p: Vec<f64> = hg.iter().map(|v| -v).collect();
            let mut gp = dot(&g, &p);
            if gp.is_nan() || gp >= 0.0 {
                h.set_identity();
                since_check = 0;
                hg.copy_from(&gv);
                p = g.iter().map(|v| -v).collect();
                gp = dot(&g, &p);
                f_prev = f + 0.5 * norm(&g);
            }
            // Step 2: initial trial and the line search.
            let mut alpha0 = (1.01 * 2.0 * (f - f_prev) / gp).min(1.0);
            if alpha0.is_nan() || alpha0 <= 0.0 {
                alpha0 = 1.0;
            }
            let Some(acc) = strong_wolfe(obj, &x, f, &g, &p, alpha0, (1e-4, 0.9), &mut evaluations) else {
                if failed_once {
                    reason = StopReason::LineSearchFailed;
                    break;
                }
                // Reset H = I and retry once from the same point.
                failed_once = true;
                h.set_identity();
                since_check = 0;
                hg.copy_from(&gv);
                f_prev = f + 0.5 * norm(&g);
                continue;
            };
            failed_once = false;
            if !acc.f.is_finite() {
                reason = StopReason::NonFinite;
                break;
            }
            // Steps 3-4: the update.
            let s = DVector::from_iterator(n, acc.x.iter().zip(&x).map(|(a, b)| a - b));
            let y = DVector::from_iterator(n, acc.g.iter().zip(&g).map(|(a, b)| a - b));
            // H g_{k+1} in the pass that applies the last update; H y = H g_{k+1} - H g_k; the
            // new update waits for the next pass, and H_new g_{k+1} follows from its vectors.
            hg = iteration_work(&mut h, &s, &y, acc.alpha, &gv, &hg, &acc.g);
            f_prev = f;
            (x, f, g) = (acc.x, acc.f, acc.g);
            history.push(f);
            if !obj.accept(&x, f) {
                reason = StopReason::Interrupted;
                break;
            }
            k += 1;
            since_check += 1;
            // Step 6: stopping.
            if stalled(&history, 50, self.tolerance) {
                reason = StopReason::Converged;
                break;
            }
        }
        let outcome = Outcome {
            x,
            f,
            iterations: history.len(),
            evaluations,
            reason,
            history,
        };
        (outcome, InverseHessianCarry { h, since_check })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::test_functions::{quadratic, quadratic_min, rosenbrock};
    use nalgebra::DMatrix;

    #[test]
    fn ssbroyden_solves_rosenbrock_to_1e10() {
        let out = SsBroyden::default().run(&mut rosenbrock, &[-1.2, 1.0], 500);
        assert!(
            out.f <= 1e-10,
            "f = {:e} after {} iterations ({:?})",
            out.f,
            out.iterations,
            out.reason
        );
    }

    #[test]
    fn a_carried_inverse_hessian_continues_the_run_and_a_bad_one_is_replaced() {
        // Two halves with the inverse Hessian carried reach the minimum as one run does.
        let s = SsBroyden::default();
        let (a, h) = s.run_from(&mut quadratic, &[0.0; 50], 20, None);
        let (b, _) = s.run_from(&mut quadratic, &a.x, 480, Some(h));
        assert!((b.f - quadratic_min(50)).abs() < 1e-12, "{}", b.f);
        // An indefinite or mis-sized H from elsewhere is reset to I: the first step is then
        // steepest descent, the same as a fresh run's.
        let fresh = s.run(&mut quadratic, &[0.0; 50], 1);
        let mut bad = DMatrix::identity(50, 50);
        bad[(3, 3)] = -1.0;
        for h0 in [bad.clone(), DMatrix::identity(7, 7)] {
            let h0 = InverseHessian::from_upper(&h0, Storage::F64);
            let (c, _) = s.run_from(&mut quadratic, &[0.0; 50], 1, Some(InverseHessianCarry::unchecked(h0)));
            assert_eq!(c.x, fresh.x);
        }
        // A carried one is checked when its check falls due, not on arrival: the indefinite
        // H is used for the iterations left before then and replaced after.
        let early = SsBroyden { check_every: 2, ..s };
        let carried = |since_check| InverseHessianCarry {
            h: InverseHessian::from_upper(&bad, Storage::F64),
            since_check,
        };
        let (kept, _) = early.run_from(&mut quadratic, &[0.0; 50], 1, Some(carried(0)));
        assert_ne!(kept.x, fresh.x);
        let (due, _) = early.run_from(&mut quadratic, &[0.0; 50], 1, Some(carried(2)));
        assert_eq!(due.x, fresh.x);
    }

    #[test]
    fn ssbroyden_solves_a_convex_quadratic() {
        let out = SsBroyden::default().run(&mut quadratic, &[0.0; 50], 500);
        assert!((out.f - quadratic_min(50)).abs() < 1e-12, "{}", out.f);
    }

    #[test]
    fn update_keeps_h_spd_and_satisfies_the_secant_equation() {
        let n = 12;
        // A deterministic SPD H and a pair with y.s > 0 from a quadratic with SPD Hessian.
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.5);
        let start = &a * a.transpose() + DMatrix::identity(n, n);
        let hess = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                2.0 + i as f64
            } else {
                0.1 / (1.0 + (i + j) as f64)
            }
        });
        // f32 entries round each update to ~6e-8 relative.
        for (storage, tol) in [(Storage::F64, 1e-10), (Storage::F32, 1e-5)] {
            let mut h = InverseHessian::from_upper(&start, storage);
            for trial in 0..20 {
                let s = DVector::from_fn(n, |i, _| ((i + trial) as f64 * 0.37).sin());
                let y = &hess * &s;
                let g_old = DVector::from_fn(n, |i, _| -((i * trial) as f64 * 0.11).cos()) - &y * 0.3;
                assert!(update(&mut h, &s, &y, 0.7, &g_old));
                let hy = DVector::from_vec(h.product(y.as_slice()));
                let secant = (hy - &s).norm() / s.norm();
                assert!(secant < tol, "{storage:?} trial {trial}: |Hy - s| / |s| = {secant:e}");
                assert!(
                    h.is_positive_definite(),
                    "{storage:?} trial {trial}: H lost positive definiteness"
                );
            }
        }
    }
}
