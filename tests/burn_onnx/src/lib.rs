//! The reference model's f32 `model.onnx` imported by burn's ONNX importer: `tiny.rs` and
//! `tiny.bpk` were generated once by burn-onnx 0.22.0 (`ModelGen`, `LoadStrategy::Bytes`) and
//! committed, so that CI does not compile burn a second time for a build script (measured:
//! the one-off generator build took 20 min on this 2-core machine while other work ran).

pub mod tiny;

/// The imported model's weights (burnpack).
pub const WEIGHTS: &[u8] = include_bytes!("tiny.bpk");
