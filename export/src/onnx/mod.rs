//! `model.onnx`: the whole frozen model as one ONNX graph (opset 17, IR 8), written with
//! `onnx-protobuf`. Inputs `vessel` (int64 `[N]`), `x` (m, `[N]`), `t` (s, `[N]`); outputs `u`
//! (m/s), `P` (Pa), `A` (m^2), `Q` (m^3/s). Inside: per-vessel table Gathers (length, radii,
//! 1/(rho c^2), velocity scales, embedding), the Fourier features, the MLP, the output scaling
//! and the closed-form Reymond law.
//!
//! onnxruntime's CPU provider has no double kernel for Atan, so the f64 graph composes atan
//! from supported ops: |z| > 1 is reflected (atan z = sign(z) pi/2 - atan(1/z)), two half-angle
//! steps (atan r = 2 atan(r / (1 + sqrt(1 + r^2)))) bring |r| below tan(pi/16) = 0.199, and an
//! odd Taylor series of 12 terms finishes (truncation < 2e-17 relative). The f32 graph uses
//! the Atan operator.

mod builder;

use onnx_protobuf::tensor_proto::DataType;

use self::builder::{Builder, int_attr, value_info};
use crate::ExportError;
use crate::model::FrozenModel;

/// Opset of the graphs.
pub const OPSET: i64 = 17;
/// IR version of the graphs.
pub const IR_VERSION: i64 = 8;

/// Element type of a graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// float32 (Atan operator).
    F32,
    /// float64 (composite atan).
    F64,
}

impl Precision {
    fn data_type(self) -> DataType {
        match self {
            Self::F32 => DataType::FLOAT,
            Self::F64 => DataType::DOUBLE,
        }
    }
}

/// The model graph's bytes.
pub fn to_onnx(model: &FrozenModel, precision: Precision) -> Result<Vec<u8>, ExportError> {
    model.validate()?;
    let mut b = Builder::new(precision);
    let nv = model.vessels.len() as i64;
    let t = model.gather_tables();
    let tables = [
        ("table_length_m", t.length_m),
        ("table_radius_proximal_m", t.radius_proximal_m),
        ("table_radius_slope", t.radius_slope_m),
        ("table_inv_k", t.inverse_stiffness_per_pa),
        ("table_u_offset", t.u_offset_m_s),
        ("table_u_scale", t.u_scale_m_s),
        ("table_embedding", t.embedding),
    ];
    let mut g = Vec::new();
    for (name, values) in tables {
        let t = b.constant(name, &[nv], &values);
        g.push(b.op_named("Gather", &[&t, "vessel"], vec![int_attr("axis", 0)], None));
    }
    let [len, r0, slope, inv_k, u_off, u_scale, emb] = g.try_into().expect("seven tables");
    let xi = b.op("Div", &["x", &len]);
    let [uh, ph] = network(&mut b, model, &xi, &emb);
    let su = b.op("Mul", &[&u_scale, &uh]);
    let u = b.op_named("Add", &[&u_off, &su], vec![], Some("u"));
    let ps = b.scalar("p_scale", model.p_scale_pa);
    let po = b.scalar("p_offset", model.p_offset_pa);
    let sp = b.op("Mul", &[&ps, &ph]);
    let p = b.op_named("Add", &[&po, &sp], vec![], Some("P"));
    // A = pi r^2 (1 + g(P) / (rho c^2)), r linear in xi.
    let rs = b.op("Mul", &[&slope, &xi]);
    let r = b.op("Add", &[&r0, &rs]);
    let rr = b.op("Mul", &[&r, &r]);
    let pi = b.scalar("pi", std::f64::consts::PI);
    let a_ref = b.op("Mul", &[&pi, &rr]);
    let gp = tube_law(&mut b, model, &p);
    let strain = b.op("Mul", &[&gp, &inv_k]);
    let one = b.scalar("one", 1.0);
    let stretch = b.op("Add", &[&one, &strain]);
    let a = b.op_named("Mul", &[&a_ref, &stretch], vec![], Some("A"));
    b.op_named("Mul", &[&u, &a], vec![], Some("Q"));
    let dt = precision.data_type();
    let input = vec![
        value_info("vessel", DataType::INT64),
        value_info("x", dt),
        value_info("t", dt),
    ];
    let output = ["u", "P", "A", "Q"].iter().map(|n| value_info(n, dt)).collect();
    let doc = "hemopinn frozen per-patient PINN: u (m/s), P (Pa), A (m^2), Q (m^3/s) at (vessel index, x in m, t in s)";
    b.finish(
        format!("hemopinn {} {}", model.tree_id, model.patient_id),
        input,
        output,
        doc,
    )
}

