//! Side by side on one model and one machine (issue 7): evaluation of 8 vessels x 101
//! positions x 256 times (206,848 points) with the candle runtime (f64, f32), the burn model
//! of the training crate (f64, f32; its forward pass also carries the x/t tangents), and
//! onnxruntime (Python, `benches/ort_eval.py`, f32 and f64 graphs, one thread).
//! `cargo bench --bench eval` (`HEMOPINN_PYTHON` as in `.ci/run`; onnxruntime is skipped,
//! with a message, when it cannot run).

use std::time::Instant;

use hemopinn_models::patient::Patient;
use hemopinn_runtime::{Model, Precision};
use hemopinn_train::network::Precision as TrainPrecision;
use hemopinn_train::problem::{Mode, Problem, Settings};

fn median_ms(mut f: impl FnMut(), runs: usize) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[runs / 2]
}

fn main() {
    let dir = std::env::temp_dir().join(format!("hemopinn-eval-bench-{}", std::process::id()));
    let (mut v, mut x, mut t, mut xi) = (vec![], vec![], vec![], vec![]);
    let mut problems = vec![];
    for precision in [TrainPrecision::F64, TrainPrecision::F32] {
        let settings = Settings {
            precision,
            ..Settings::default()
        };
        let (p, _) = Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings).unwrap();
        problems.push(p);
    }
    let p = &problems[0];
    let mut theta = p.initial();
    for (i, w) in theta.iter_mut().enumerate() {
        *w += 0.1 * ((i as f64) * 0.7).sin();
    }
    let model = p.freeze(&theta, serde_json::json!({}));
    hemopinn_export::write_all(&dir, &model).unwrap();
    for vessel in 0..8 {
        for k in 0..256 {
            for i in 0..101 {
                v.push(vessel);
                xi.push(i as f64 / 100.0);
                x.push((model.vessels[vessel].length_m * (i as f64 / 100.0)).min(model.vessels[vessel].length_m));
                t.push(k as f64 * model.period_s / 256.0);
            }
        }
    }
    let n = v.len();
    let pts = serde_json::json!({"vessel": v, "x": x, "t": t});
    std::fs::write(dir.join("points.json"), pts.to_string()).unwrap();
    println!("{n} points, one model (default patient, perturbed weights)");
    for (label, precision) in [("candle f64", Precision::F64), ("candle f32", Precision::F32)] {
        let m = Model::load(&dir.join("model.safetensors"), precision).unwrap();
        let ms = median_ms(
            || {
                std::hint::black_box(m.evaluate(&v, &x, &t).unwrap());
            },
            5,
        );
        println!("{label}: median {ms:.1} ms");
    }
    for (label, p) in [("burn f64", &problems[0]), ("burn f32", &problems[1])] {
        let ms = median_ms(
            || {
                std::hint::black_box(p.fields(&theta, &v, &xi, &t));
            },
            3,
        );
        println!("{label} (training crate, with tangents): median {ms:.1} ms");
    }
    let python = std::env::var("HEMOPINN_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/ort_eval.py");
    match std::process::Command::new(&python).arg(script).arg(&dir).output() {
        Ok(o) if o.status.success() => print!("{}", String::from_utf8_lossy(&o.stdout)),
        Ok(o) => println!("onnxruntime skipped: {}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => println!("onnxruntime skipped: cannot run {python}: {e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
