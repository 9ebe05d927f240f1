//! One loss + gradient evaluation of the SPEC network (10 -> 4 x 28 tanh -> 2, x and t
//! tangents) on burn flex in f64, N = 8192 points; `cargo bench -p hemopinn-train --bench
//! network`.

use burn::tensor::Tensor;
use hemopinn_train::network::{Points, Shape, loss_and_gradient, xavier};

fn main() {
    let shape = Shape::spec();
    let theta = xavier(&shape, 1);
    let n = 8192;
    let pts = Points {
        vessel: (0..n).map(|i| i % 8).collect(),
        xi: (0..n).map(|i| (i as f64 * 0.618).fract()).collect(),
        t: (0..n).map(|i| (i as f64 * 0.414).fract()).collect(),
        length_m: vec![0.04, 0.02, 0.039, 0.052, 0.034, 0.034, 0.422, 0.235],
        period_s: 1.0,
    };
    let loss =
        |v: Tensor<2>, dx: Tensor<2>, dt: Tensor<2>| (v.clone().mul(v) + dx.clone().mul(dx) + dt.clone().mul(dt)).sum();
    let mut times = Vec::new();
    for _ in 0..12 {
        let t0 = std::time::Instant::now();
        let (f, g) = loss_and_gradient(&shape, &theta, &pts, &loss);
        times.push(t0.elapsed().as_secs_f64());
        std::hint::black_box((f, g));
    }
    times.sort_by(f64::total_cmp);
    println!(
        "loss + gradient, spec network ({} parameters), N = {n}, f64, burn flex: median {:.1} ms (min {:.1})",
        shape.parameters(),
        times[6] * 1e3,
        times[0] * 1e3
    );
}
