//! An export: `model.safetensors`, `model.onnx`, `model.f64.onnx` and the card `model.json`
//! written into one folder (feature `onnx`).

use std::path::Path;

use sha2::{Digest, Sha256};

use crate::model::FrozenModel;
use crate::{ExportError, onnx, weights, write_atomic};

/// The files of an export.
pub const FILES: [&str; 4] = ["model.safetensors", "model.onnx", "model.f64.onnx", "model.json"];

/// Writes `model.safetensors`, `model.onnx` (f32), `model.f64.onnx` and `model.json` into
/// `dir`, each atomically. The same model gives byte-identical files.
pub fn write_all(dir: &Path, model: &FrozenModel) -> Result<(), ExportError> {
    model.validate()?;
    let st = weights::to_safetensors(model)?;
    let o32 = onnx::to_onnx(model, onnx::Precision::F32)?;
    let o64 = onnx::to_onnx(model, onnx::Precision::F64)?;
    let hash = |b: &[u8]| {
        let d = Sha256::digest(b);
        d.iter().map(|x| format!("{x:02x}")).collect::<String>()
    };
    let file = |b: &[u8]| serde_json::json!({"sha256": hash(b), "bytes": b.len()});
    let card = serde_json::json!({
        "format": weights::FORMAT,
        "schema_version": weights::SCHEMA_VERSION,
        "tree_id": model.tree_id,
        "patient_id": model.patient_id,
        "inputs": {"vessel": "int64 index 0..V-1 (see vessels)", "x": "m, in [0, L]", "t": "s (periodic, T below)"},
        "outputs": {"u": "m/s", "P": "Pa", "A": "m^2", "Q": "m^3/s"},
        "period_s": model.period_s,
        "heart_rate_bpm": 60.0 / model.period_s,
        "lambdas": model.lambdas,
        "sites": model.sites,
        "vessels": model.vessels.iter().map(|v| serde_json::json!({"id": v.id, "name": v.name, "length_m": v.length_m})).collect::<Vec<_>>(),
        "card": model.card,
        "training": model.summary,
        "onnx": {"opset": onnx::OPSET, "ir_version": onnx::IR_VERSION},
        "files": {
            "model.safetensors": file(&st),
            "model.onnx": file(&o32),
            "model.f64.onnx": file(&o64),
        },
    });
    let mut card = serde_json::to_string_pretty(&card).expect("JSON values serialise");
    card.push('\n');
    write_atomic(&dir.join("model.safetensors"), &st)?;
    write_atomic(&dir.join("model.onnx"), &o32)?;
    write_atomic(&dir.join("model.f64.onnx"), &o64)?;
    write_atomic(&dir.join("model.json"), card.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::reference_model;

    /// `models/reference/tiny/` holds exactly what `write_all(reference_model())` writes
    /// (`HEMOPINN_WRITE_REFERENCE=1 cargo test -p hemopinn-export` rewrites it).
    #[test]
    fn committed_reference_files_are_regenerated_byte_identically() {
        let dir = std::env::temp_dir().join(format!("hemopinn-ref-{}", std::process::id()));
        write_all(&dir, &reference_model()).unwrap();
        let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/reference/tiny");
        if std::env::var_os("HEMOPINN_WRITE_REFERENCE").is_some() {
            write_all(&committed, &reference_model()).unwrap();
        }
        for f in FILES {
            let (a, b) = (std::fs::read(dir.join(f)).unwrap(), std::fs::read(committed.join(f)));
            assert_eq!(Some(a), b.ok(), "{f} differs from models/reference/tiny/{f}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
