//! Loading `model.safetensors` (memory-mapped) through the export crate's reader
//! ([`hemopinn_export::weights::ModelFile`], which checks the schema of `export/SCHEMA.md`)
//! into candle tensors, and the batched evaluation of u, P, A, Q (the tensor pass is in
//! `forward.rs`).

use std::collections::BTreeMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use hemopinn_export::model::Law;
pub use hemopinn_export::point::Vessel;
use hemopinn_export::point::{check_point, vessel_at};
use hemopinn_export::weights::ModelFile;

use crate::RuntimeError;
use crate::mlp::Mlp;
use crate::precision::Precision;

/// Points per evaluation chunk.
const CHUNK: usize = 4096;

/// u (m/s), P (Pa), A (m^2), Q (m^3/s) at a batch of points.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fields {
    /// Velocity.
    pub u: Vec<f64>,
    /// Pressure.
    pub p: Vec<f64>,
    /// Area.
    pub a: Vec<f64>,
    /// Flow.
    pub q: Vec<f64>,
}

/// A loaded model, ready to evaluate on the CPU.
pub struct Model {
    pub(crate) precision: Precision,
    pub(crate) device: Device,
    /// The dense layers as one fused op (W with the first layer's rows ordered
    /// [cos k w t..., sin k w t..., xi, e], b).
    pub(crate) mlp: Mlp,
    /// Per-vessel tables [V]: length, r0, r1 - r0, 1/(rho c^2), u offset, u scale, embedding.
    pub(crate) tables: [Tensor; 7],
    pub(crate) harmonics: usize,
    pub(crate) period_s: f64,
    pub(crate) p_offset: f64,
    pub(crate) p_scale: f64,
    pub(crate) law: Law,
    vessels: Vec<Vessel>,
    sites: BTreeMap<String, (usize, f64)>,
    lambdas: [f64; 3],
    card: Option<hemopinn_export::Card>,
    metadata: BTreeMap<String, String>,
}

impl Model {
    /// Loads `path` for evaluation in `precision`: memory-mapped on Unix and Windows, read
    /// into memory elsewhere (WebAssembly/WASI has no memory maps).
    pub fn load(path: &Path, precision: Precision) -> Result<Self, RuntimeError> {
        let io = |source| RuntimeError::Io {
            path: path.to_path_buf(),
            source,
        };
        #[cfg(any(unix, windows))]
        {
            let file = std::fs::File::open(path).map_err(io)?;
            // SAFETY: the map is read-only and lives only while this function parses it.
            // hemopinn writes model files by rename, so a concurrent export replaces the file
            // instead of changing the mapped bytes.
            let mmap = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
            Self::from_bytes(&mmap, precision)
        }
        #[cfg(not(any(unix, windows)))]
        {
            Self::from_bytes(&std::fs::read(path).map_err(io)?, precision)
        }
    }

    /// Parses a model from the bytes of a `model.safetensors` file.
    pub fn from_bytes(bytes: &[u8], precision: Precision) -> Result<Self, RuntimeError> {
        let ModelFile { model, metadata } = ModelFile::from_bytes(bytes)?;
        let (dtype, device) = (precision.dtype(), Device::Cpu);
        let to = |v: Vec<f64>, shape: &[usize]| -> Result<Tensor, RuntimeError> {
            Ok(Tensor::from_vec(v, shape, &device)?.to_dtype(dtype)?)
        };
        let layers: Vec<_> = model
            .layers
            .iter()
            .enumerate()
            .map(|(l, d)| (d.inputs, d.outputs, model.grouped_weights(l), d.bias.clone()))
            .collect();
        let mlp = Mlp::new(&layers, precision);
        let t = model.gather_tables();
        let nv = model.vessels.len();
        let tables = [
            to(t.length_m, &[nv])?,
            to(t.radius_proximal_m, &[nv])?,
            to(t.radius_slope_m, &[nv])?,
            to(t.inverse_stiffness_per_pa, &[nv])?,
            to(t.u_offset_m_s, &[nv])?,
            to(t.u_scale_m_s, &[nv])?,
            to(t.embedding, &[nv])?,
        ];
        let vessels = model
            .vessels
            .into_iter()
            .map(|v| Vessel {
                id: v.id,
                name: v.name,
                length_m: v.length_m,
            })
            .collect();
        let l = model.lambdas;
        Ok(Self {
            precision,
            device,
            mlp,
            tables,
            harmonics: model.harmonics,
            period_s: model.period_s,
            p_offset: model.p_offset_pa,
            p_scale: model.p_scale_pa,
            law: model.law,
            vessels,
            sites: model.sites,
            lambdas: [l.u, l.rt, l.ct],
            card: model.card,
            metadata,
        })
    }

    /// The vessels, in model order.
    pub fn vessels(&self) -> &[Vessel] {
        &self.vessels
    }

    /// The vessel at `index`, or an error naming the index.
    pub fn vessel(&self, index: usize) -> Result<&Vessel, RuntimeError> {
        Ok(vessel_at(&self.vessels, index)?)
    }

    /// Named sites: name -> (vessel index, xi).
    pub fn sites(&self) -> &BTreeMap<String, (usize, f64)> {
        &self.sites
    }

    /// The learned multipliers (lambda_u, lambda_RT, lambda_CT).
    pub fn lambdas(&self) -> [f64; 3] {
        self.lambdas
    }

    /// Cardiac period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The model card: the estimates with their 90% intervals, the cuff fit and the checks of
    /// the training run (none in files before schema 1.2).
    pub fn card(&self) -> Option<&hemopinn_export::Card> {
        self.card.as_ref()
    }

    /// The file's metadata strings.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// The vessel index of an id or a name (case-insensitive).
    pub fn vessel_index(&self, key: &str) -> Result<usize, RuntimeError> {
        self.vessels
            .iter()
            .position(|v| v.id.to_string() == key || v.name.eq_ignore_ascii_case(key))
            .ok_or_else(|| RuntimeError::UnknownVessel {
                key: key.into(),
                ids: self.vessels.iter().map(|v| v.id).collect(),
            })
    }

    /// u, P, A, Q at the points (vessel index, x in m, t in s). Out-of-range vessels and x
    /// outside [0, L] are errors naming the point.
    pub fn evaluate(&self, vessel: &[usize], x: &[f64], t: &[f64]) -> Result<Fields, RuntimeError> {
        let n = vessel.len();
        if x.len() != n || t.len() != n {
            return Err(RuntimeError::Lengths {
                vessels: n,
                positions: x.len(),
                times: t.len(),
            });
        }
        for point in 0..n {
            check_point(&self.vessels, vessel[point], x[point], t[point])
                .map_err(|error| RuntimeError::Point { point, error })?;
        }
        // Chunks keep each layer's activations in cache (a 206,848-point batch is 23 MB per
        // layer in f32).
        let mut out = Fields::default();
        for start in (0..n).step_by(CHUNK) {
            let end = (start + CHUNK).min(n);
            let f = self.forward(&vessel[start..end], &x[start..end], &t[start..end])?;
            out.u.extend(f.u);
            out.p.extend(f.p);
            out.a.extend(f.a);
            out.q.extend(f.q);
        }
        Ok(out)
    }
}
