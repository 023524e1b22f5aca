//! Actor-critic weights round-trip through safetensors; a file of another
//! network shape is refused.

use tacl_learn::tch::Device;
use tacl_learn::{ObsLayout, PolicyConfig, Ppo, PpoConfig};

#[test]
fn teacher_weights_round_trip_through_safetensors() {
    tacl_learn::tch::manual_seed(3);
    let layout = ObsLayout::TEACHER;
    assert_eq!(layout.num_obs(), 753);
    let a = Ppo::new(
        layout,
        12,
        &PolicyConfig::default(),
        PpoConfig::default(),
        Device::Cpu,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.safetensors");
    a.vs.save(&path).unwrap();
    tacl_learn::tch::manual_seed(4);
    let mut b = Ppo::new(
        layout,
        12,
        &PolicyConfig::default(),
        PpoConfig::default(),
        Device::Cpu,
    )
    .unwrap();
    let obs: Vec<f32> = (0..2 * 753)
        .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
        .collect();
    assert_ne!(
        a.act_inference(&obs),
        b.act_inference(&obs),
        "different seeds, same weights"
    );
    b.vs.load(&path).unwrap();
    assert_eq!(a.act_inference(&obs), b.act_inference(&obs));
    assert_eq!(a.values(&obs), b.values(&obs));
    // History-encoder path runs on the teacher layout too.
    assert_eq!(a.act(&obs, true).actions.len(), 24);

    // Another shape: a smaller actor.
    let small = PolicyConfig {
        actor_hidden: vec![64, 64],
        ..Default::default()
    };
    let mut c = Ppo::new(layout, 12, &small, PpoConfig::default(), Device::Cpu).unwrap();
    assert!(
        c.vs.load(&path).is_err(),
        "a checkpoint of another shape must not load"
    );
}

#[test]
fn out_of_range_hyper_parameters_are_named() {
    let cfg = PpoConfig {
        gamma: 1.5,
        ..Default::default()
    };
    let e = Ppo::new(
        ObsLayout::TEACHER,
        12,
        &PolicyConfig::default(),
        cfg,
        Device::Cpu,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("ppo.gamma") && e.contains("(0, 1]"), "{e}");
}

#[test]
fn the_update_benchmark_reports_consistent_figures() {
    let r = tacl_learn::bench::ppo_update(8, 4, 1, 1).unwrap();
    assert_eq!(r.batch, 32);
    assert!(r.seconds > 0.0 && r.samples_per_s > 0.0);
    let flops = r.samples_per_s * r.flops_per_sample / 1e9;
    assert!((flops - r.gflops).abs() < 1e-9 * flops.max(1.0));
    assert!(tacl_learn::bench::matmul_peak_gflops(64, 1) > 0.0);
}
