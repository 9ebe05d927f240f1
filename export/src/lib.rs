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

#[cfg(test)]
pub(crate) mod testing {
    use crate::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};
    use rand::{Rng, SeedableRng};

    /// A small random model: 3 vessels, M = 2, 2 x 6 tanh.
    pub fn model() -> FrozenModel {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut dense = |i: usize, o: usize| Dense {
            inputs: i,
            outputs: o,
            weight: (0..i * o).map(|_| rng.random::<f64>() - 0.5).collect(),
            bias: (0..o).map(|_| 0.1 * (rng.random::<f64>() - 0.5)).collect(),
        };
        let layers = vec![dense(6, 6), dense(6, 6), dense(6, 2)];
        FrozenModel {
            tree_id: "test".into(),
            patient_id: "p".into(),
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
            summary: serde_json::json!({"co_l_min": 5.0}),
        }
    }
}
