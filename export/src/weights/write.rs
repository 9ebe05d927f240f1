//! Writing `model.safetensors`: the tensors and metadata of `export/SCHEMA.md`, with the
//! header's keys sorted so that the same model always gives the same bytes.

use std::collections::BTreeMap;

use safetensors::tensor::{Dtype, TensorView};

use super::{CONTENT_HASH_KEY, FORMAT, SCHEMA_VERSION, content_hash};
use crate::ExportError;
use crate::model::{FrozenModel, VesselTable};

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
    if let Some(card) = &model.card {
        m.insert("card".into(), serde_json::to_string(card).expect("a card serialises"));
    }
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
    let mut meta = metadata(model);
    // The data section does not depend on the metadata: serialise once to hash it.
    let unsealed = safetensors::serialize(views.clone(), Some(meta.clone().into_iter().collect()))?;
    let n = u64::from_le_bytes(unsealed[..8].try_into().expect("8-byte length")) as usize;
    meta.insert(CONTENT_HASH_KEY.into(), content_hash(&meta, &unsealed[8 + n..]));
    let bytes = safetensors::serialize(views, Some(meta.into_iter().collect()))?;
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
