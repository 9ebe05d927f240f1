//! Helpers shared by the model crate's integration tests.
#![allow(dead_code, missing_docs)]

use std::path::PathBuf;

use hemopinn_models::solver::VolumeBudget;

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

/// Every junction's volume in equals its volume out over the cycle (Newton tolerance), and the
/// budget is exact: inflow = outflow + change of the stored volume (round-off). Returns the
/// terminal outflow and its relative difference from the inflow (periodicity).
pub fn assert_conserves(b: &VolumeBudget) -> (f64, f64) {
    for (k, (vin, vout)) in b.node_in_m3.iter().zip(&b.node_out_m3).enumerate() {
        let rel = (vin - vout).abs() / vin.abs().max(1e-12);
        assert!(rel <= 1e-6, "junction {k}: in {vin:e}, out {vout:e} (relative {rel:e})");
    }
    let out: f64 = b.windkessel_m3.iter().sum();
    let stored = b.stored_end_m3 - b.stored_start_m3;
    assert!((b.inflow_m3 - out - stored).abs() <= 1e-8 * b.inflow_m3);
    (out, (b.inflow_m3 - out).abs() / b.inflow_m3)
}