/// The network's (u_hat, p_hat) from the inputs `t`, `xi` and the gathered embedding `emb`:
/// the features `[cos(k w t) (k = 1..M), sin(k w t), xi, e]` (the first layer's rows grouped
/// to match) and the MLP.
fn network(b: &mut Builder, model: &FrozenModel, xi: &str, emb: &str) -> [String; 2] {
    let column = b.int_constant("shape_column", &[2], &[-1, 1]);
    let t2 = b.op("Reshape", &["t", &column]);
    let w = 2.0 * std::f64::consts::PI / model.period_s;
    let m = model.harmonics;
    let kw: Vec<f64> = (1..=m).map(|k| k as f64 * w).collect();
    let kw = b.constant("harmonic_omega", &[1, m as i64], &kw);
    let phase = b.op("Mul", &[&t2, &kw]);
    let cos = b.op("Cos", &[&phase]);
    let sin = b.op("Sin", &[&phase]);
    let xi2 = b.op("Reshape", &[xi, &column]);
    let e2 = b.op("Reshape", &[emb, &column]);
    let mut h = b.op_named("Concat", &[&cos, &sin, &xi2, &e2], vec![int_attr("axis", 1)], None);
    let last = model.layers.len() - 1;
    for (l, d) in model.layers.iter().enumerate() {
        let wn = b.constant(
            &format!("layer{l}_weight"),
            &[d.inputs as i64, d.outputs as i64],
            &model.grouped_weights(l),
        );
        let bn = b.constant(&format!("layer{l}_bias"), &[d.outputs as i64], &d.bias);
        let z = b.op("MatMul", &[&h, &wn]);
        let z = b.op("Add", &[&z, &bn]);
        h = if l == last { z } else { b.op("Tanh", &[&z]) };
    }
    let i0 = b.int_constant("index_u", &[], &[0]);
    let i1 = b.int_constant("index_p", &[], &[1]);
    let uh = b.op_named("Gather", &[&h, &i0], vec![int_attr("axis", 1)], None);
    let ph = b.op_named("Gather", &[&h, &i1], vec![int_attr("axis", 1)], None);
    [uh, ph]
}

/// g(P) = a (P - P_ref) + b P_w (atan((P - P_m) / P_w) - atan((P_ref - P_m) / P_w)), Pa.
fn tube_law(b: &mut Builder, model: &FrozenModel, p: &str) -> String {
    let c = model.law;
    let (pm, pw, pref) = (
        b.scalar("law_p_m", c.p_m_pa),
        b.scalar("law_p_w", c.p_w_pa),
        b.scalar("law_p_ref", c.p_ref_pa),
    );
    let dz = b.op("Sub", &[p, &pm]);
    let z = b.op("Div", &[&dz, &pw]);
    let at = b.atan(&z);
    let at_ref = b.scalar("law_atan_ref", c.atan_ref());
    let dat = b.op("Sub", &[&at, &at_ref]);
    let bpw = b.scalar("law_b_p_w", c.b * c.p_w_pa);
    let t1 = b.op("Mul", &[&bpw, &dat]);
    let la = b.scalar("law_a", c.a);
    let dp = b.op("Sub", &[p, &pref]);
    let t0 = b.op("Mul", &[&la, &dp]);
    b.op("Add", &[&t0, &t1])
}

/// A graph `y = atan(z)` (input `z` `[N]`, output `y`) built exactly as inside the model graph,
/// for testing the composite f64 atan over a wide range.
pub fn atan_graph(precision: Precision) -> Result<Vec<u8>, ExportError> {
    let mut b = Builder::new(precision);
    let y = b.atan("z");
    b.op_named("Identity", &[&y], vec![], Some("y"));
    let dt = precision.data_type();
    b.finish(
        "atan".into(),
        vec![value_info("z", dt)],
        vec![value_info("y", dt)],
        "atan test graph",
    )
}
