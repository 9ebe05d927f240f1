//! The `hemopinn-eval` binary's grid mode: its CSV is the runtime's evaluation to the bit, and
//! each bad argument is an error naming it.

use std::process::Command;

use hemopinn_runtime::{Model, Precision, clinical};

mod common;
use common::frozen;

/// Runs the binary; (success, stdout, stderr).
fn eval(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_hemopinn-eval"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8(o.stdout).unwrap(),
        String::from_utf8(o.stderr).unwrap(),
    )
}

#[test]
fn the_grid_is_the_runtimes_evaluation_and_bad_arguments_are_named() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("eval_bin_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.safetensors");
    std::fs::write(&path, hemopinn_export::weights::to_safetensors(&frozen()).unwrap()).unwrap();
    let m = path.to_str().unwrap();
    let (ok, out, err) = eval(&[m, "--grid", "3", "2", "f32"]);
    assert!(ok, "{err}");
    let model = Model::load(&path, Precision::F32).unwrap();
    let rows: Vec<Vec<f64>> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 8 * 3 * 2);
    for (v, chunk) in rows.chunks(6).enumerate() {
        let (xs, ts, f) = clinical::grid(&model, v, 3, 2).unwrap();
        for (k, row) in chunk.iter().enumerate() {
            let want = [v as f64, xs[k], ts[k], f.u[k], f.p[k], f.a[k], f.q[k]];
            for (g, w) in row.iter().zip(want) {
                assert_eq!(g.to_bits(), w.to_bits(), "vessel {v}, row {k}");
            }
        }
    }
    for (args, needle) in [
        (vec![m, "--grid", "1", "2", "f64"], "NX >= 2"),
        (vec![m, "--grid", "x", "2", "f64"], "NX 'x' is not a count"),
        (vec![m, "--grid", "3", "2", "f16"], "precision 'f16' is not f32 or f64"),
        (
            vec!["/nonexistent.safetensors", "--grid", "3", "2", "f64"],
            "/nonexistent.safetensors",
        ),
    ] {
        let (ok, _, err) = eval(&args);
        assert!(!ok && err.contains(needle), "{args:?}: {err}");
    }
}
