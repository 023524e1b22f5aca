//! The exported ONNX graphs parse as ONNX models (opset 17) with their named
//! inputs and outputs and their metadata, and the variants they export
//! compute something different from the ones they do not. That the graphs
//! compute what the Rust networks do is checked in python/tests/test_onnx.py,
//! through ONNX Runtime.

use onnx_protobuf::{Message, ModelProto};
use tacl_learn::export_student::{self, encoder_onnx};
use tacl_learn::student::{DepthEncoder, StudentConfig};
use tacl_learn::tch::{self, Device, Kind, Tensor, nn};
use tacl_learn::{ActorCritic, ObsLayout, PolicyConfig, Ppo, PpoConfig};

mod common;
use common::TEACHER;

/// The model of `bytes`: its inputs, outputs and metadata.
fn parse(bytes: &[u8]) -> (Vec<String>, Vec<String>, Vec<(String, String)>) {
    let m = ModelProto::parse_from_bytes(bytes).unwrap();
    assert_eq!(m.opset_import[0].version, 17);
    let g = m.graph.as_ref().unwrap();
    let names = |v: &[onnx_protobuf::ValueInfoProto]| v.iter().map(|i| i.name.clone()).collect();
    let meta = m
        .metadata_props
        .iter()
        .map(|p| (p.key.clone(), p.value.clone()))
        .collect();
    (names(&g.input), names(&g.output), meta)
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.flatten(0, -1).contiguous()).unwrap()
}

fn teacher(estimator: bool) {
    tch::manual_seed(21);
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
    let (inputs, outputs, meta) = parse(&bytes);
    assert_eq!(inputs, ["obs"]);
    assert_eq!(outputs, ["actions"]);
    let get = |k: &str| meta.iter().find(|(m, _)| m == k).map(|(_, v)| v.clone());
    assert!(
        get("observation_layout")
            .unwrap()
            .contains("\"num_obs\":753")
    );
    assert_eq!(get("run").as_deref(), Some("test"));
    // The exported actor is the deployed one: with the estimator it does not
    // read the observation's own privileged part.
    let obs: Vec<f32> = (0..5 * 753)
        .map(|i| (((i * 7919) % 2003) as f32 / 1001.5) - 1.0)
        .collect();
    let differs = ppo.act_deterministic(&obs) != ppo.act_inference(&obs);
    assert_eq!(differs, estimator);
}

#[test]
fn the_actor_exports_with_its_names_and_layout() {
    teacher(false);
}

#[test]
fn the_actor_with_the_estimator_exports_the_deployed_actor() {
    teacher(true);
}

#[test]
fn the_student_encoder_exports_its_state_as_an_input_and_an_output() {
    tch::manual_seed(9);
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = DepthEncoder::new(&vs.root(), StudentConfig::default(), 53).unwrap();
    let bytes = encoder_onnx(&enc, &vs.variables(), "encoder", 53, &[]).unwrap();
    let (inputs, outputs, _) = parse(&bytes);
    assert_eq!(
        inputs,
        [
            export_student::DEPTH,
            export_student::PROPRIO,
            export_student::STATE_IN
        ]
    );
    assert_eq!(
        outputs,
        [
            export_student::LATENT,
            export_student::YAW,
            export_student::STATE_OUT
        ]
    );
    // The state is read: a step from another state gives another latent.
    let depth = Tensor::rand([2, 58, 87], (Kind::Float, Device::Cpu)) - 0.5;
    let prop = Tensor::randn([2, 53], (Kind::Float, Device::Cpu));
    let zero = enc.zero_state(2);
    let (a, next) = tch::no_grad(|| enc.step(&depth, &prop, &zero));
    let (b, _) = tch::no_grad(|| enc.step(&depth, &prop, &next));
    assert_ne!(to_vec(&a.latent), to_vec(&b.latent));
}

#[test]
fn the_student_actor_exports_with_the_latent_input_and_reads_the_history() {
    tch::manual_seed(4);
    let layout = ObsLayout {
        n_proprio: 53,
        n_scan: 132,
        n_priv_explicit: 9,
        n_priv_latent: 29,
        history_len: 10,
    };
    let vs = nn::VarStore::new(Device::Cpu);
    let ac = ActorCritic::new(&vs.root(), layout, 12, &PolicyConfig::default());
    let bytes =
        tacl_learn::export::student_actor_onnx(&ac, &vs.variables(), 32, false, &[]).unwrap();
    let (inputs, outputs, _) = parse(&bytes);
    assert_eq!(inputs, ["obs", "scan_latent"]);
    assert_eq!(outputs, ["actions"]);
    // The student's actor is the history encoder's: the privileged-encoder
    // actor differs.
    let obs = Tensor::randn([4, layout.num_obs() as i64], (Kind::Float, Device::Cpu));
    let latent = Tensor::rand([4, 32], (Kind::Float, Device::Cpu)) - 0.5;
    let hist = to_vec(&tch::no_grad(|| {
        ac.actor_mean_with(&obs, Some(&latent), true)
    }));
    let other = to_vec(&tch::no_grad(|| {
        ac.actor_mean_with(&obs, Some(&latent), false)
    }));
    assert!(other.iter().zip(&hist).any(|(a, b)| (a - b).abs() > 1e-3));
}
