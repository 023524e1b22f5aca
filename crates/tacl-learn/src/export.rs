//! The deployed actor as an ONNX graph: observation `obs` (`batch x num_obs`)
//! in, action mean `actions` (`batch x num_actions`) out, exactly what
//! [`Ppo::act_deterministic`] computes (the estimator's privileged explicit
//! state when the run has one, the privileged-encoder latent). The graph is
//! built from the ONNX schema's own message types (`onnx-protobuf`) with
//! Slice, Gemm, Elu, Tanh and Concat nodes at opset 17; the observation
//! layout and the caller's metadata go into `metadata_props`.

use onnx_protobuf::{
    GraphProto, Message, ModelProto, NodeProto, OperatorSetIdProto, StringStringEntryProto,
    TensorProto, TensorShapeProto, TypeProto, ValueInfoProto, attribute_proto::AttributeType,
    tensor_proto::DataType, tensor_shape_proto::Dimension, type_proto,
};
use tch::{Kind, Tensor};

use crate::error::{LearnError, Result};
use crate::ppo::Ppo;

/// Name of the graph input.
pub const INPUT: &str = "obs";
/// Name of the graph output.
pub const OUTPUT: &str = "actions";

#[derive(Clone, Copy, PartialEq)]
enum Act {
    Elu,
    Tanh,
    None,
}

struct Builder {
    graph: GraphProto,
    next: usize,
}

fn value_info(name: &str, cols: i64) -> ValueInfoProto {
    let mut batch = Dimension::new();
    batch.set_dim_param("batch".into());
    let mut width = Dimension::new();
    width.set_dim_value(cols);
    let mut shape = TensorShapeProto::new();
    shape.dim = vec![batch, width];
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
    fn fresh(&mut self, stem: &str) -> String {
        self.next += 1;
        format!("{stem}_{}", self.next)
    }

    fn init_f32(&mut self, name: &str, t: &Tensor) {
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

    fn init_i64(&mut self, name: &str, v: &[i64]) {
        let mut p = TensorProto::new();
        p.name = name.into();
        p.data_type = DataType::INT64 as i32;
        p.dims = vec![v.len() as i64];
        p.int64_data = v.to_vec();
        self.graph.initializer.push(p);
    }

    fn node(&mut self, op: &str, inputs: &[&str], stem: &str) -> String {
        let out = self.fresh(stem);
        let mut n = NodeProto::new();
        n.op_type = op.into();
        n.name = format!("{op}_{out}");
        n.input = inputs.iter().map(|s| s.to_string()).collect();
        n.output = vec![out.clone()];
        self.graph.node.push(n);
        out
    }

    fn last_node(&mut self) -> &mut NodeProto {
        self.graph.node.last_mut().expect("a node")
    }

    /// `x[:, start:end]`.
    fn slice(&mut self, x: &str, start: usize, end: usize, stem: &str) -> String {
        let (s, e, a) = (self.fresh("start"), self.fresh("end"), self.fresh("axes"));
        self.init_i64(&s, &[start as i64]);
        self.init_i64(&e, &[end as i64]);
        self.init_i64(&a, &[1]);
        self.node("Slice", &[x, &s, &e, &a], stem)
    }

    /// The linear layers `prefix.0 ..` of `ppo`'s store, each followed by
    /// its activation in `acts`.
    fn mlp(
        &mut self,
        ppo: &Ppo,
        prefix: &str,
        x: &str,
        acts: &dyn Fn(usize, usize) -> Act,
    ) -> Result<String> {
        let vars = ppo.vs.variables();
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
            let mut trans_b = onnx_protobuf::AttributeProto::new();
            trans_b.name = "transB".into();
            trans_b.type_ = AttributeType::INT.into();
            trans_b.i = 1;
            self.last_node().attribute.push(trans_b);
            h = match acts(k, n_layers) {
                Act::Elu => {
                    let o = self.node("Elu", &[&h], &format!("{prefix}.{k}.elu"));
                    let mut alpha = onnx_protobuf::AttributeProto::new();
                    alpha.name = "alpha".into();
                    alpha.type_ = AttributeType::FLOAT.into();
                    alpha.f = 1.0;
                    self.last_node().attribute.push(alpha);
                    o
                }
                Act::Tanh => self.node("Tanh", &[&h], &format!("{prefix}.{k}.tanh")),
                Act::None => h,
            };
        }
        Ok(h)
    }
}

