//! Cost of the SSBroyden2 inverse-Hessian work per iteration at the PINN's size (n ~ 2.8k):
//! one product H g from the upper triangle (a read of half the 63 MB dense H) and one fused
//! rank-3 update of the triangle that also yields the next H g (a read and a write of half of
//! H). `cargo bench -p hemopinn-train --bench optim`.

use hemopinn_train::optim::ssbroyden::iteration_work;
use nalgebra::{DMatrix, DVector};

fn main() {
    for n in [1000usize, 2844] {
        let mut h = DMatrix::<f64>::identity(n, n);
        let mut times = Vec::new();
        let mut hg = DVector::from_fn(n, |i, _| -(i as f64 * 0.11).cos());
        for trial in 0..61 {
            let s = DVector::from_fn(n, |i, _| ((i + trial) as f64 * 0.37).sin());
            let y = DVector::from_fn(n, |i, _| (2.0 + (i % 7) as f64) * ((i + trial) as f64 * 0.37).sin());
            let g_old = DVector::from_fn(n, |i, _| -((i * (trial + 1)) as f64 * 0.11).cos());
            let g_new = &g_old + &y;
            let t0 = std::time::Instant::now();
            let next = iteration_work(&mut h, &s, &y, 0.7, &g_old, &hg, &g_new);
            times.push(t0.elapsed().as_secs_f64());
            if let Some(next) = next {
                hg = next;
            }
        }
        times.sort_by(f64::total_cmp);
        // Step 5 (every 500 iterations): mirror the triangle and try a Cholesky factorisation,
        // on a positive-definite H (one that is not fails early and costs little).
        let b = DMatrix::<f64>::from_fn(n, n, |i, j| (((i * 31 + j * 17) % 101) as f64 / 101.0 - 0.5) / (n as f64).sqrt());
        let spd = &b * b.transpose() + DMatrix::<f64>::identity(n, n);
        let t0 = std::time::Instant::now();
        let full = spd.upper_triangle() + spd.upper_triangle().transpose() - DMatrix::from_diagonal(&spd.diagonal());
        let ok = full.cholesky().is_some();
        let chol = t0.elapsed().as_secs_f64();
        println!(
            "positive-definiteness check, n = {n}: {:.0} ms (Cholesky ok: {ok})",
            chol * 1e3
        );
        let bytes = (n * n * 8) as f64;
        println!(
            "SSBroyden2 matrix work per iteration, n = {n}: median {:.2} ms (min {:.2}; {:.0} MB matrix, \
             upper triangle read 2x and written 1x: {:.1} GB/s)",
            times[times.len() / 2] * 1e3,
            times[0] * 1e3,
            bytes / 1e6,
            1.5 * bytes / times[times.len() / 2] / 1e9
        );
    }
}
