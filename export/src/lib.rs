//! # hemopinn-export
//!
//! The frozen per-patient model ([`model::FrozenModel`]) with its plain-Rust f64 evaluation,
//! and its files: `model.safetensors` ([`weights`], schema in `export/SCHEMA.md`),
//! `model.onnx` / `model.f64.onnx` ([`onnx`]: the whole model as one graph) and `model.json`
//! (the human-readable card). Light on purpose: no burn, no candle.

pub mod model;
pub mod onnx;
pub mod weights;

use std::path::Path;

use sha2::{Digest, Sha256};

pub use model::FrozenModel;

/// Errors of export and loading.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The model is inconsistent or not finite.
    #[error("invalid model: {0}")]
    Invalid(String),
    /// A file does not follow the schema.
    #[error("not a valid hemopinn model file: {0}")]
    Schema(String),
    /// An evaluation input is out of range.
    #[error("{0}")]
    Input(String),
    /// safetensors failed.
    #[error("safetensors: {0}")]
    Safetensors(#[from] safetensors::SafeTensorError),
    /// protobuf failed.
    #[error("protobuf: {0}")]
    Protobuf(#[from] protobuf::Error),
    /// File system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.display().to_string(),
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

/// The small frozen reference model committed in `models/reference/tiny/` (3 vessels, M = 2,
/// 2 x 6 tanh, weights from a fixed seed): the test fixture of the exporters, the runtime and
/// the burn-onnx import round trip.
pub fn reference_model() -> FrozenModel {
    use model::{Dense, Law, Multipliers, VesselTable};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut dense = |i: usize, o: usize| Dense {
        inputs: i,
        outputs: o,
        weight: (0..i * o).map(|_| rng.random::<f64>() - 0.5).collect(),
        bias: (0..o).map(|_| 0.1 * (rng.random::<f64>() - 0.5)).collect(),
    };
    let layers = vec![dense(6, 6), dense(6, 6), dense(6, 2)];
    FrozenModel {
        tree_id: "reference-tiny".into(),
        patient_id: "none".into(),
        harmonics: 2,
        period_s: 0.9,
        layers,
        embedding: vec![-1.0, 0.0, 1.0],
        vessels: (0..3)
            .map(|k| VesselTable {
                id: k as u32 + 1,
                name: format!("vessel {k}"),
                length_m: 0.05 * (k + 1) as f64,
                radius_proximal_m: 0.01,
                radius_distal_m: 0.008,
                pwv_m_s: 5.0 + k as f64,
                u_offset_m_s: 0.2,
                u_scale_m_s: 0.5,
            })
            .collect(),
        p_offset_pa: 13000.0,
        p_scale_pa: 3000.0,
        density_kg_m3: 1050.0,
        law: Law {
            a: 0.4,
            b: 5.0,
            p_m_pa: 2666.4,
            p_w_pa: 3999.7,
            p_ref_pa: 13332.2,
        },
        lambdas: Multipliers {
            u: 1.1,
            rt: 1.0,
            ct: 1.0,
        },
        sites: [("cuff".to_string(), (1, 0.8))].into_iter().collect(),
        summary: serde_json::json!({"note": "reference model with seeded random weights"}),
    }
}

#[cfg(test)]
pub(crate) mod testing {
    /// The reference model.
    pub fn model() -> crate::FrozenModel {
        crate::reference_model()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
