//! The deployed actor as an ONNX graph: observation `obs` (`batch x num_obs`)
//! in, action mean `actions` (`batch x num_actions`) out, exactly what
//! [`Ppo::act_deterministic`] computes (the estimator's privileged explicit
//! state when the run has one, the privileged-encoder latent). The graph is
//! built from the ONNX schema's own message types (`onnx-protobuf`) with
//! Slice, Gemm, Elu, Tanh and Concat nodes at opset 17; the observation
//! layout and the caller's metadata go into `metadata_props`. The depth
//! student's actor ([`student_actor_onnx`]) takes the encoder's scan latent
//! as a second input and its history encoder (Reshape, Transpose, Conv) in
//! place of the privileged encoder.

use std::collections::HashMap;

use tch::Tensor;

use crate::error::{LearnError, Result};
use crate::modules::ActorCritic;
use crate::onnx_graph::{Act, Builder, value_info};
use crate::ppo::Ppo;

/// Name of the graph input.
pub const INPUT: &str = "obs";
/// Name of the graph output.
pub const OUTPUT: &str = "actions";

/// Name of the student actor's second input, the encoder's scan latent.
pub const LATENT_INPUT: &str = "scan_latent";

/// The ONNX bytes of `ppo`'s deployed actor, with `metadata` (key, value)
/// added to the observation layout.
pub fn actor_onnx(ppo: &Ppo, metadata: &[(String, String)]) -> Result<Vec<u8>> {
    let vars = ppo.vs.variables();
    actor_graph(&ppo.ac, &vars, ppo.estimator.is_some(), None, metadata)
}

/// The ONNX bytes of the depth student's actor (`ac` with the parameters
/// `vars`, a scan latent of `latent` values): `obs` with the yaw errors the encoder predicted in place of the
/// true ones, and `scan_latent` (`batch x latent`, the encoder's) in;
/// `actions` out. Its latent is the history encoder's, as the student's
/// ([`crate::ActorCritic::actor_mean_with`] with `hist_encoding`).
pub fn student_actor_onnx(
    ac: &ActorCritic,
    vars: &HashMap<String, Tensor>,
    latent: i64,
    estimator: bool,
    metadata: &[(String, String)],
) -> Result<Vec<u8>> {
    actor_graph(ac, vars, estimator, Some(latent), metadata)
}