/// The ONNX bytes of `ppo`'s deployed actor, with `metadata` (key, value)
/// added to the observation layout.
pub fn actor_onnx(ppo: &Ppo, metadata: &[(String, String)]) -> Result<Vec<u8>> {
    let l = ppo.ac.layout;
    let mut b = Builder {
        graph: GraphProto::new(),
        next: 0,
    };
    b.graph.name = "tacl_actor".into();
    b.graph.input.push(value_info(INPUT, l.num_obs() as i64));
    let scan_at = l.n_proprio;
    let pe_at = scan_at + l.n_scan;
    let pl_at = pe_at + l.n_priv_explicit;
    let proprio = b.slice(INPUT, 0, l.n_proprio, "proprio");
    let hidden_then_linear = |k: usize, n: usize| if k + 1 == n { Act::None } else { Act::Elu };
    let mut parts = vec![proprio.clone()];
    if l.n_scan > 0 {
        let scan = b.slice(INPUT, scan_at, pe_at, "scan");
        let z = b.mlp(ppo, "actor.scan_encoder", &scan, &|k, n| {
            if k + 1 == n { Act::Tanh } else { Act::Elu }
        })?;
        parts.push(z);
    }
    if l.n_priv_explicit > 0 {
        let pe = if ppo.estimator.is_some() {
            b.mlp(ppo, "estimator", &proprio, &hidden_then_linear)?
        } else {
            b.slice(INPUT, pe_at, pl_at, "priv_explicit")
        };
        parts.push(pe);
    }
    if l.n_priv_latent > 0 {
        let pl = b.slice(INPUT, pl_at, pl_at + l.n_priv_latent, "priv_latent");
        parts.push(b.mlp(ppo, "actor.priv_encoder", &pl, &|_, _| Act::Elu)?);
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let cat = b.node("Concat", &refs, "backbone_in");
    let mut axis = onnx_protobuf::AttributeProto::new();
    axis.name = "axis".into();
    axis.type_ = AttributeType::INT.into();
    axis.i = 1;
    b.last_node().attribute.push(axis);
    let mean = b.mlp(ppo, "actor.backbone", &cat, &hidden_then_linear)?;
    let out = b.node("Identity", &[&mean], "out");
    b.last_node().output = vec![OUTPUT.into()];
    let _ = out;
    b.graph.output.push(value_info(OUTPUT, ppo.ac.num_actions));

    let mut model = ModelProto::new();
    model.ir_version = 8;
    model.producer_name = "tacl".into();
    model.producer_version = env!("CARGO_PKG_VERSION").into();
    model.doc_string = "tacl actor: observation in, action mean out".into();
    let mut opset = OperatorSetIdProto::new();
    opset.domain = String::new();
    opset.version = 17;
    model.opset_import.push(opset);
    model.graph = Some(b.graph).into();
    let layout = serde_json::json!({
        "num_obs": l.num_obs(),
        "proprio": [0, l.n_proprio],
        "scan": [scan_at, pe_at],
        "priv_explicit": [pe_at, pl_at],
        "priv_latent": [pl_at, pl_at + l.n_priv_latent],
        "history": [pl_at + l.n_priv_latent, l.num_obs()],
        "history_len": l.history_len,
        "num_actions": ppo.ac.num_actions,
    });
    let mut meta = vec![
        ("observation_layout".to_string(), layout.to_string()),
        (
            "privileged_explicit_source".to_string(),
            if ppo.estimator.is_some() {
                "estimator"
            } else {
                "observation"
            }
            .to_string(),
        ),
        (
            "latent_source".to_string(),
            "privileged_encoder".to_string(),
        ),
    ];
    meta.extend(metadata.iter().cloned());
    for (k, v) in meta {
        let mut e = StringStringEntryProto::new();
        e.key = k;
        e.value = v;
        model.metadata_props.push(e);
    }
    model
        .write_to_bytes()
        .map_err(|e| LearnError::Torch(format!("ONNX serialisation: {e}")))
}
