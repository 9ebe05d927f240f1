//! Cost of the SSBroyden2 inverse-Hessian work per iteration at the PINN's size (n ~ 2.8k),
//! for f64 and f32 entries: one pass over the packed upper triangle that applies the last
//! iteration's deferred rank-3 update and yields H g (a read and a write of it), and the new
//! update's O(n) work; and step 5's positive-definiteness check (a Cholesky factorisation of
//! the f64 matrix). `cargo bench -p hemopinn-inverse --bench optim`.

use hemopinn_inverse::optim::inverse_hessian::{InverseHessian, Storage};
use hemopinn_inverse::optim::ssbroyden::iteration_work;
use nalgebra::{DMatrix, DVector};

fn main() {
    for n in [1000usize, 2844] {
        for storage in [Storage::F64, Storage::F32] {
            let mut h = InverseHessian::identity(n, storage);
            let mut times = Vec::new();
            let mut hg = DVector::from_fn(n, |i, _| -(i as f64 * 0.11).cos());
            for trial in 0..61 {
                let s = DVector::from_fn(n, |i, _| ((i + trial) as f64 * 0.37).sin());
                let y = DVector::from_fn(n, |i, _| (2.0 + (i % 7) as f64) * ((i + trial) as f64 * 0.37).sin());
                let g_old = DVector::from_fn(n, |i, _| -((i * (trial + 1)) as f64 * 0.11).cos());
                let g_new = &g_old + &y;
                let t0 = std::time::Instant::now();
                hg = iteration_work(&mut h, &s, &y, 0.7, &g_old, &hg, g_new.as_slice());
                times.push(t0.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let bytes = (n * (n + 1) / 2) as f64 * if storage == Storage::F64 { 8.0 } else { 4.0 };
            println!(
                "SSBroyden2 matrix work per iteration, n = {n}, {storage:?} entries: median {:.2} ms (min {:.2}; \
                 {:.0} MB triangle read and written once: {:.1} GB/s)",
                times[times.len() / 2] * 1e3,
                times[0] * 1e3,
                bytes / 1e6,
                2.0 * bytes / times[times.len() / 2] / 1e9
            );
        }
        // Step 5 (every 500 iterations), on a positive-definite H (one that is not fails
        // early and costs little).
        let b = DMatrix::<f64>::from_fn(n, n, |i, j| {
            (((i * 31 + j * 17) % 101) as f64 / 101.0 - 0.5) / (n as f64).sqrt()
        });
        let h = InverseHessian::from_upper(&(&b * b.transpose() + DMatrix::<f64>::identity(n, n)), Storage::F32);
        let t0 = std::time::Instant::now();
        let ok = h.is_positive_definite();
        println!(
            "positive-definiteness check, n = {n}: {:.0} ms (positive definite: {ok})",
            t0.elapsed().as_secs_f64() * 1e3
        );
    }
}
