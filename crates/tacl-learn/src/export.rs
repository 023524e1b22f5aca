//! The deployed actor as an ONNX graph: observation `obs` (`batch x num_obs`)
//! in, action mean `actions` (`batch x num_actions`) out, exactly what
//! [`Ppo::act_deterministic`] computes (the estimator's privileged explicit
//! state when the run has one, the privileged-encoder latent). The graph is
//! built from the ONNX schema's own message types (`onnx-protobuf`) with
//! Slice, Gemm, Elu, Tanh and Concat nodes at opset 17; the observation
//! layout and the caller's metadata go into `metadata_props`.

use crate::error::Result;
use crate::onnx_graph::{Act, Builder, value_info};
use crate::ppo::Ppo;

/// Name of the graph input.
pub const INPUT: &str = "obs";
/// Name of the graph output.
pub const OUTPUT: &str = "actions";

/// The ONNX bytes of `ppo`'s deployed actor, with `metadata` (key, value)
/// added to the observation layout.
pub fn actor_onnx(ppo: &Ppo, metadata: &[(String, String)]) -> Result<Vec<u8>> {
    let l = ppo.ac.layout;
    let vars = ppo.vs.variables();
    let mut b = Builder::new("tacl_actor");
    b.graph
        .input
        .push(value_info(INPUT, &[None, Some(l.num_obs() as i64)]));
    let scan_at = l.n_proprio;
    let pe_at = scan_at + l.n_scan;
    let pl_at = pe_at + l.n_priv_explicit;
    let proprio = b.slice(INPUT, 0, l.n_proprio, "proprio");
    let hidden_then_linear = |k: usize, n: usize| if k + 1 == n { Act::None } else { Act::Elu };
    let mut parts = vec![proprio.clone()];
    if l.n_scan > 0 {
        let scan = b.slice(INPUT, scan_at, pe_at, "scan");
        let z = b.mlp(&vars, "actor.scan_encoder", &scan, &|k, n| {
            if k + 1 == n { Act::Tanh } else { Act::Elu }
        })?;
        parts.push(z);
    }
    if l.n_priv_explicit > 0 {
        let pe = if ppo.estimator.is_some() {
            b.mlp(&vars, "estimator", &proprio, &hidden_then_linear)?
        } else {
            b.slice(INPUT, pe_at, pl_at, "priv_explicit")
        };
        parts.push(pe);
    }
    if l.n_priv_latent > 0 {
        let pl = b.slice(INPUT, pl_at, pl_at + l.n_priv_latent, "priv_latent");
        parts.push(b.mlp(&vars, "actor.priv_encoder", &pl, &|_, _| Act::Elu)?);
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let cat = b.concat(&refs, 1, "backbone_in");
    let mean = b.mlp(&vars, "actor.backbone", &cat, &hidden_then_linear)?;
    b.output(&mean, OUTPUT, &[None, Some(ppo.ac.num_actions)]);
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
    b.finish("tacl actor: observation in, action mean out", &meta)
}
