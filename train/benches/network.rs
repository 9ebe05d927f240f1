//! Loss + gradient evaluation cost; `cargo bench -p hemopinn-train --bench network`.
//!
//! 1. The paper's network alone (10 -> 4 x 28 tanh -> 2, x and t tangents), N = 8192 points, f64.
//! 2. The whole default problem (`Problem::evaluate`: network, residuals, every boundary and
//!    data term, backward pass) on the default patient's design (4256 points; 3680 before
//!    the vessel-balance stations), f64 and f32.

use burn::tensor::Tensor;
use hemopinn_models::patient::Patient;
use hemopinn_train::network::{Points, Precision, Shape, loss_and_gradient, xavier};
use hemopinn_train::problem::{Mode, Problem, Settings};

fn median_ms(mut f: impl FnMut(), runs: usize) -> (f64, f64) {
    let mut times = Vec::new();
    for _ in 0..runs {
        let t0 = std::time::Instant::now();
        f();
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    (times[runs / 2], times[0])
}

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
    let (med, min) = median_ms(
        || {
            std::hint::black_box(loss_and_gradient(&shape, &theta, &pts, &loss));
        },
        13,
    );
    println!(
        "network only: loss + gradient, {} parameters, N = {n}, f64, burn flex: median {med:.1} ms (min {min:.1})",
        shape.parameters()
    );
    for precision in [Precision::F64, Precision::F32] {
        let settings = Settings {
            precision,
            ..Settings::default()
        };
        let (p, _) = Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings).unwrap();
        let mut x = p.initial();
        let mut k = 0.0;
        // A new point every call, as in training.
        let (med, min) = median_ms(
            || {
                k += 1.0;
                x[0] += 1e-6 * k;
                std::hint::black_box(p.evaluate(&x));
            },
            41,
        );
        println!(
            "default problem: loss terms + gradient, {} parameters, {} points, {precision:?}: median {med:.1} ms (min {min:.1})",
            p.parameters(),
            p.points()
        );
    }
}