fn actor_graph(
    ac: &ActorCritic,
    vars: &HashMap<String, Tensor>,
    estimator: bool,
    student_latent: Option<i64>,
    metadata: &[(String, String)],
) -> Result<Vec<u8>> {
    let student = student_latent.is_some();
    let l = ac.layout;
    let mut b = Builder::new(if student {
        "tacl_student_actor"
    } else {
        "tacl_actor"
    });
    b.graph
        .input
        .push(value_info(INPUT, &[None, Some(l.num_obs() as i64)]));
    let scan_at = l.n_proprio;
    let pe_at = scan_at + l.n_scan;
    let pl_at = pe_at + l.n_priv_explicit;
    let hist_at = pl_at + l.n_priv_latent;
    let proprio = b.slice(INPUT, 0, l.n_proprio, "proprio");
    let hidden_then_linear = |k: usize, n: usize| if k + 1 == n { Act::None } else { Act::Elu };
    let mut parts = vec![proprio.clone()];
    if let Some(latent) = student_latent {
        b.graph
            .input
            .push(value_info(LATENT_INPUT, &[None, Some(latent)]));
        parts.push(LATENT_INPUT.to_string());
    } else if l.n_scan > 0 {
        let scan = b.slice(INPUT, scan_at, pe_at, "scan");
        let z = b.mlp(vars, "actor.scan_encoder", &scan, &|k, n| {
            if k + 1 == n { Act::Tanh } else { Act::Elu }
        })?;
        parts.push(z);
    }
    if l.n_priv_explicit > 0 {
        let pe = if estimator {
            b.mlp(vars, "estimator", &proprio, &hidden_then_linear)?
        } else {
            b.slice(INPUT, pe_at, pl_at, "priv_explicit")
        };
        parts.push(pe);
    }
    if l.n_priv_latent > 0 {
        let z = if student {
            let hist = b.slice(INPUT, hist_at, l.num_obs(), "history");
            history_encoder(&mut b, vars, &hist, l.n_proprio, l.history_len)?
        } else {
            let pl = b.slice(INPUT, pl_at, hist_at, "priv_latent");
            b.mlp(vars, "actor.priv_encoder", &pl, &|_, _| Act::Elu)?
        };
        parts.push(z);
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let cat = b.concat(&refs, 1, "backbone_in");
    let mean = b.mlp(vars, "actor.backbone", &cat, &hidden_then_linear)?;
    b.output(&mean, OUTPUT, &[None, Some(ac.num_actions)]);
    let layout = serde_json::json!({
        "num_obs": l.num_obs(),
        "proprio": [0, l.n_proprio],
        "scan": [scan_at, pe_at],
        "priv_explicit": [pe_at, pl_at],
        "priv_latent": [pl_at, hist_at],
        "history": [hist_at, l.num_obs()],
        "history_len": l.history_len,
        "num_actions": ac.num_actions,
    });
    let mut meta = vec![
        ("observation_layout".to_string(), layout.to_string()),
        (
            "privileged_explicit_source".to_string(),
            if estimator {
                "estimator"
            } else {
                "observation"
            }
            .to_string(),
        ),
        (
            "latent_source".to_string(),
            if student {
                "history_encoder"
            } else {
                "privileged_encoder"
            }
            .to_string(),
        ),
    ];
    if student {
        meta.push((
            "scan_latent_source".to_string(),
            "input scan_latent (the student encoder's)".to_string(),
        ));
    }
    meta.extend(metadata.iter().cloned());
    let doc = if student {
        "tacl student actor: observation and the encoder's scan latent in, action mean out"
    } else {
        "tacl actor: observation in, action mean out"
    };
    b.finish(doc, &meta)
}

/// The history encoder on `hist` (`batch x len * n_proprio`): a linear
/// layer per frame, two 1-D convolutions over time, a linear layer, each
/// followed by ELU (`modules::HistoryEncoder`).
fn history_encoder(
    b: &mut Builder,
    vars: &HashMap<String, Tensor>,
    hist: &str,
    n_proprio: usize,
    len: usize,
) -> Result<String> {
    let p = "actor.history_encoder";
    let get = |name: &str| -> Result<Tensor> {
        vars.get(&format!("{p}.{name}"))
            .map(|t| t.shallow_clone())
            .ok_or_else(|| LearnError::Torch(format!("no parameter `{p}.{name}`")))
    };
    let init = |b: &mut Builder, name: &str| -> Result<String> {
        let full = format!("{p}.{name}");
        b.init_f32(&full, &get(name)?);
        Ok(full)
    };
    let shape = |b: &mut Builder, dims: &[i64]| {
        let s = b.fresh("shape");
        b.init_i64(&s, dims);
        s
    };
    let frames_shape = shape(b, &[-1, n_proprio as i64]);
    let frames = b.node("Reshape", &[hist, &frames_shape], "frames");
    let (w, bias) = (init(b, "frame.weight")?, init(b, "frame.bias")?);
    let f = b.node("Gemm", &[&frames, &w, &bias], "frame");
    b.attr_int("transB", 1);
    let f = b.act(&f, Act::Elu, "frame");
    let width = get("frame.weight")?.size()[0];
    let seq_shape = shape(b, &[-1, len as i64, width]);
    let seq = b.node("Reshape", &[&f, &seq_shape], "sequence");
    let chans = b.node("Transpose", &[&seq], "channels");
    b.attr_ints("perm", &[0, 2, 1]);
    let (w1, b1) = (init(b, "conv1.weight")?, init(b, "conv1.bias")?);
    let c1 = b.node("Conv", &[&chans, &w1, &b1], "conv1");
    b.attr_ints("strides", &[2]);
    let c1 = b.act(&c1, Act::Elu, "conv1");
    let (w2, b2) = (init(b, "conv2.weight")?, init(b, "conv2.bias")?);
    let c2 = b.node("Conv", &[&c1, &w2, &b2], "conv2");
    let c2 = b.act(&c2, Act::Elu, "conv2");
    let flat = b.node("Flatten", &[&c2], "history_flat");
    b.attr_int("axis", 1);
    let (wo, bo) = (init(b, "out.weight")?, init(b, "out.bias")?);
    let out = b.node("Gemm", &[&flat, &wo, &bo], "history_out");
    b.attr_int("transB", 1);
    Ok(b.act(&out, Act::Elu, "history_out"))
}
