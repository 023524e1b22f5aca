//! A small ONNX graph builder over the schema's own message types
//! (`onnx-protobuf`), shared by the actor's and the student's exports:
//! initialisers, nodes with their attributes, Gemm-activation stacks read
//! from a var store, and the model with its metadata (opset 17).

use std::collections::HashMap;

use onnx_protobuf::{
    AttributeProto, GraphProto, Message, ModelProto, NodeProto, OperatorSetIdProto,
    StringStringEntryProto, TensorProto, TensorShapeProto, TypeProto, ValueInfoProto,
    attribute_proto::AttributeType, tensor_proto::DataType, tensor_shape_proto::Dimension,
    type_proto,
};
use tch::{Kind, Tensor};

use crate::error::{LearnError, Result};

/// The activation after a layer.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Act {
    /// ELU, alpha 1.
    Elu,
    /// Tanh.
    Tanh,
    /// None.
    None,
}

/// A graph under construction.
pub(crate) struct Builder {
    /// The graph.
    pub graph: GraphProto,
    next: usize,
}

/// A float tensor's description; `None` dimensions are the batch.
pub(crate) fn value_info(name: &str, dims: &[Option<i64>]) -> ValueInfoProto {
    let mut shape = TensorShapeProto::new();
    shape.dim = dims
        .iter()
        .map(|d| {
            let mut dim = Dimension::new();
            match d {
                Some(v) => dim.set_dim_value(*v),
                None => dim.set_dim_param("batch".into()),
            }
            dim
        })
        .collect();
    let mut tt = type_proto::Tensor::new();
    tt.elem_type = DataType::FLOAT as i32;
    tt.shape = Some(shape).into();
    let mut tp = TypeProto::new();
    tp.set_tensor_type(tt);
    let mut v = ValueInfoProto::new();
    v.name = name.into();
    v.type_ = Some(tp).into();
    v
}

impl Builder {
    /// An empty graph called `name`.
    pub fn new(name: &str) -> Self {
        let mut graph = GraphProto::new();
        graph.name = name.into();
        Self { graph, next: 0 }
    }

    /// A new value name.
    pub fn fresh(&mut self, stem: &str) -> String {
        self.next += 1;
        format!("{stem}_{}", self.next)
    }

    /// A float initialiser from a tensor.
    pub fn init_f32(&mut self, name: &str, t: &Tensor) {
        let t = t
            .to_kind(Kind::Float)
            .to_device(tch::Device::Cpu)
            .contiguous();
        let data = Vec::<f32>::try_from(&t.flatten(0, -1)).expect("float tensor");
        let mut p = TensorProto::new();
        p.name = name.into();
        p.data_type = DataType::FLOAT as i32;
        p.dims = t.size();
        p.raw_data = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.graph.initializer.push(p);
    }

    /// An int64 vector initialiser.
    pub fn init_i64(&mut self, name: &str, v: &[i64]) {
        let mut p = TensorProto::new();
        p.name = name.into();
        p.data_type = DataType::INT64 as i32;
        p.dims = vec![v.len() as i64];
        p.int64_data = v.to_vec();
        self.graph.initializer.push(p);
    }

    /// A node of `op` on `inputs`; returns its output's name.
    pub fn node(&mut self, op: &str, inputs: &[&str], stem: &str) -> String {
        let out = self.fresh(stem);
        let mut n = NodeProto::new();
        n.op_type = op.into();
        n.name = format!("{op}_{out}");
        n.input = inputs.iter().map(|s| s.to_string()).collect();
        n.output = vec![out.clone()];
        self.graph.node.push(n);
        out
    }

    /// The node added last.
    pub fn last_node(&mut self) -> &mut NodeProto {
        self.graph.node.last_mut().expect("a node")
    }

    /// `x[:, start:end]`.
    pub fn slice(&mut self, x: &str, start: usize, end: usize, stem: &str) -> String {
        let (s, e, a) = (self.fresh("start"), self.fresh("end"), self.fresh("axes"));
        self.init_i64(&s, &[start as i64]);
        self.init_i64(&e, &[end as i64]);
        self.init_i64(&a, &[1]);
        self.node("Slice", &[x, &s, &e, &a], stem)
    }

