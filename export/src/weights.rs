//! `model.safetensors`: the frozen model as named f64 tensors plus `__metadata__` (schema in
//! `export/SCHEMA.md`), written with the `safetensors` crate and read back with a schema check.

use std::collections::BTreeMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::ExportError;
use crate::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};

/// Schema version of the file: `major.minor`. Readers refuse another major version.
pub const SCHEMA_VERSION: &str = "1.0";

/// Value of the `format` metadata key.
pub const FORMAT: &str = "hemopinn-frozen-model";

fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The metadata strings of a model.
fn metadata(model: &FrozenModel) -> BTreeMap<String, String> {
    let names: Vec<&str> = model.vessels.iter().map(|v| v.name.as_str()).collect();
    let units = serde_json::json!({
        "x": "m", "t": "s", "u": "m/s", "P": "Pa", "A": "m^2", "Q": "m^3/s",
        "vessel.length_m": "m", "vessel.radius_proximal_m": "m", "vessel.radius_distal_m": "m",
        "vessel.pwv_m_s": "m/s", "vessel.u_offset_m_s": "m/s", "vessel.u_scale_m_s": "m/s",
        "scale.pressure_pa": "Pa", "law.reymond": "1, 1, Pa, Pa, Pa", "blood.density_kg_m3": "kg/m^3",
        "time.period_s": "s", "lambda": "1"
    });
    let mut m = BTreeMap::new();
    m.insert("format".into(), FORMAT.into());
    m.insert("schema_version".into(), SCHEMA_VERSION.into());
    m.insert("tree_id".into(), model.tree_id.clone());
    m.insert("patient_id".into(), model.patient_id.clone());
    m.insert("dtype".into(), "F64".into());
    m.insert("harmonics".into(), model.harmonics.to_string());
    m.insert("layers".into(), model.layers.len().to_string());
    m.insert("heart_rate_bpm".into(), format!("{}", 60.0 / model.period_s));
    m.insert("period_s".into(), format!("{}", model.period_s));
    m.insert(
        "vessel_names".into(),
        serde_json::to_string(&names).expect("strings serialise"),
    );
    m.insert("units".into(), units.to_string());
    m.insert(
        "sites".into(),
        serde_json::to_string(&model.sites).expect("sites serialise"),
    );
    m.insert("summary".into(), model.summary.to_string());
    m
}

/// The file's bytes. The header JSON is re-serialised with sorted keys (the crate writes its
/// metadata map in hash order), so that the same model always gives the same bytes.
pub fn to_safetensors(model: &FrozenModel) -> Result<Vec<u8>, ExportError> {
    model.validate()?;
    let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    let mut add = |name: String, shape: Vec<usize>, v: &[f64]| tensors.push((name, Dtype::F64, shape, f64_bytes(v)));
    for (i, l) in model.layers.iter().enumerate() {
        add(format!("net.{i}.weight"), vec![l.inputs, l.outputs], &l.weight);
        add(format!("net.{i}.bias"), vec![l.outputs], &l.bias);
    }
    let nv = model.vessels.len();
    add("net.embedding".into(), vec![nv], &model.embedding);
    let col = |f: &dyn Fn(&VesselTable) -> f64| model.vessels.iter().map(f).collect::<Vec<f64>>();
    add("vessel.length_m".into(), vec![nv], &col(&|v| v.length_m));
    add(
        "vessel.radius_proximal_m".into(),
        vec![nv],
        &col(&|v| v.radius_proximal_m),
    );
    add("vessel.radius_distal_m".into(), vec![nv], &col(&|v| v.radius_distal_m));
    add("vessel.pwv_m_s".into(), vec![nv], &col(&|v| v.pwv_m_s));
    add("vessel.u_offset_m_s".into(), vec![nv], &col(&|v| v.u_offset_m_s));
    add("vessel.u_scale_m_s".into(), vec![nv], &col(&|v| v.u_scale_m_s));
    add(
        "scale.pressure_pa".into(),
        vec![2],
        &[model.p_offset_pa, model.p_scale_pa],
    );
    let l = model.lambdas;
    add("lambda".into(), vec![3], &[l.u, l.rt, l.ct]);
    let c = model.law;
    add(
        "law.reymond".into(),
        vec![5],
        &[c.a, c.b, c.p_m_pa, c.p_w_pa, c.p_ref_pa],
    );
    add("blood.density_kg_m3".into(), vec![1], &[model.density_kg_m3]);
    add("time.period_s".into(), vec![1], &[model.period_s]);
    let ids: Vec<u8> = model
        .vessels
        .iter()
        .flat_map(|v| i64::from(v.id).to_le_bytes())
        .collect();
    tensors.push(("vessel.id".into(), Dtype::I64, vec![nv], ids));
    let views = tensors
        .iter()
        .map(|(n, d, s, b)| Ok((n.clone(), TensorView::new(*d, s.clone(), b)?)))
        .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()?;
    let meta: std::collections::HashMap<String, String> = metadata(model).into_iter().collect();
    let bytes = safetensors::serialize(views, Some(meta))?;
    Ok(canonical_header(&bytes))
}

