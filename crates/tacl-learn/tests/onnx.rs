//! The exported ONNX actor, run through tract (an ONNX runtime), matches the
//! Rust actor within 1e-5, with and without the estimator.

use tacl_learn::tch::Device;
use tacl_learn::{PolicyConfig, Ppo, PpoConfig};

mod common;
use common::TEACHER;
use tract_onnx::prelude::*;

fn check(estimator: bool) {
    tacl_learn::tch::manual_seed(21);
    let ppo = Ppo::new(
        TEACHER,
        12,
        &PolicyConfig::default(),
        PpoConfig {
            estimator,
            ..Default::default()
        },
        Device::Cpu,
    )
    .unwrap();
    let bytes = tacl_learn::export::actor_onnx(&ppo, &[("run".into(), "test".into())]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("actor.onnx");
    std::fs::write(&path, &bytes).unwrap();

    let n = 5;
    let n_obs = 753;
    let obs: Vec<f32> = (0..n * n_obs)
        .map(|i| (((i * 7919) % 2003) as f32 / 1001.5) - 1.0)
        .collect();
    let want = ppo.act_deterministic(&obs);

    let model = tract_onnx::onnx()
        .model_for_path(&path)
        .unwrap()
        .with_input_fact(0, f32::fact([n, n_obs]).into())
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap();
    let input: Tensor = tract_ndarray::Array2::from_shape_vec((n, n_obs), obs.clone())
        .unwrap()
        .into();
    let out = model.run(tvec!(input.into())).unwrap();
    let got: Vec<f32> = out[0]
        .to_plain_array_view::<f32>()
        .unwrap()
        .iter()
        .copied()
        .collect();
    assert_eq!(got.len(), n * 12);
    let worst = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "ONNX and Rust actors differ by {worst}");
    // The estimator matters: the observation's own privileged part is not used.
    if estimator {
        assert_ne!(want, ppo.act_inference(&obs));
    }

    // Names and metadata.
    let proto = tract_onnx::onnx().proto_model_for_path(&path).unwrap();
    let g = proto.graph.as_ref().unwrap();
    assert_eq!(g.input[0].name, "obs");
    assert_eq!(g.output[0].name, "actions");
    let meta: std::collections::HashMap<_, _> = proto
        .metadata_props
        .iter()
        .map(|p| (p.key.clone(), p.value.clone()))
        .collect();
    assert!(meta["observation_layout"].contains("\"num_obs\":753"));
    assert_eq!(meta["run"], "test");
}

#[test]
fn onnx_actor_matches_the_rust_actor() {
    check(false);
}

#[test]
fn onnx_actor_with_the_estimator_matches_the_rust_actor() {
    check(true);
}
