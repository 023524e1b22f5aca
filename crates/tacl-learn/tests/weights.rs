//! Actor-critic weights round-trip through safetensors; a file of another
//! network shape is refused.

use tacl_learn::tch::Device;
use tacl_learn::{PolicyConfig, Ppo, PpoConfig};

mod common;
use common::TEACHER;

#[test]
fn teacher_weights_round_trip_through_safetensors() {
    tacl_learn::tch::manual_seed(3);
    let layout = TEACHER;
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
    let e = Ppo::new(TEACHER, 12, &PolicyConfig::default(), cfg, Device::Cpu)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("ppo.gamma") && e.contains("(0, 1]"), "{e}");
}

#[test]
fn the_update_benchmark_reports_consistent_figures() {
    let r = tacl_learn::bench::ppo_update(TEACHER, 8, 4, 1, 1, 1, Device::Cpu).unwrap();
    assert_eq!(r.batch, 32);
    assert!(r.seconds > 0.0 && r.samples_per_s > 0.0);
    let flops = r.samples_per_s * r.flops_per_sample / 1e9;
    assert!((flops - r.gflops).abs() < 1e-9 * flops.max(1.0));
    assert!(tacl_learn::bench::matmul_peak_gflops(64, 1) > 0.0);
}

/// A teacher-sized rollout of `envs` x `steps` synthetic transitions.
fn synthetic_rollout(
    ppo: &Ppo,
    envs: usize,
    steps: usize,
    seed: u64,
) -> tacl_learn::RolloutStorage {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n_obs = TEACHER.num_obs();
    let mut st = tacl_learn::RolloutStorage::new(steps, envs, n_obs, 12);
    for _ in 0..steps {
        let obs: Vec<f32> = (0..envs * n_obs)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let out = ppo.act(&obs, false);
        let rewards: Vec<f32> = (0..envs).map(|_| rng.random_range(-1.0..1.0)).collect();
        ppo.record(
            &mut st,
            &obs,
            &out,
            &rewards,
            &vec![false; envs],
            &vec![false; envs],
        );
    }
    let last: Vec<f32> = (0..envs * n_obs)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    ppo.finish_rollout(&mut st, &last);
    st
}

fn weights(p: &Ppo) -> Vec<(String, Vec<f32>)> {
    let mut v: Vec<_> =
        p.vs.variables()
            .into_iter()
            .map(|(n, t)| (n, Vec::<f32>::try_from(&t.flatten(0, -1)).unwrap()))
            .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn optimiser_state_round_trip_reproduces_the_next_update() {
    use rand::SeedableRng;
    tacl_learn::tch::manual_seed(11);
    let new = || {
        Ppo::new(
            TEACHER,
            12,
            &PolicyConfig::default(),
            PpoConfig::default(),
            Device::Cpu,
        )
        .unwrap()
    };
    let mut a = new();
    let st = synthetic_rollout(&a, 16, 4, 1);
    a.update(&st, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1));
    a.update_dagger(&st, &mut rand_chacha::ChaCha8Rng::seed_from_u64(2));
    let dir = tempfile::tempdir().unwrap();
    a.vs.save(dir.path().join("w.safetensors")).unwrap();
    a.save_optimizer(&dir.path().join("o.safetensors")).unwrap();

    let mut b = new();
    b.load_weights(&dir.path().join("w.safetensors")).unwrap();
    b.load_optimizer(&dir.path().join("o.safetensors")).unwrap();
    assert_eq!(weights(&a), weights(&b));
    assert_eq!((a.learning_rate, a.counter), (b.learning_rate, b.counter));
    let sa = a.update(&st, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
    let sb = b.update(&st, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
    assert_eq!(sa, sb);
    assert_eq!(
        weights(&a),
        weights(&b),
        "the next update must be identical"
    );

    // Without the moments the next update differs: the state matters.
    let mut c = new();
    c.load_weights(&dir.path().join("w.safetensors")).unwrap();
    c.learning_rate = b.learning_rate;
    c.update(&st, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
    assert_ne!(weights(&a), weights(&c));

    // A corrupt optimiser file is refused with its name.
    let bad = dir.path().join("bad.safetensors");
    std::fs::write(&bad, b"not a safetensors file").unwrap();
    let e = c.load_optimizer(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.safetensors"), "{e}");
}

#[test]
fn dagger_pulls_the_history_latent_to_the_privileged_one_and_the_estimator_learns() {
    use rand::SeedableRng;
    tacl_learn::tch::manual_seed(5);
    let mut p = Ppo::new(
        TEACHER,
        12,
        &PolicyConfig::default(),
        PpoConfig::default(),
        Device::Cpu,
    )
    .unwrap();
    assert!(p.is_dagger_iteration(0) && !p.is_dagger_iteration(1) && p.is_dagger_iteration(20));
    let st = synthetic_rollout(&p, 32, 4, 7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let first = p.update_dagger(&st, &mut rng).unwrap();
    let mut last = first;
    for _ in 0..10 {
        last = p.update_dagger(&st, &mut rng).unwrap();
    }
    assert!(last < 0.8 * first, "latent distance {first} -> {last}");
    let e0 = p.update(&st, &mut rng).estimator_loss;
    let mut e1 = e0;
    for _ in 0..10 {
        e1 = p.update(&st, &mut rng).estimator_loss;
    }
    assert!(e1 < e0, "estimator MSE {e0} -> {e1}");
    // The schedule: 0 before `start`, the full weight after `start + span`.
    assert_eq!(p.priv_reg_coef(), 0.0);
    p.counter = 5000;
    assert!((p.priv_reg_coef() - 0.1).abs() < 1e-12);
    p.counter = 3500;
    assert!((p.priv_reg_coef() - 0.05).abs() < 1e-12);
}