/// Rewrites the JSON header of safetensors bytes with every map's keys sorted (data section
/// unchanged), so that the same content always gives the same bytes.
pub fn canonical_header(bytes: &[u8]) -> Vec<u8> {
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8-byte length")) as usize;
    let header: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(&bytes[8..8 + n]).expect("the crate wrote a JSON object");
    let sorted: BTreeMap<String, serde_json::Value> = header
        .into_iter()
        .map(|(k, v)| match v {
            serde_json::Value::Object(o) => {
                let inner: BTreeMap<String, serde_json::Value> = o.into_iter().collect();
                (k, serde_json::to_value(inner).expect("a map serialises"))
            }
            other => (k, other),
        })
        .collect();
    let mut text = serde_json::to_vec(&sorted).expect("a map serialises");
    text.resize(text.len().next_multiple_of(8), b' ');
    let mut out = Vec::with_capacity(8 + text.len() + bytes.len() - 8 - n);
    out.extend((text.len() as u64).to_le_bytes());
    out.extend(text);
    out.extend(&bytes[8 + n..]);
    out
}

fn read_f64(st: &SafeTensors, name: &str, shape: &[usize]) -> Result<Vec<f64>, ExportError> {
    let t = st
        .tensor(name)
        .map_err(|_| ExportError::Schema(format!("missing tensor '{name}'")))?;
    if t.dtype() != Dtype::F64 {
        return Err(ExportError::Schema(format!(
            "tensor '{name}' is {:?}, expected F64",
            t.dtype()
        )));
    }
    if t.shape() != shape {
        return Err(ExportError::Schema(format!(
            "tensor '{name}' has shape {:?}, expected {shape:?}",
            t.shape()
        )));
    }
    Ok(t.data()
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

/// Reads a model written by [`to_safetensors`]; refuses another format or major version,
/// missing tensors, wrong shapes or dtypes, and non-finite weights.
pub fn from_safetensors(bytes: &[u8]) -> Result<FrozenModel, ExportError> {
    let (_, header) = SafeTensors::read_metadata(bytes)?;
    let meta = header
        .metadata()
        .clone()
        .ok_or_else(|| ExportError::Schema("no __metadata__ (not a hemopinn model)".into()))?;
    let get = |k: &str| {
        meta.get(k)
            .cloned()
            .ok_or_else(|| ExportError::Schema(format!("metadata key '{k}' missing")))
    };
    if get("format")? != FORMAT {
        return Err(ExportError::Schema(format!(
            "format '{}' is not {FORMAT}",
            get("format")?
        )));
    }
    let version = get("schema_version")?;
    let major = |v: &str| v.split('.').next().unwrap_or_default().to_string();
    if major(&version) != major(SCHEMA_VERSION) {
        return Err(ExportError::Schema(format!(
            "schema version {version}: this reader understands {SCHEMA_VERSION} (major {})",
            major(SCHEMA_VERSION)
        )));
    }
    let st = SafeTensors::deserialize(bytes)?;
    let parse = |k: &str| -> Result<usize, ExportError> {
        get(k)?
            .parse()
            .map_err(|_| ExportError::Schema(format!("metadata '{k}' is not an integer")))
    };
    let (harmonics, nl) = (parse("harmonics")?, parse("layers")?);
    let names: Vec<String> = serde_json::from_str(&get("vessel_names")?)
        .map_err(|e| ExportError::Schema(format!("metadata 'vessel_names': {e}")))?;
    let nv = names.len();
    let mut layers = Vec::new();
    for i in 0..nl {
        let name = format!("net.{i}.weight");
        let shape = st
            .tensor(&name)
            .map_err(|_| ExportError::Schema(format!("missing tensor '{name}'")))?
            .shape()
            .to_vec();
        if shape.len() != 2 {
            return Err(ExportError::Schema(format!(
                "tensor '{name}' must be 2-D, is {shape:?}"
            )));
        }
        layers.push(Dense {
            inputs: shape[0],
            outputs: shape[1],
            weight: read_f64(&st, &name, &shape)?,
            bias: read_f64(&st, &format!("net.{i}.bias"), &[shape[1]])?,
        });
    }
    let v = |n: &str| read_f64(&st, n, &[nv]);
    let (len, r0, r1, pwv, uo, us) = (
        v("vessel.length_m")?,
        v("vessel.radius_proximal_m")?,
        v("vessel.radius_distal_m")?,
        v("vessel.pwv_m_s")?,
        v("vessel.u_offset_m_s")?,
        v("vessel.u_scale_m_s")?,
    );
    let ids = st
        .tensor("vessel.id")
        .map_err(|_| ExportError::Schema("missing tensor 'vessel.id'".into()))?;
    if ids.dtype() != Dtype::I64 || ids.shape() != [nv] {
        return Err(ExportError::Schema(format!("tensor 'vessel.id' must be I64 [{nv}]")));
    }
    let ids: Vec<i64> = ids
        .data()
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    let vessels = (0..nv)
        .map(|k| VesselTable {
            id: ids[k] as u32,
            name: names[k].clone(),
            length_m: len[k],
            radius_proximal_m: r0[k],
            radius_distal_m: r1[k],
            pwv_m_s: pwv[k],
            u_offset_m_s: uo[k],
            u_scale_m_s: us[k],
        })
        .collect();
    let p = read_f64(&st, "scale.pressure_pa", &[2])?;
    let l = read_f64(&st, "lambda", &[3])?;
    let c = read_f64(&st, "law.reymond", &[5])?;
    let model = FrozenModel {
        tree_id: get("tree_id")?,
        patient_id: get("patient_id")?,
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
        sites: serde_json::from_str(&get("sites")?)
            .map_err(|e| ExportError::Schema(format!("metadata 'sites': {e}")))?,
        summary: serde_json::from_str(&get("summary")?)
            .map_err(|e| ExportError::Schema(format!("metadata 'summary': {e}")))?,
    };
    model.validate()?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::model;

    /// Rebuilds a file with one metadata value replaced (through the crate's own writer).
    fn with_metadata(bytes: &[u8], key: &str, value: &str) -> Vec<u8> {
        let st = SafeTensors::deserialize(bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(bytes).unwrap();
        let mut meta = header.metadata().clone().unwrap();
        meta.insert(key.into(), value.into());
        safetensors::serialize(st.tensors(), Some(meta)).unwrap()
    }

    #[test]
    fn round_trip_is_exact_and_bytes_are_deterministic() {
        let m = model();
        let bytes = to_safetensors(&m).unwrap();
        assert_eq!(bytes, to_safetensors(&m.clone()).unwrap());
        assert_eq!(from_safetensors(&bytes).unwrap(), m);
    }

    #[test]
    fn bad_files_are_refused_with_the_reason() {
        let bytes = to_safetensors(&model()).unwrap();
        let err = |b: &[u8]| from_safetensors(b).unwrap_err().to_string();
        assert!(err(&with_metadata(&bytes, "schema_version", "2.0")).contains("schema version 2.0"));
        assert!(err(&with_metadata(&bytes, "format", "other")).contains("format"));
        // A newer minor version is read.
        assert!(from_safetensors(&with_metadata(&bytes, "schema_version", "1.7")).is_ok());
        // Truncated.
        assert!(from_safetensors(&bytes[..bytes.len() / 2]).is_err());
        // A missing tensor and a wrong shape.
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        let meta = header.metadata().clone();
        let fewer: Vec<_> = st.tensors().into_iter().filter(|(n, _)| n != "lambda").collect();
        assert!(err(&safetensors::serialize(fewer, meta.clone()).unwrap()).contains("'lambda'"));
        let two = 2.0f64.to_le_bytes().repeat(2);
        let reshaped: Vec<_> = st
            .tensors()
            .into_iter()
            .map(|(n, t)| {
                if n == "lambda" {
                    (n, TensorView::new(Dtype::F64, vec![2], &two).unwrap())
                } else {
                    (n, t)
                }
            })
            .collect();
        assert!(err(&safetensors::serialize(reshaped, meta).unwrap()).contains("shape [2]"));
    }

    #[test]
    fn non_finite_weights_are_refused() {
        let mut m = model();
        m.layers[1].weight[3] = f64::NAN;
        assert!(to_safetensors(&m).unwrap_err().to_string().contains("NaN"));
        let mut m = model();
        m.embedding[0] = f64::INFINITY;
        assert!(to_safetensors(&m).is_err());
    }
}
