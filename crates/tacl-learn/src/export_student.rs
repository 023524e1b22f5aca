//! The depth student's encoder as an ONNX graph with its GRU state as an
//! explicit input and output, so that a deployment steps it at the camera's
//! rate and keeps the state itself (recurrent exports that hide the state
//! are a known failure elsewhere). Inputs `depth` (`batch x H x W`, the
//! normalised image), `proprio` (`batch x n_proprio`) and `gru_state_in`
//! (`1 x batch x hidden`); outputs `scan_latent` (`batch x latent`), `yaw`
//! (`batch x 2`, rad) and `gru_state_out`. The GRU cell is written out as
//! its gates (PyTorch's equations), not ONNX's GRU operator, so that every
//! runtime reads it the same way.

use std::collections::HashMap;

use tch::{Kind, Tensor};

use crate::error::{LearnError, Result};
use crate::onnx_graph::{Act, Builder, value_info};
use crate::student::DepthEncoder;

/// Input: the depth image.
pub const DEPTH: &str = "depth";
/// Input: proprioception (its yaw columns are masked inside).
pub const PROPRIO: &str = "proprio";
/// Input: the GRU state.
pub const STATE_IN: &str = "gru_state_in";
/// Output: the scan latent for the actor.
pub const LATENT: &str = "scan_latent";
/// Output: the predicted yaw errors, rad.
pub const YAW: &str = "yaw";
/// Output: the next GRU state.
pub const STATE_OUT: &str = "gru_state_out";

