//! Fuzz target: arbitrary bytes as `model.safetensors`. Loading must return Ok or Err, and a
//! model that loads must evaluate a point without panicking.
#![no_main]

use hemopinn_runtime::{Model, Precision};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = Model::from_bytes(data, Precision::F64) {
        let _ = m.evaluate(&[0], &[0.0], &[0.0]);
    }
});
