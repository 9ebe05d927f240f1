//! Helpers shared by the model crate's integration tests.
#![allow(dead_code, missing_docs)]

use std::path::PathBuf;

/// The reference data of the model crate's tests (`models/tests/data`).
pub fn test_data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// Reads whitespace-separated numeric columns.
pub fn read_columns(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// Linear interpolation of a periodic trace sampled at `n` uniform points over `period`.
pub fn periodic_at(trace: &[f64], period: f64, t: f64) -> f64 {
    let n = trace.len();
    let s = t.rem_euclid(period) / period * n as f64;
    let i = s.floor() as usize % n;
    let w = s - s.floor();
    trace[i] + w * (trace[(i + 1) % n] - trace[i])
}
