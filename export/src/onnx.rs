//! `model.onnx`: the whole frozen model as one ONNX graph (opset 17, IR 8), written with
//! `onnx-protobuf`. Inputs `vessel` (int64 [N]), `x` (m, [N]), `t` (s, [N]); outputs `u` (m/s),
//! `P` (Pa), `A` (m^2), `Q` (m^3/s). Inside: per-vessel table Gathers (length, radii, 1/(rho
//! c^2), velocity scales, embedding), the Fourier features, the MLP, the output scaling and the
//! closed-form Reymond law.
//!
//! onnxruntime's CPU provider has no double kernel for Atan, so the f64 graph composes atan
//! from supported ops: |z| > 1 is reflected (atan z = sign(z) pi/2 - atan(1/z)), two half-angle
//! steps (atan r = 2 atan(r / (1 + sqrt(1 + r^2)))) bring |r| below tan(pi/16) = 0.199, and an
//! odd Taylor series of 12 terms finishes (truncation < 2e-17 relative). The f32 graph uses
//! the Atan operator.

use onnx_protobuf::tensor_proto::DataType;
use onnx_protobuf::tensor_shape_proto::{Dimension, dimension};
use onnx_protobuf::type_proto::{Tensor as TensorType, Value as TypeValue};
use onnx_protobuf::{
    AttributeProto, GraphProto, Message, ModelProto, NodeProto, OperatorSetIdProto, TensorProto, TensorShapeProto,
    TypeProto, ValueInfoProto, attribute_proto::AttributeType,
};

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

/// A graph under construction: nodes, initialisers and fresh names.
struct Builder {
    precision: Precision,
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    count: usize,
}

fn int_attr(name: &str, v: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        type_: AttributeType::INT.into(),
        i: v,
        ..Default::default()
    }
}

impl Builder {
    fn new(precision: Precision) -> Self {
        Self {
            precision,
            nodes: vec![],
            initializers: vec![],
            count: 0,
        }
    }

    /// One node with a fresh output name (or `out` when given).
    fn op_named(&mut self, op: &str, inputs: &[&str], attrs: Vec<AttributeProto>, out: Option<&str>) -> String {
        self.count += 1;
        let output = out.map_or_else(|| format!("{}_{}", op.to_lowercase(), self.count), str::to_string);
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.clone()],
            name: format!("n{}_{op}", self.count),
            op_type: op.into(),
            attribute: attrs,
            ..Default::default()
        });
        output
    }

    fn op(&mut self, op: &str, inputs: &[&str]) -> String {
        self.op_named(op, inputs, vec![], None)
    }

    /// A float initialiser of the graph's precision.
    fn constant(&mut self, name: &str, dims: &[i64], values: &[f64]) -> String {
        let mut t = TensorProto {
            name: name.into(),
            dims: dims.to_vec(),
            data_type: self.precision.data_type() as i32,
            ..Default::default()
        };
        match self.precision {
            Precision::F32 => t.float_data = values.iter().map(|&v| v as f32).collect(),
            Precision::F64 => t.double_data = values.to_vec(),
        }
        self.initializers.push(t);
        name.into()
    }

    fn scalar(&mut self, name: &str, v: f64) -> String {
        self.constant(name, &[], &[v])
    }

    fn int_constant(&mut self, name: &str, dims: &[i64], values: &[i64]) -> String {
        self.initializers.push(TensorProto {
            name: name.into(),
            dims: dims.to_vec(),
            data_type: DataType::INT64 as i32,
            int64_data: values.to_vec(),
            ..Default::default()
        });
        name.into()
    }

    /// atan(z), elementwise.
    fn atan(&mut self, z: &str) -> String {
        if self.precision == Precision::F32 {
            return self.op("Atan", &[z]);
        }
        let one = self.scalar("atan_one", 1.0);
        let half_pi = self.scalar("atan_half_pi", std::f64::consts::FRAC_PI_2);
        let az = self.op("Abs", &[z]);
        let big = self.op("Greater", &[&az, &one]);
        let inv = self.op("Div", &[&one, z]);
        let mut r = self.op("Where", &[&big, &inv, z]);
        for _ in 0..2 {
            let r2 = self.op("Mul", &[&r, &r]);
            let s = self.op("Add", &[&one, &r2]);
            let s = self.op("Sqrt", &[&s]);
            let d = self.op("Add", &[&one, &s]);
            r = self.op("Div", &[&r, &d]);
        }
        // Horner in y = r^2 of sum_k (-1)^k y^k / (2k + 1), k = 0..11.
        let y = self.op("Mul", &[&r, &r]);
        let terms = 12;
        let mut p = self.scalar("atan_c11", (-1f64).powi(terms - 1) / f64::from(2 * terms - 1));
        for k in (0..terms - 1).rev() {
            let c = self.scalar(&format!("atan_c{k}"), (-1f64).powi(k) / f64::from(2 * k + 1));
            let m = self.op("Mul", &[&p, &y]);
            p = self.op("Add", &[&m, &c]);
        }
        let four = self.scalar("atan_four", 4.0);
        let rp = self.op("Mul", &[&r, &p]);
        let small = self.op("Mul", &[&four, &rp]);
        let sign = self.op("Sign", &[z]);
        let edge = self.op("Mul", &[&sign, &half_pi]);
        let reflected = self.op("Sub", &[&edge, &small]);
        self.op("Where", &[&big, &reflected, &small])
    }
}

