//! Reading `model.safetensors` back: the header's format and schema version, every tensor of
//! `export/SCHEMA.md` with its dtype and shape, then [`FrozenModel::validate`].

use std::collections::BTreeMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::{CONTENT_HASH_KEY, FORMAT, SCHEMA_MAJOR, SCHEMA_VERSION, content_hash};
use crate::ExportError;
use crate::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};

/// A parsed `model.safetensors`: the validated model and the header's metadata strings.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The model.
    pub model: FrozenModel,
    /// The `__metadata__` strings, all of them (newer minor versions may add keys).
    pub metadata: BTreeMap<String, String>,
}

/// Reads a model written by [`super::to_safetensors`] (see [`ModelFile::from_bytes`]).
pub fn from_safetensors(bytes: &[u8]) -> Result<FrozenModel, ExportError> {
    Ok(ModelFile::from_bytes(bytes)?.model)
}

/// The metadata of a file, looked up by the schema's keys.
struct Metadata<'a>(&'a BTreeMap<String, String>);

impl Metadata<'_> {
    fn get(&self, key: &'static str) -> Result<&str, ExportError> {
        self.0
            .get(key)
            .map(String::as_str)
            .ok_or(ExportError::MetadataKey { key })
    }

    fn integer(&self, key: &'static str) -> Result<usize, ExportError> {
        let value = self.get(key)?;
        value.parse().map_err(|_| ExportError::MetadataValue {
            key,
            value: value.into(),
            expected: "a non-negative integer",
        })
    }

    fn json<T: serde::de::DeserializeOwned>(&self, key: &'static str) -> Result<T, ExportError> {
        serde_json::from_str(self.get(key)?).map_err(|source| ExportError::MetadataJson { key, source })
    }
}

/// The tensor `name`, of type `dtype` and shape `shape` when given.
fn tensor<'a>(
    st: &SafeTensors<'a>,
    name: &str,
    dtype: Dtype,
    shape: Option<&[usize]>,
) -> Result<TensorView<'a>, ExportError> {
    let t = st
        .tensor(name)
        .map_err(|_| ExportError::MissingTensor { name: name.into() })?;
    if t.dtype() != dtype {
        return Err(ExportError::Dtype {
            name: name.into(),
            expected: dtype,
            found: t.dtype(),
        });
    }
    if let Some(shape) = shape
        && t.shape() != shape
    {
        return Err(ExportError::Shape {
            name: name.into(),
            expected: shape.to_vec(),
            found: t.shape().to_vec(),
        });
    }
    Ok(t)
}

