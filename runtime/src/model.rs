//! Loading `model.safetensors` (memory-mapped) into candle tensors, with the schema checks of
//! `export/SCHEMA.md`, and the batched evaluation of u, P, A, Q.

use std::collections::BTreeMap;
use std::path::Path;

use candle_core::safetensors::Load;
use candle_core::{DType, Device, Tensor};
use safetensors::SafeTensors;
use safetensors::tensor::Dtype as StDtype;

use crate::RuntimeError;
use crate::atan::Atan;
use crate::tanh::FastTanh;

/// The schema major version this runtime reads.
pub const SCHEMA_MAJOR: &str = "1";

/// Points per evaluation chunk.
const CHUNK: usize = 4096;

/// Evaluation precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// float32 (weights rounded once at load).
    F32,
    /// float64 (the file's own precision).
    F64,
}

impl Precision {
    fn dtype(self) -> DType {
        match self {
            Self::F32 => DType::F32,
            Self::F64 => DType::F64,
        }
    }
}

/// A vessel of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Vessel {
    /// Id in the tree file.
    pub id: u32,
    /// Anatomical name.
    pub name: String,
    /// Length, m.
    pub length_m: f64,
}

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
    precision: Precision,
    device: Device,
    /// Layers (W with the first layer's rows ordered [cos k w t..., sin k w t..., xi, e], b).
    layers: Vec<(Tensor, Tensor)>,
    /// Per-vessel tables [V]: length, r0, r1 - r0, 1/(rho c^2), u offset, u scale, embedding.
    tables: [Tensor; 7],
    harmonics: usize,
    period_s: f64,
    p_offset: f64,
    p_scale: f64,
    law: [f64; 5],
    vessels: Vec<Vessel>,
    sites: BTreeMap<String, (usize, f64)>,
    lambdas: [f64; 3],
    metadata: BTreeMap<String, String>,
}

fn schema(msg: String) -> RuntimeError {
    RuntimeError::Schema(msg)
}

/// f64 values of a named tensor with the expected shape.
fn read(st: &SafeTensors, name: &str, shape: &[usize]) -> Result<Vec<f64>, RuntimeError> {
    let view = st
        .tensor(name)
        .map_err(|_| schema(format!("missing tensor '{name}'")))?;
    if view.dtype() != StDtype::F64 {
        return Err(schema(format!("tensor '{name}' is {:?}, expected F64", view.dtype())));
    }
    if view.shape() != shape {
        return Err(schema(format!(
            "tensor '{name}' has shape {:?}, expected {shape:?}",
            view.shape()
        )));
    }
    let t = view.load(&Device::Cpu)?;
    let v: Vec<f64> = t.flatten_all()?.to_vec1()?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err(RuntimeError::Invalid(format!("tensor '{name}' contains NaN or Inf")));
    }
    Ok(v)
}

impl Model {
    /// Loads `path` (memory-mapped) for evaluation in `precision`.
    pub fn load(path: &Path, precision: Precision) -> Result<Self, RuntimeError> {
        let file = std::fs::File::open(path).map_err(|e| RuntimeError::Io(format!("{}: {e}", path.display())))?;
        // SAFETY: the map is read-only and lives only while this function parses it. hemopinn
        // writes model files by rename, so a concurrent export replaces the file instead of
        // changing the mapped bytes.
        let mmap =
            unsafe { memmap2::Mmap::map(&file) }.map_err(|e| RuntimeError::Io(format!("{}: {e}", path.display())))?;
        Self::from_bytes(&mmap, precision)
    }

