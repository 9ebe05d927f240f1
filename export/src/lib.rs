//! # hemopinn-export
//!
//! The frozen per-patient model ([`model::FrozenModel`], checked by [`FrozenModel::validate`]) and its
//! files: `model.safetensors` ([`weights`]: the one writer and reader of the format, schema in
//! `export/SCHEMA.md`), and with the default feature `onnx`, `model.onnx` / `model.f64.onnx`
//! (`onnx`: the whole model as one graph) and `model.json` (the card), all written by
//! `write_all`. The default feature `evaluate` adds the plain-Rust f64 evaluation
//! (`evaluate`), the reference of every format. Light on purpose: no burn, no candle; without
//! default features, no protobuf and no models crate (what the edge runtime takes).

#[cfg(feature = "c")]
pub mod c_kernel;
pub mod card;
mod error;
#[cfg(feature = "evaluate")]
pub mod evaluate;
#[cfg(feature = "onnx")]
mod files;
#[cfg(any(test, feature = "fixture"))]
mod fixture;
pub mod model;
#[cfg(feature = "onnx")]
pub mod onnx;
pub mod point;
pub mod summary;
pub mod tables;
mod validate;
pub mod weights;

use std::path::Path;

pub use card::Card;
pub use error::ExportError;
#[cfg(feature = "onnx")]
pub use files::{FILES, write_all};
#[cfg(feature = "fixture")]
pub use fixture::reference_model;
pub use model::FrozenModel;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Serialises `value` as pretty JSON (with a final newline) and writes it atomically
/// ([`write_atomic`]).
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), ExportError> {
    // The project's types serialise infallibly (string keys only; non-finite floats become null).
    let mut text = serde_json::to_string_pretty(value).expect("hemopinn types serialise to JSON");
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