    /// The linear layers `prefix.0 ..` of `vars`, each followed by its
    /// activation in `acts`.
    pub fn mlp(
        &mut self,
        vars: &HashMap<String, Tensor>,
        prefix: &str,
        x: &str,
        acts: &dyn Fn(usize, usize) -> Act,
    ) -> Result<String> {
        let mut n_layers = 0;
        while vars.contains_key(&format!("{prefix}.{n_layers}.weight")) {
            n_layers += 1;
        }
        if n_layers == 0 {
            return Err(LearnError::Torch(format!("no layers under `{prefix}`")));
        }
        let mut h = x.to_string();
        for k in 0..n_layers {
            let (w, b) = (format!("{prefix}.{k}.weight"), format!("{prefix}.{k}.bias"));
            self.init_f32(&w, &vars[&w]);
            self.init_f32(&b, &vars[&b]);
            h = self.node("Gemm", &[&h, &w, &b], &format!("{prefix}.{k}"));
            self.attr_int("transB", 1);
            h = self.act(&h, acts(k, n_layers), &format!("{prefix}.{k}"));
        }
        Ok(h)
    }

    /// `x` through `act`.
    pub fn act(&mut self, x: &str, act: Act, stem: &str) -> String {
        match act {
            Act::Elu => {
                let o = self.node("Elu", &[x], &format!("{stem}.elu"));
                self.attr_float("alpha", 1.0);
                o
            }
            Act::Tanh => self.node("Tanh", &[x], &format!("{stem}.tanh")),
            Act::None => x.to_string(),
        }
    }

    /// An integer attribute on the last node.
    pub fn attr_int(&mut self, name: &str, v: i64) {
        let mut a = AttributeProto::new();
        a.name = name.into();
        a.type_ = AttributeType::INT.into();
        a.i = v;
        self.last_node().attribute.push(a);
    }

    /// An integer-list attribute on the last node.
    pub fn attr_ints(&mut self, name: &str, v: &[i64]) {
        let mut a = AttributeProto::new();
        a.name = name.into();
        a.type_ = AttributeType::INTS.into();
        a.ints = v.to_vec();
        self.last_node().attribute.push(a);
    }

    /// A float attribute on the last node.
    pub fn attr_float(&mut self, name: &str, v: f32) {
        let mut a = AttributeProto::new();
        a.name = name.into();
        a.type_ = AttributeType::FLOAT.into();
        a.f = v;
        self.last_node().attribute.push(a);
    }

    /// `Concat` of `xs` along `axis`.
    pub fn concat(&mut self, xs: &[&str], axis: i64, stem: &str) -> String {
        let o = self.node("Concat", xs, stem);
        self.attr_int("axis", axis);
        o
    }

    /// Makes `x` the graph output `name` of shape `dims`.
    pub fn output(&mut self, x: &str, name: &str, dims: &[Option<i64>]) {
        let _ = self.node("Identity", &[x], name);
        self.last_node().output = vec![name.into()];
        self.graph.output.push(value_info(name, dims));
    }

    /// The serialised model, with `metadata` (key, value).
    pub fn finish(self, doc: &str, metadata: &[(String, String)]) -> Result<Vec<u8>> {
        let mut model = ModelProto::new();
        model.ir_version = 8;
        model.producer_name = "tacl".into();
        model.producer_version = env!("CARGO_PKG_VERSION").into();
        model.doc_string = doc.into();
        let mut opset = OperatorSetIdProto::new();
        opset.domain = String::new();
        opset.version = 17;
        model.opset_import.push(opset);
        model.graph = Some(self.graph).into();
        for (k, v) in metadata {
            let mut e = StringStringEntryProto::new();
            e.key = k.clone();
            e.value = v.clone();
            model.metadata_props.push(e);
        }
        model
            .write_to_bytes()
            .map_err(|e| LearnError::Torch(format!("ONNX serialisation: {e}")))
    }
}