/// The ONNX bytes of `enc`, whose parameters are `vars` under `prefix`
/// (`encoder` when built at a var store's root), with `metadata` added.
pub fn encoder_onnx(
    enc: &DepthEncoder,
    vars: &HashMap<String, Tensor>,
    prefix: &str,
    n_proprio: i64,
    metadata: &[(String, String)],
) -> Result<Vec<u8>> {
    let cfg = enc.config();
    let [h, w] = cfg.image_px;
    let hidden = cfg.gru_hidden;
    let get = |name: &str| -> Result<Tensor> {
        vars.get(&format!("{prefix}.{name}"))
            .map(|t| t.shallow_clone())
            .ok_or_else(|| LearnError::Torch(format!("no parameter `{prefix}.{name}`")))
    };
    let mut b = Builder::new("tacl_student_encoder");
    b.graph
        .input
        .push(value_info(DEPTH, &[None, Some(h), Some(w)]));
    b.graph
        .input
        .push(value_info(PROPRIO, &[None, Some(n_proprio)]));
    b.graph
        .input
        .push(value_info(STATE_IN, &[Some(1), None, Some(hidden)]));
    let axes1 = b.fresh("axes");
    b.init_i64(&axes1, &[1]);
    let axes0 = b.fresh("axes");
    b.init_i64(&axes0, &[0]);

    // The image backbone.
    let x = b.node("Unsqueeze", &[DEPTH, &axes1], "image");
    let conv = |b: &mut Builder, x: &str, name: &str| -> Result<String> {
        let (wt, bs) = (
            format!("{prefix}.{name}.weight"),
            format!("{prefix}.{name}.bias"),
        );
        b.init_f32(&wt, &get(&format!("{name}.weight"))?);
        b.init_f32(&bs, &get(&format!("{name}.bias"))?);
        Ok(b.node("Conv", &[x, &wt, &bs], name))
    };
    let c1 = conv(&mut b, &x, "conv1")?;
    let p1 = b.node("MaxPool", &[&c1], "pool");
    b.attr_ints("kernel_shape", &[2, 2]);
    b.attr_ints("strides", &[2, 2]);
    let e1 = b.act(&p1, Act::Elu, "pool");
    let c2 = conv(&mut b, &e1, "conv2")?;
    let e2 = b.act(&c2, Act::Elu, "conv2");
    let flat = b.node("Flatten", &[&e2], "flat");
    b.attr_int("axis", 1);
    // A linear layer `x W^T + b` from the parameters `w` and `bias`.
    let linear = |b: &mut Builder, x: &str, w: &str, bias: &str, stem: &str| -> Result<String> {
        let (wt, bs) = (format!("{prefix}.{w}"), format!("{prefix}.{bias}"));
        b.init_f32(&wt, &get(w)?);
        b.init_f32(&bs, &get(bias)?);
        let y = b.node("Gemm", &[x, &wt, &bs], stem);
        b.attr_int("transB", 1);
        Ok(y)
    };
    let gemm = |b: &mut Builder, x: &str, name: &str, act: Act| -> Result<String> {
        let y = linear(
            b,
            x,
            &format!("{name}.weight"),
            &format!("{name}.bias"),
            name,
        )?;
        Ok(b.act(&y, act, name))
    };
    let f1 = gemm(&mut b, &flat, "fc1", Act::Elu)?;
    let img = gemm(&mut b, &f1, "fc2", Act::Elu)?;

    // Proprioception without its yaw columns, then the combination MLP.
    let [a, e] = cfg.hidden_proprio_cols;
    let mask = Tensor::ones([1, n_proprio], (Kind::Float, tch::Device::Cpu));
    let _ = mask.narrow(1, a, e - a).fill_(0.0);
    let mask_name = b.fresh("proprio_mask");
    b.init_f32(&mask_name, &mask);
    let prop = b.node("Mul", &[PROPRIO, &mask_name], "proprio_masked");
    let cat = b.concat(&[&img, &prop], 1, "combine_in");
    let c0 = gemm(&mut b, &cat, "combine0", Act::Elu)?;
    let gru_in = gemm(&mut b, &c0, "combine1", Act::None)?;

    // The GRU cell, PyTorch's gate order (r, z, n):
    // r = s(W_ir x + b_ir + W_hr h + b_hr), z likewise,
    // n = tanh(W_in x + b_in + r (W_hn h + b_hn)), h' = n + z (h - n).
    let hprev = b.node("Squeeze", &[STATE_IN, &axes0], "h");
    let gi = linear(&mut b, &gru_in, "gru.weight_ih_l0", "gru.bias_ih_l0", "gi")?;
    let gh = linear(&mut b, &hprev, "gru.weight_hh_l0", "gru.bias_hh_l0", "gh")?;
    let hs = hidden as usize;
    let (ir, iz, inn) = (
        b.slice(&gi, 0, hs, "i_r"),
        b.slice(&gi, hs, 2 * hs, "i_z"),
        b.slice(&gi, 2 * hs, 3 * hs, "i_n"),
    );
    let (hr, hz, hn) = (
        b.slice(&gh, 0, hs, "h_r"),
        b.slice(&gh, hs, 2 * hs, "h_z"),
        b.slice(&gh, 2 * hs, 3 * hs, "h_n"),
    );
    let r_sum = b.node("Add", &[&ir, &hr], "r_in");
    let r = b.node("Sigmoid", &[&r_sum], "r");
    let z_sum = b.node("Add", &[&iz, &hz], "z_in");
    let z = b.node("Sigmoid", &[&z_sum], "z");
    let rh = b.node("Mul", &[&r, &hn], "r_hn");
    let n_sum = b.node("Add", &[&inn, &rh], "n_in");
    let n = b.node("Tanh", &[&n_sum], "n");
    let diff = b.node("Sub", &[&hprev, &n], "h_minus_n");
    let zd = b.node("Mul", &[&z, &diff], "z_diff");
    let hnext = b.node("Add", &[&n, &zd], "h_next");
    let state = b.node("Unsqueeze", &[&hnext, &axes0], "state");

    // The head: tanh, then the latent and the scaled yaw.
    let head = gemm(&mut b, &hnext, "head", Act::Tanh)?;
    let lat = cfg.latent as usize;
    let latent = b.slice(&head, 0, lat, "latent");
    let yaw_raw = b.slice(&head, lat, lat + 2, "yaw_raw");
    let scale = b.fresh("yaw_scale");
    b.init_f32(&scale, &Tensor::from_slice(&[cfg.yaw_scale as f32]));
    let yaw = b.node("Mul", &[&yaw_raw, &scale], "yaw");
    b.output(&latent, LATENT, &[None, Some(cfg.latent)]);
    b.output(&yaw, YAW, &[None, Some(2)]);
    b.output(&state, STATE_OUT, &[Some(1), None, Some(hidden)]);
    let mut meta = vec![(
        "student".to_string(),
        serde_json::json!({
            "image_px": cfg.image_px,
            "n_proprio": n_proprio,
            "latent": cfg.latent,
            "gru_hidden": hidden,
            "yaw_scale": cfg.yaw_scale,
            "hidden_proprio_cols": cfg.hidden_proprio_cols,
        })
        .to_string(),
    )];
    meta.extend(metadata.iter().cloned());
    b.finish(
        "tacl depth student encoder: depth, proprio, GRU state in; scan latent, yaw, GRU state out",
        &meta,
    )
}