    /// Parses a model from the bytes of a `model.safetensors` file.
    pub fn from_bytes(bytes: &[u8], precision: Precision) -> Result<Self, RuntimeError> {
        let (_, header) = SafeTensors::read_metadata(bytes)?;
        let metadata: BTreeMap<String, String> = header
            .metadata()
            .clone()
            .ok_or_else(|| schema("no __metadata__ (not a hemopinn model)".into()))?
            .into_iter()
            .collect();
        let get = |k: &str| {
            metadata
                .get(k)
                .cloned()
                .ok_or_else(|| schema(format!("metadata key '{k}' missing")))
        };
        if get("format")? != "hemopinn-frozen-model" {
            return Err(schema(format!(
                "format '{}' is not hemopinn-frozen-model",
                get("format")?
            )));
        }
        let version = get("schema_version")?;
        if version.split('.').next() != Some(SCHEMA_MAJOR) {
            return Err(schema(format!(
                "schema version {version}: this runtime reads major version {SCHEMA_MAJOR}"
            )));
        }
        let st = SafeTensors::deserialize(bytes)?;
        let int = |k: &str| -> Result<usize, RuntimeError> {
            get(k)?
                .parse()
                .map_err(|_| schema(format!("metadata '{k}' is not an integer")))
        };
        let (harmonics, nl) = (int("harmonics")?, int("layers")?);
        let names: Vec<String> =
            serde_json::from_str(&get("vessel_names")?).map_err(|e| schema(format!("metadata 'vessel_names': {e}")))?;
        let sites: BTreeMap<String, (usize, f64)> =
            serde_json::from_str(&get("sites")?).map_err(|e| schema(format!("metadata 'sites': {e}")))?;
        let nv = names.len();
        if nv == 0 || nl == 0 {
            return Err(schema("no vessels or no layers".into()));
        }
        let dtype = precision.dtype();
        let device = Device::Cpu;
        let to = |v: Vec<f64>, shape: &[usize]| -> Result<Tensor, RuntimeError> {
            Ok(Tensor::from_vec(v, shape, &device)?.to_dtype(dtype)?)
        };
        let mut layers = Vec::new();
        let mut width = 2 * harmonics + 2;
        for i in 0..nl {
            let name = format!("net.{i}.weight");
            let shape = st
                .tensor(&name)
                .map_err(|_| schema(format!("missing tensor '{name}'")))?
                .shape()
                .to_vec();
            if shape.len() != 2 || shape[0] != width {
                return Err(schema(format!(
                    "tensor '{name}' has shape {shape:?}, expected [{width}, _]"
                )));
            }
            let mut w = read(&st, &name, &shape)?;
            let b = read(&st, &format!("net.{i}.bias"), &[shape[1]])?;
            if i == 0 {
                // File order cos1, sin1, cos2, ...; ours [cos..., sin..., xi, e].
                let m = harmonics;
                let order = (0..m)
                    .map(|k| 2 * k)
                    .chain((0..m).map(|k| 2 * k + 1))
                    .chain([2 * m, 2 * m + 1]);
                w = order
                    .flat_map(|r| w[r * shape[1]..(r + 1) * shape[1]].to_vec())
                    .collect();
            }
            layers.push((to(w, &shape)?, to(b, &[1, shape[1]])?));
            width = shape[1];
        }
        if width != 2 {
            return Err(schema(format!("the last layer has {width} outputs, expected 2")));
        }
        let col = |n: &str| read(&st, n, &[nv]);
        let length = col("vessel.length_m")?;
        let r0 = col("vessel.radius_proximal_m")?;
        let r1 = col("vessel.radius_distal_m")?;
        let pwv = col("vessel.pwv_m_s")?;
        let rho = read(&st, "blood.density_kg_m3", &[1])?[0];
        let ids = st
            .tensor("vessel.id")
            .map_err(|_| schema("missing tensor 'vessel.id'".into()))?;
        if ids.dtype() != StDtype::I64 || ids.shape() != [nv] {
            return Err(schema(format!("tensor 'vessel.id' must be I64 [{nv}]")));
        }
        let ids: Vec<i64> = ids.load(&device)?.to_vec1()?;
        let positive = length
            .iter()
            .chain(&r0)
            .chain(&r1)
            .chain(&pwv)
            .chain([&rho])
            .all(|v| *v > 0.0);
        if !positive {
            return Err(RuntimeError::Invalid(
                "lengths, radii, PWV and density must be positive".into(),
            ));
        }
        let slope: Vec<f64> = r0.iter().zip(&r1).map(|(a, b)| b - a).collect();
        let inv_k: Vec<f64> = pwv.iter().map(|c| 1.0 / (rho * c * c)).collect();
        let tables = [
            to(length.clone(), &[nv])?,
            to(r0, &[nv])?,
            to(slope, &[nv])?,
            to(inv_k, &[nv])?,
            to(col("vessel.u_offset_m_s")?, &[nv])?,
            to(col("vessel.u_scale_m_s")?, &[nv])?,
            to(read(&st, "net.embedding", &[nv])?, &[nv])?,
        ];
        let p = read(&st, "scale.pressure_pa", &[2])?;
        let l = read(&st, "lambda", &[3])?;
        let law = read(&st, "law.reymond", &[5])?;
        let period_s = read(&st, "time.period_s", &[1])?[0];
        if !(period_s > 0.0 && p[1] > 0.0 && law[3] > 0.0) {
            return Err(RuntimeError::Invalid(
                "period, pressure scale and P_w must be positive".into(),
            ));
        }
        for (name, &(v, xi)) in &sites {
            if v >= nv || !(0.0..=1.0).contains(&xi) {
                return Err(schema(format!("site '{name}': vessel {v} / xi {xi} out of range")));
            }
        }
        let vessels = (0..nv)
            .map(|k| Vessel {
                id: ids[k] as u32,
                name: names[k].clone(),
                length_m: length[k],
            })
            .collect();
        Ok(Self {
            precision,
            device,
            layers,
            tables,
            harmonics,
            period_s,
            p_offset: p[0],
            p_scale: p[1],
            law: [law[0], law[1], law[2], law[3], law[4]],
            vessels,
            sites,
            lambdas: [l[0], l[1], l[2]],
            metadata,
        })
    }