fn value_info(name: &str, dt: DataType) -> ValueInfoProto {
    ValueInfoProto {
        name: name.into(),
        type_: Some(TypeProto {
            value: Some(TypeValue::TensorType(TensorType {
                elem_type: dt as i32,
                shape: Some(TensorShapeProto {
                    dim: vec![Dimension {
                        value: Some(dimension::Value::DimParam("N".into())),
                        ..Default::default()
                    }],
                    ..Default::default()
                })
                .into(),
                ..Default::default()
            })),
            ..Default::default()
        })
        .into(),
        ..Default::default()
    }
}

fn model_proto(graph: GraphProto, doc: &str) -> ModelProto {
    ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
            ..Default::default()
        }],
        producer_name: "hemopinn".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: doc.into(),
        graph: Some(graph).into(),
        ..Default::default()
    }
}

/// The model graph's bytes.
pub fn to_onnx(model: &FrozenModel, precision: Precision) -> Result<Vec<u8>, ExportError> {
    model.validate()?;
    let mut b = Builder::new(precision);
    let nv = model.vessels.len() as i64;
    let col = |f: &dyn Fn(&crate::model::VesselTable) -> f64| model.vessels.iter().map(f).collect::<Vec<f64>>();
    let tables = [
        ("table_length_m", col(&|v| v.length_m)),
        ("table_radius_proximal_m", col(&|v| v.radius_proximal_m)),
        ("table_radius_slope", col(&|v| v.radius_distal_m - v.radius_proximal_m)),
        (
            "table_inv_k",
            col(&|v| 1.0 / (model.density_kg_m3 * v.pwv_m_s * v.pwv_m_s)),
        ),
        ("table_u_offset", col(&|v| v.u_offset_m_s)),
        ("table_u_scale", col(&|v| v.u_scale_m_s)),
        ("table_embedding", model.embedding.clone()),
    ];
    let mut g = Vec::new();
    for (name, values) in tables {
        let t = b.constant(name, &[nv], &values);
        g.push(b.op_named("Gather", &[&t, "vessel"], vec![int_attr("axis", 0)], None));
    }
    let [len, r0, slope, inv_k, u_off, u_scale, emb] = g.try_into().expect("seven tables");
    let xi = b.op("Div", &["x", &len]);
    // Features [cos(k w t) (k = 1..M), sin(k w t), xi, e]; W0's rows are permuted to match.
    let column = b.int_constant("shape_column", &[2], &[-1, 1]);
    let t2 = b.op("Reshape", &["t", &column]);
    let w = 2.0 * std::f64::consts::PI / model.period_s;
    let m = model.harmonics;
    let kw: Vec<f64> = (1..=m).map(|k| k as f64 * w).collect();
    let kw = b.constant("harmonic_omega", &[1, m as i64], &kw);
    let phase = b.op("Mul", &[&t2, &kw]);
    let cos = b.op("Cos", &[&phase]);
    let sin = b.op("Sin", &[&phase]);
    let xi2 = b.op("Reshape", &[&xi, &column]);
    let e2 = b.op("Reshape", &[&emb, &column]);
    let mut h = b.op_named("Concat", &[&cos, &sin, &xi2, &e2], vec![int_attr("axis", 1)], None);
    let last = model.layers.len() - 1;
    for (l, d) in model.layers.iter().enumerate() {
        let weight: Vec<f64> = if l == 0 {
            // Our row order is cos1, sin1, cos2, sin2, ..., xi, e.
            let order: Vec<usize> = (0..m)
                .map(|k| 2 * k)
                .chain((0..m).map(|k| 2 * k + 1))
                .chain([2 * m, 2 * m + 1])
                .collect();
            order
                .iter()
                .flat_map(|&r| d.weight[r * d.outputs..(r + 1) * d.outputs].to_vec())
                .collect()
        } else {
            d.weight.clone()
        };
        let wn = b.constant(
            &format!("layer{l}_weight"),
            &[d.inputs as i64, d.outputs as i64],
            &weight,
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
    let c = model.law;
    let (pm, pw, pref) = (
        b.scalar("law_p_m", c.p_m_pa),
        b.scalar("law_p_w", c.p_w_pa),
        b.scalar("law_p_ref", c.p_ref_pa),
    );
    let dz = b.op("Sub", &[&p, &pm]);
    let z = b.op("Div", &[&dz, &pw]);
    let at = b.atan(&z);
    let at_ref = b.scalar("law_atan_ref", ((c.p_ref_pa - c.p_m_pa) / c.p_w_pa).atan());
    let dat = b.op("Sub", &[&at, &at_ref]);
    let bpw = b.scalar("law_b_p_w", c.b * c.p_w_pa);
    let t1 = b.op("Mul", &[&bpw, &dat]);
    let la = b.scalar("law_a", c.a);
    let dp = b.op("Sub", &[&p, &pref]);
    let t0 = b.op("Mul", &[&la, &dp]);
    let gp = b.op("Add", &[&t0, &t1]);
    let strain = b.op("Mul", &[&gp, &inv_k]);
    let one = b.scalar("one", 1.0);
    let stretch = b.op("Add", &[&one, &strain]);
    let a = b.op_named("Mul", &[&a_ref, &stretch], vec![], Some("A"));
    b.op_named("Mul", &[&u, &a], vec![], Some("Q"));
    let dt = precision.data_type();
    let graph = GraphProto {
        name: format!("hemopinn {} {}", model.tree_id, model.patient_id),
        node: b.nodes,
        initializer: b.initializers,
        input: vec![
            value_info("vessel", DataType::INT64),
            value_info("x", dt),
            value_info("t", dt),
        ],
        output: ["u", "P", "A", "Q"].iter().map(|n| value_info(n, dt)).collect(),
        ..Default::default()
    };
    let doc = "hemopinn frozen per-patient PINN: u (m/s), P (Pa), A (m^2), Q (m^3/s) at (vessel index, x in m, t in s)";
    Ok(model_proto(graph, doc).write_to_bytes()?)
}

/// A graph `y = atan(z)` (input `z` [N], output `y`) built exactly as inside the model graph,
/// for testing the composite f64 atan over a wide range.
pub fn atan_graph(precision: Precision) -> Result<Vec<u8>, ExportError> {
    let mut b = Builder::new(precision);
    let y = b.atan("z");
    b.op_named("Identity", &[&y], vec![], Some("y"));
    let dt = precision.data_type();
    let graph = GraphProto {
        name: "atan".into(),
        node: b.nodes,
        initializer: b.initializers,
        input: vec![value_info("z", dt)],
        output: vec![value_info("y", dt)],
        ..Default::default()
    };
    Ok(model_proto(graph, "atan test graph").write_to_bytes()?)
}
