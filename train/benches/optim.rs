//! Cost of the SSBroyden2 inverse-Hessian update at the PINN's size (n ~ 2.8k): one
//! matrix-vector product (a read of the 63 MB dense H) and one fused rank-3 update (a read and
//! a write of H).
//! `cargo bench -p hemopinn-train --bench optim`.

use hemopinn_train::optim::ssbroyden::update;
use nalgebra::{DMatrix, DVector};

fn main() {
    for n in [1000usize, 2800] {
        let mut h = DMatrix::<f64>::identity(n, n);
        let mut times = Vec::new();
        for trial in 0..15 {
            let s = DVector::from_fn(n, |i, _| ((i + trial) as f64 * 0.37).sin());
            let y = DVector::from_fn(n, |i, _| (2.0 + (i % 7) as f64) * ((i + trial) as f64 * 0.37).sin());
            let g = DVector::from_fn(n, |i, _| -((i * (trial + 1)) as f64 * 0.11).cos());
            let t0 = std::time::Instant::now();
            let ok = update(&mut h, &s, &y, 0.7, &g);
            times.push(t0.elapsed().as_secs_f64());
            std::hint::black_box(ok);
        }
        times.sort_by(f64::total_cmp);
        let mut gemv = Vec::new();
        for _ in 0..15 {
            let g = DVector::from_fn(n, |i, _| (i as f64).cos());
            let t0 = std::time::Instant::now();
            std::hint::black_box(&h * &g);
            gemv.push(t0.elapsed().as_secs_f64());
        }
        gemv.sort_by(f64::total_cmp);
        println!(
            "H g (one read of H), n = {n}: median {:.2} ms",
            gemv[gemv.len() / 2] * 1e3
        );
        let bytes = (n * n * 8) as f64;
        println!(
            "SSBroyden2 update, n = {n}: median {:.2} ms ({:.0} MB matrix, 3 matrix traversals: {:.1} GB/s)",
            times[times.len() / 2] * 1e3,
            bytes / 1e6,
            3.0 * bytes / times[times.len() / 2] / 1e9
        );
    }
}