/// The values of the F64 tensor `name` of shape `shape`.
fn read_f64(st: &SafeTensors, name: &str, shape: &[usize]) -> Result<Vec<f64>, ExportError> {
    let t = tensor(st, name, Dtype::F64, Some(shape))?;
    Ok(t.data()
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

/// The layers `net.{i}.weight` / `net.{i}.bias`, i < `count`.
fn read_layers(st: &SafeTensors, count: usize) -> Result<Vec<Dense>, ExportError> {
    (0..count)
        .map(|i| {
            let name = format!("net.{i}.weight");
            let shape = tensor(st, &name, Dtype::F64, None)?.shape().to_vec();
            let &[inputs, outputs] = shape.as_slice() else {
                return Err(ExportError::NotMatrix { name, found: shape });
            };
            Ok(Dense {
                inputs,
                outputs,
                weight: read_f64(st, &name, &shape)?,
                bias: read_f64(st, &format!("net.{i}.bias"), &[outputs])?,
            })
        })
        .collect()
}

/// The per-vessel tables, `names` giving the vessels.
fn read_vessels(st: &SafeTensors, names: Vec<String>) -> Result<Vec<VesselTable>, ExportError> {
    let nv = names.len();
    let col = |n: &str| read_f64(st, n, &[nv]);
    let (len, r0, r1, pwv, uo, us) = (
        col("vessel.length_m")?,
        col("vessel.radius_proximal_m")?,
        col("vessel.radius_distal_m")?,
        col("vessel.pwv_m_s")?,
        col("vessel.u_offset_m_s")?,
        col("vessel.u_scale_m_s")?,
    );
    let ids = tensor(st, "vessel.id", Dtype::I64, Some(&[nv]))?;
    let ids = ids
        .data()
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")))
        .enumerate()
        .map(|(index, value)| u32::try_from(value).map_err(|_| ExportError::VesselId { index, value }))
        .collect::<Result<Vec<u32>, _>>()?;
    Ok(names
        .into_iter()
        .enumerate()
        .map(|(k, name)| VesselTable {
            id: ids[k],
            name,
            length_m: len[k],
            radius_proximal_m: r0[k],
            radius_distal_m: r1[k],
            pwv_m_s: pwv[k],
            u_offset_m_s: uo[k],
            u_scale_m_s: us[k],
        })
        .collect())
}

impl ModelFile {
    /// Parses the bytes of a `model.safetensors` file. Refuses another format or major schema
    /// version, missing metadata keys or tensors, wrong dtypes or shapes, and models that fail
    /// [`FrozenModel::validate`] (NaN or Inf weights, non-positive tables, sites out of range).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ExportError> {
        let (n, header) = SafeTensors::read_metadata(bytes)?;
        let metadata: BTreeMap<String, String> = header
            .metadata()
            .clone()
            .ok_or(ExportError::NoMetadata)?
            .into_iter()
            .collect();
        let meta = Metadata(&metadata);
        let format = meta.get("format")?;
        if format != FORMAT {
            return Err(ExportError::Format {
                found: format.into(),
                expected: FORMAT,
            });
        }
        let version = meta.get("schema_version")?;
        if version.split('.').next() != Some(SCHEMA_MAJOR) {
            return Err(ExportError::SchemaVersion {
                found: version.into(),
                supported: SCHEMA_VERSION,
                major: SCHEMA_MAJOR,
            });
        }
        // Schema 1.0 files predate the hash; from 1.1 on it must be there and match.
        let minor: u32 = version.split('.').nth(1).and_then(|m| m.parse().ok()).unwrap_or(0);
        match metadata.get(CONTENT_HASH_KEY) {
            Some(recorded) => {
                let found = content_hash(&metadata, &bytes[8 + n..]);
                if *recorded != found {
                    return Err(ExportError::ContentHash {
                        recorded: recorded.clone(),
                        found,
                    });
                }
            }
            None if minor >= 1 => {
                return Err(ExportError::MetadataKey { key: CONTENT_HASH_KEY });
            }
            None => {}
        }
        let st = SafeTensors::deserialize(bytes)?;
        let harmonics = meta.integer("harmonics")?;
        let layers = read_layers(&st, meta.integer("layers")?)?;
        let names: Vec<String> = meta.json("vessel_names")?;
        let nv = names.len();
        let vessels = read_vessels(&st, names)?;
        let p = read_f64(&st, "scale.pressure_pa", &[2])?;
        let l = read_f64(&st, "lambda", &[3])?;
        let c = read_f64(&st, "law.reymond", &[5])?;
        let model = FrozenModel {
            tree_id: meta.get("tree_id")?.into(),
            patient_id: meta.get("patient_id")?.into(),
            harmonics,
            period_s: read_f64(&st, "time.period_s", &[1])?[0],
            layers,
            embedding: read_f64(&st, "net.embedding", &[nv])?,
            vessels,
            p_offset_pa: p[0],
            p_scale_pa: p[1],
            density_kg_m3: read_f64(&st, "blood.density_kg_m3", &[1])?[0],
            law: Law {
                a: c[0],
                b: c[1],
                p_m_pa: c[2],
                p_w_pa: c[3],
                p_ref_pa: c[4],
            },
            lambdas: Multipliers {
                u: l[0],
                rt: l[1],
                ct: l[2],
            },
            sites: meta.json("sites")?,
            summary: meta.json("summary")?,
            card: match metadata.contains_key("card") {
                true => Some(meta.json("card")?),
                false => None,
            },
        };
        model.validate()?;
        Ok(Self { model, metadata })
    }
}
