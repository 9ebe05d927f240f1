//! The exported files against the Python reference tools: `tests/python/check_export.py` runs
//! onnx.checker, onnxruntime (f32 and f64 graphs) at 10,000 random (vessel, x, t) points
//! against the Rust evaluation of the same model, the composite f64 atan over [-1e308, 1e308],
//! and reads the safetensors file with the `safetensors` package.
//!
//! The interpreter: `$HEMOPINN_PYTHON` (`.ci/run` creates a venv with numpy, onnx,
//! onnxruntime and safetensors and sets it), else `python3`.

use std::process::Command;

use hemopinn_export::onnx::{Precision, atan_graph};
use hemopinn_models::patient::Patient;
use hemopinn_train::problem::{Mode, Problem, Settings};
use rand::{Rng, SeedableRng};

#[test]
fn onnxruntime_and_safetensors_agree_with_the_rust_evaluation() {
    // A model with non-trivial weights: the default clinical problem, perturbed.
    let (p, _) = Problem::for_patient(&Patient::default_patient(), Mode::Clinical, Settings::default()).unwrap();
    let mut x = p.initial();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.2 * ((i as f64) * 0.37).sin();
    }
    let model = p.freeze(&x, serde_json::json!({"note": "perturbed initial weights"}));
    let dir = std::env::temp_dir().join(format!("hemopinn-export-{}", std::process::id()));
    hemopinn_export::write_all(&dir, &model).unwrap();
    hemopinn_export::write_atomic(&dir.join("atan.f64.onnx"), &atan_graph(Precision::F64).unwrap()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let n = 10_000;
    let (mut vessel, mut xs, mut ts) = (vec![], vec![], vec![]);
    let (mut u, mut pr, mut a, mut q) = (vec![], vec![], vec![], vec![]);
    for _ in 0..n {
        let v = rng.random_range(0..model.vessels.len());
        let xm = rng.random::<f64>() * model.vessels[v].length_m;
        let t = rng.random::<f64>() * model.period_s;
        let f = model.evaluate(v, xm, t).unwrap();
        vessel.push(v);
        xs.push(xm);
        ts.push(t);
        u.push(f.u);
        pr.push(f.p);
        a.push(f.a);
        q.push(f.q);
    }
    let pts = serde_json::json!({"vessel": vessel, "x": xs, "t": ts, "u": u, "P": pr, "A": a, "Q": q});
    std::fs::write(dir.join("points.json"), pts.to_string()).unwrap();
    let python = std::env::var("HEMOPINN_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/check_export.py");
    let out = Command::new(&python)
        .arg(script)
        .arg(&dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e} (run `bash .ci/run`, which sets HEMOPINN_PYTHON)"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(
        out.status.success(),
        "check_export.py failed (numpy, onnx, onnxruntime, safetensors needed: `bash .ci/run` installs them):\n{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
