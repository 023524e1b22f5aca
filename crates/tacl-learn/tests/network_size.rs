//! The networks' size is bounded as a whole, before anything is allocated:
//! the counts the checks use are the parameters the networks really have,
//! and a configuration whose every field is in range but whose networks
//! would not fit any machine is refused by name instead of aborting in
//! libtorch.

use tacl_learn::modules::{Estimator, MAX_NETWORK_PARAMETERS};
use tacl_learn::student::{DepthEncoder, StudentConfig, parameter_count};
use tacl_learn::tch::{Device, Kind, Tensor, nn};
use tacl_learn::{ActorCritic, ObsLayout, PolicyConfig, Ppo, PpoConfig};

const TEACHER: ObsLayout = ObsLayout {
    n_proprio: 53,
    n_scan: 132,
    n_priv_explicit: 9,
    n_priv_latent: 29,
    history_len: 10,
};

#[test]
fn the_counts_are_the_built_networks_parameters() {
    for cfg in [
        PolicyConfig::default(),
        PolicyConfig {
            actor_hidden: vec![64],
            critic_hidden: vec![32, 16, 8],
            scan_encoder: vec![7],
            priv_encoder: vec![5, 3],
            estimator_hidden: vec![],
            ..Default::default()
        },
        PolicyConfig {
            critic_history: false,
            ..Default::default()
        },
    ] {
        let vs = nn::VarStore::new(Device::Cpu);
        let _ac = ActorCritic::new(&vs.root(), TEACHER, 12, &cfg);
        assert_eq!(parameter_count(&vs) as u64, cfg.parameters(&TEACHER, 12));
        let vs = nn::VarStore::new(Device::Cpu);
        let _e = Estimator::new(&vs.root(), TEACHER, &cfg.estimator_hidden);
        assert_eq!(
            parameter_count(&vs) as u64,
            cfg.estimator_parameters(&TEACHER)
        );
    }
    for cfg in [
        StudentConfig::default(),
        StudentConfig {
            image_px: [40, 33],
            backbone_hidden: 17,
            latent: 9,
            combine_hidden: 11,
            gru_hidden: 13,
            ..Default::default()
        },
    ] {
        let vs = nn::VarStore::new(Device::Cpu);
        DepthEncoder::new(&vs.root(), cfg.clone(), 53).unwrap();
        assert_eq!(parameter_count(&vs) as u64, cfg.parameters(53));
    }
}

#[test]
fn a_critic_without_the_history_reads_only_what_precedes_it() {
    let n = TEACHER.num_obs() as i64;
    let before_history = n - (TEACHER.n_proprio * TEACHER.history_len) as i64;
    let obs = Tensor::randn([5, n], (Kind::Float, Device::Cpu));
    let other = obs.copy();
    let _ = other
        .narrow(1, before_history, n - before_history)
        .fill_(3.0);
    for (critic_history, same) in [(false, true), (true, false)] {
        let cfg = PolicyConfig {
            critic_history,
            ..Default::default()
        };
        assert_eq!(
            cfg.critic_inputs(&TEACHER) as i64,
            if critic_history { n } else { before_history }
        );
        let vs = nn::VarStore::new(Device::Cpu);
        let ac = ActorCritic::new(&vs.root(), TEACHER, 12, &cfg);
        let diff = f64::try_from((ac.value(&obs) - ac.value(&other)).abs().max()).unwrap();
        assert_eq!(
            diff == 0.0,
            same,
            "critic_history = {critic_history}: {diff}"
        );
    }
}

#[test]
fn networks_too_large_for_any_machine_are_refused_by_name() {
    // Every field in its documented range; 1.7 10^10 parameters in all.
    let student = StudentConfig {
        image_px: [512, 512],
        backbone_hidden: 4096,
        ..Default::default()
    };
    let vs = nn::VarStore::new(Device::Cpu);
    let e = DepthEncoder::new(&vs.root(), student.clone(), 53)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("student.(network sizes)") && e.contains(&MAX_NETWORK_PARAMETERS.to_string()),
        "{e}"
    );
    assert_eq!(parameter_count(&vs), 0, "nothing was allocated");
    // Just under the limit is accepted.
    assert!(StudentConfig::default().validate(53).is_ok());

    let teacher = PolicyConfig {
        actor_hidden: vec![4096; 8],
        critic_hidden: vec![4096; 8],
        ..Default::default()
    };
    let e = Ppo::new(TEACHER, 12, &teacher, PpoConfig::default(), Device::Cpu)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("policy.(network sizes)"), "{e}");
}
