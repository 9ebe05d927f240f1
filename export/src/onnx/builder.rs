//! The graph builder of the ONNX writer: nodes with fresh names, initialisers in the graph's
//! precision, the composite f64 atan, and the model wrapper (opset, IR version, producer).

use onnx_protobuf::tensor_proto::DataType;
use onnx_protobuf::tensor_shape_proto::{Dimension, dimension};
use onnx_protobuf::type_proto::{Tensor as TensorType, Value as TypeValue};
use onnx_protobuf::{
    AttributeProto, GraphProto, Message, ModelProto, NodeProto, OperatorSetIdProto, TensorProto, TensorShapeProto,
    TypeProto, ValueInfoProto, attribute_proto::AttributeType,
};

use super::{IR_VERSION, OPSET, Precision};
use crate::ExportError;

/// A graph under construction: nodes, initialisers and fresh names.
pub(super) struct Builder {
    precision: Precision,
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    count: usize,
}

pub(super) fn int_attr(name: &str, v: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        type_: AttributeType::INT.into(),
        i: v,
        ..Default::default()
    }
}

impl Builder {
    pub(super) fn new(precision: Precision) -> Self {
        Self {
            precision,
            nodes: vec![],
            initializers: vec![],
            count: 0,
        }
    }

    /// One node with a fresh output name (or `out` when given).
    pub(super) fn op_named(
        &mut self,
        op: &str,
        inputs: &[&str],
        attrs: Vec<AttributeProto>,
        out: Option<&str>,
    ) -> String {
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

    pub(super) fn op(&mut self, op: &str, inputs: &[&str]) -> String {
        self.op_named(op, inputs, vec![], None)
    }

    /// A float initialiser of the graph's precision.
    pub(super) fn constant(&mut self, name: &str, dims: &[i64], values: &[f64]) -> String {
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

    pub(super) fn scalar(&mut self, name: &str, v: f64) -> String {
        self.constant(name, &[], &[v])
    }

    pub(super) fn int_constant(&mut self, name: &str, dims: &[i64], values: &[i64]) -> String {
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
    pub(super) fn atan(&mut self, z: &str) -> String {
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

    /// The graph's bytes: the nodes and initialisers so far, with the given inputs and outputs.
    pub(super) fn finish(
        self,
        name: String,
        input: Vec<ValueInfoProto>,
        output: Vec<ValueInfoProto>,
        doc: &str,
    ) -> Result<Vec<u8>, ExportError> {
        let graph = GraphProto {
            name,
            node: self.nodes,
            initializer: self.initializers,
            input,
            output,
            ..Default::default()
        };
        Ok(model_proto(graph, doc).write_to_bytes()?)
    }
}

pub(super) fn value_info(name: &str, dt: DataType) -> ValueInfoProto {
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
