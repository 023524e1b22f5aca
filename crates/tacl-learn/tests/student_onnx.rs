//! The student's encoder exported as ONNX, run through tract (an ONNX
//! runtime) for three steps with its GRU state fed back, against the Rust
//! encoder: the latent, the yaw and the state agree within 1e-4.

use tacl_learn::export_student::{self, encoder_onnx};
use tacl_learn::student::{DepthEncoder, StudentConfig};
use tacl_learn::tch::{self, Device, Kind, Tensor, nn};
use tract_onnx::prelude::*;

fn to_vec(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.flatten(0, -1).contiguous()).unwrap()
}

#[test]
fn the_onnx_encoder_steps_as_the_rust_one_with_its_state_explicit() {
    tch::manual_seed(9);
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = DepthEncoder::new(&vs.root(), StudentConfig::default(), 53).unwrap();
    let bytes = encoder_onnx(
        &enc,
        &vs.variables(),
        "encoder",
        53,
        &[("run".into(), "t".into())],
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("encoder.onnx");
    std::fs::write(&path, &bytes).unwrap();
    let n = 3usize;
    let model = tract_onnx::onnx()
        .model_for_path(&path)
        .unwrap()
        .with_input_fact(0, f32::fact([n, 58, 87]).into())
        .unwrap()
        .with_input_fact(1, f32::fact([n, 53]).into())
        .unwrap()
        .with_input_fact(2, f32::fact([1, n, 512]).into())
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap();
    let names: Vec<String> = model
        .model()
        .output_outlets()
        .unwrap()
        .iter()
        .map(|o| {
            model
                .model()
                .outlet_label(*o)
                .map(str::to_string)
                .unwrap_or_default()
        })
        .collect();
    assert_eq!(
        names,
        [
            export_student::LATENT,
            export_student::YAW,
            export_student::STATE_OUT
        ]
    );

    let mut state = enc.zero_state(n as i64);
    let mut onnx_state: Vec<f32> = vec![0.0; n * 512];
    let mut worst = 0.0f32;
    for step in 0..3 {
        let depth = Tensor::rand([n as i64, 58, 87], (Kind::Float, Device::Cpu)) - 0.5;
        let prop = Tensor::randn([n as i64, 53], (Kind::Float, Device::Cpu));
        let (want, next) = tch::no_grad(|| enc.step(&depth, &prop, &state));
        let inputs = tvec!(
            tract_ndarray::Array3::from_shape_vec((n, 58, 87), to_vec(&depth))
                .unwrap()
                .into_tvalue(),
            tract_ndarray::Array2::from_shape_vec((n, 53), to_vec(&prop))
                .unwrap()
                .into_tvalue(),
            tract_ndarray::Array3::from_shape_vec((1, n, 512), onnx_state.clone())
                .unwrap()
                .into_tvalue(),
        );
        let out = model.run(inputs).unwrap();
        let got = |k: usize| -> Vec<f32> {
            out[k]
                .to_plain_array_view::<f32>()
                .unwrap()
                .iter()
                .copied()
                .collect()
        };
        for (k, t) in [(0, &want.latent), (1, &want.yaw), (2, &next)] {
            let (g, w) = (got(k), to_vec(t));
            assert_eq!(g.len(), w.len(), "output {k} at step {step}");
            for (a, b) in g.iter().zip(&w) {
                worst = worst.max((a - b).abs());
            }
        }
        onnx_state = got(2);
        state = next;
    }
    assert!(worst < 1e-4, "largest difference {worst}");
    // The state mattered: the last step's state is not the first's.
    assert!(onnx_state.iter().any(|v| v.abs() > 1e-3));
}

#[test]
fn the_onnx_student_actor_acts_as_the_rust_one_on_the_history_latent() {
    use tacl_learn::{ActorCritic, ObsLayout, PolicyConfig};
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
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("actor.onnx");
    std::fs::write(&path, &bytes).unwrap();
    let n = 4usize;
    let model = tract_onnx::onnx()
        .model_for_path(&path)
        .unwrap()
        .with_input_fact(0, f32::fact([n, layout.num_obs()]).into())
        .unwrap()
        .with_input_fact(1, f32::fact([n, 32]).into())
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap();
    let obs = Tensor::randn(
        [n as i64, layout.num_obs() as i64],
        (Kind::Float, Device::Cpu),
    );
    let latent = Tensor::rand([n as i64, 32], (Kind::Float, Device::Cpu)) - 0.5;
    let want = tch::no_grad(|| ac.actor_mean_with(&obs, Some(&latent), true));
    let out = model
        .run(tvec!(
            tract_ndarray::Array2::from_shape_vec((n, layout.num_obs()), to_vec(&obs))
                .unwrap()
                .into_tvalue(),
            tract_ndarray::Array2::from_shape_vec((n, 32), to_vec(&latent))
                .unwrap()
                .into_tvalue(),
        ))
        .unwrap();
    let got: Vec<f32> = out[0]
        .to_plain_array_view::<f32>()
        .unwrap()
        .iter()
        .copied()
        .collect();
    let w = to_vec(&want);
    assert_eq!(got.len(), w.len());
    let worst = got
        .iter()
        .zip(&w)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "largest difference {worst}");
    // The history is read: the privileged-encoder actor differs.
    let other = to_vec(&tch::no_grad(|| {
        ac.actor_mean_with(&obs, Some(&latent), false)
    }));
    assert!(other.iter().zip(&w).any(|(a, b)| (a - b).abs() > 1e-3));
}