    /// The vessels, in model order.
    pub fn vessels(&self) -> &[Vessel] {
        &self.vessels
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

    /// The file's metadata strings.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// The vessel index of an id or a name (case-insensitive).
    pub fn vessel_index(&self, key: &str) -> Result<usize, RuntimeError> {
        self.vessels
            .iter()
            .position(|v| v.id.to_string() == key || v.name.eq_ignore_ascii_case(key))
            .ok_or_else(|| {
                RuntimeError::Input(format!(
                    "no vessel '{key}': the model has ids {:?}",
                    self.vessels.iter().map(|v| v.id).collect::<Vec<_>>()
                ))
            })
    }

    /// u, P, A, Q at the points (vessel index, x in m, t in s). Out-of-range vessels and x
    /// outside [0, L] are errors naming the point.
    pub fn evaluate(&self, vessel: &[usize], x: &[f64], t: &[f64]) -> Result<Fields, RuntimeError> {
        let n = vessel.len();
        if x.len() != n || t.len() != n {
            return Err(RuntimeError::Input(format!(
                "{n} vessels, {} positions and {} times: the three must have the same length",
                x.len(),
                t.len()
            )));
        }
        for i in 0..n {
            let Some(v) = self.vessels.get(vessel[i]) else {
                return Err(RuntimeError::Input(format!(
                    "point {i}: vessel index {} out of range (the model has {} vessels)",
                    vessel[i],
                    self.vessels.len()
                )));
            };
            if !(x[i].is_finite() && (0.0..=v.length_m).contains(&x[i])) {
                return Err(RuntimeError::Input(format!(
                    "point {i}: x = {} m outside [0, {}] m of vessel {} ({})",
                    x[i], v.length_m, v.id, v.name
                )));
            }
            if !t[i].is_finite() {
                return Err(RuntimeError::Input(format!("point {i}: t = {} is not finite", t[i])));
            }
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

    fn forward(&self, vessel: &[usize], x: &[f64], t: &[f64]) -> candle_core::Result<Fields> {
        let (dev, dt) = (&self.device, self.precision.dtype());
        let n = vessel.len();
        let idx = Tensor::from_vec(vessel.iter().map(|&v| v as u32).collect::<Vec<u32>>(), n, dev)?;
        let g = |k: usize| self.tables[k].index_select(&idx, 0);
        let (len, r0, slope, inv_k, u_off, u_scale, emb) = (g(0)?, g(1)?, g(2)?, g(3)?, g(4)?, g(5)?, g(6)?);
        let xt = Tensor::from_slice(x, n, dev)?.to_dtype(dt)?;
        let tt = Tensor::from_slice(t, (n, 1), dev)?.to_dtype(dt)?;
        let xi = xt.div(&len)?;
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let kw: Vec<f64> = (1..=self.harmonics).map(|k| k as f64 * w).collect();
        let kw = Tensor::from_vec(kw, (1, self.harmonics), dev)?.to_dtype(dt)?;
        let phase = tt.broadcast_mul(&kw)?;
        let mut h = Tensor::cat(
            &[phase.cos()?, phase.sin()?, xi.reshape((n, 1))?, emb.reshape((n, 1))?],
            1,
        )?;
        let last = self.layers.len() - 1;
        for (l, (wm, b)) in self.layers.iter().enumerate() {
            let z = h.matmul(wm)?.broadcast_add(b)?;
            h = if l == last {
                z
            } else {
                z.contiguous()?.apply_op1_no_bwd(&FastTanh)?
            };
        }
        let uh = h.narrow(1, 0, 1)?.reshape(n)?;
        let ph = h.narrow(1, 1, 1)?.reshape(n)?;
        let u = (u_off + u_scale.mul(&uh)?)?;
        let p = ((ph * self.p_scale)? + self.p_offset)?;
        let [a, b, pm, pw, pref] = self.law;
        let r = (r0 + slope.mul(&xi)?)?;
        let a_ref = (r.sqr()? * std::f64::consts::PI)?;
        let z = ((&p - pm)? / pw)?;
        let at = z.contiguous()?.apply_op1_no_bwd(&Atan)?;
        let g = (((&p - pref)? * a)? + ((at - ((pref - pm) / pw).atan())? * (b * pw))?)?;
        let area = a_ref.mul(&(g.mul(&inv_k)? + 1.0)?)?;
        let q = u.mul(&area)?;
        let v = |t: Tensor| -> candle_core::Result<Vec<f64>> { t.to_dtype(DType::F64)?.to_vec1() };
        Ok(Fields {
            u: v(u)?,
            p: v(p)?,
            a: v(area)?,
            q: v(q)?,
        })
    }
}
