//! PPO solves a small built-in control problem in seconds: a 2-D point mass
//! that must reach the origin. The test asserts the return rises past a
//! threshold, which a random or untrained policy does not reach.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_learn::tch::Device;
use tacl_learn::{ObsLayout, PolicyConfig, Ppo, PpoConfig, RolloutStorage};

const ENVS: usize = 64;
const STEPS: usize = 32;
const EPISODE: u32 = 60;
const DT: f32 = 0.1;

struct PointMass {
    pos: Vec<[f32; 2]>,
    vel: Vec<[f32; 2]>,
    t: Vec<u32>,
    rng: ChaCha8Rng,
}

impl PointMass {
    fn new(seed: u64) -> Self {
        let mut s = Self {
            pos: vec![[0.0; 2]; ENVS],
            vel: vec![[0.0; 2]; ENVS],
            t: vec![0; ENVS],
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        for i in 0..ENVS {
            s.reset(i);
        }
        s
    }

    fn reset(&mut self, i: usize) {
        self.pos[i] = [
            self.rng.random_range(-1.0..1.0),
            self.rng.random_range(-1.0..1.0),
        ];
        self.vel[i] = [0.0; 2];
        self.t[i] = 0;
    }

    fn obs(&self) -> Vec<f32> {
        (0..ENVS)
            .flat_map(|i| {
                [
                    self.pos[i][0],
                    self.pos[i][1],
                    self.vel[i][0],
                    self.vel[i][1],
                ]
            })
            .collect()
    }

    /// Reward 1 - distance per step; episodes of 60 steps end by time-out.
    fn step(&mut self, actions: &[f32], rewards: &mut [f32], dones: &mut [bool]) {
        for i in 0..ENVS {
            for k in 0..2 {
                let a = actions[i * 2 + k].clamp(-1.0, 1.0);
                self.vel[i][k] = 0.9 * self.vel[i][k] + a * DT * 2.0;
                self.pos[i][k] += self.vel[i][k] * DT;
            }
            rewards[i] = 1.0 - self.pos[i][0].hypot(self.pos[i][1]);
            self.t[i] += 1;
            dones[i] = self.t[i] >= EPISODE;
            if dones[i] {
                self.reset(i);
            }
        }
    }
}

#[test]
fn ppo_learns_to_reach_a_target_with_a_point_mass() {
    tacl_learn::tch::manual_seed(0);
    tacl_learn::tch::set_num_threads(1);
    let layout = ObsLayout {
        n_proprio: 4,
        n_scan: 0,
        n_priv_explicit: 0,
        n_priv_latent: 0,
        history_len: 0,
    };
    let policy = PolicyConfig {
        actor_hidden: vec![64, 64],
        critic_hidden: vec![64, 64],
        scan_encoder: vec![],
        priv_encoder: vec![],
        init_noise_std: 1.0,
        ..Default::default()
    };
    let cfg = PpoConfig {
        learning_rate: 1e-3,
        entropy_coef: 0.0,
        estimator: false,
        ..Default::default()
    };
    let mut ppo = Ppo::new(layout, 2, &policy, cfg.clone(), Device::Cpu).unwrap();
    let mut env = PointMass::new(1);
    let mut storage = RolloutStorage::new(STEPS, ENVS, 4, 2);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut rewards, mut dones) = (vec![0.0f32; ENVS], vec![false; ENVS]);
    let mut mean_rewards = vec![];
    for _ in 0..80 {
        storage.clear();
        let mut sum = 0.0;
        for _ in 0..STEPS {
            let obs = env.obs();
            let out = ppo.act(&obs, false);
            env.step(&out.actions, &mut rewards, &mut dones);
            sum += rewards.iter().sum::<f32>();
            ppo.record(&mut storage, &obs, &out, &rewards, &dones, &dones);
        }
        ppo.finish_rollout(&mut storage, &env.obs());
        ppo.update(&storage, &mut rng);
        mean_rewards.push(sum / (STEPS * ENVS) as f32);
    }
    let first: f32 = mean_rewards[..5].iter().sum::<f32>() / 5.0;
    let last: f32 = mean_rewards[75..].iter().sum::<f32>() / 5.0;
    eprintln!("mean reward per step: first {first:.3}, last {last:.3}");
    // Standing still from a uniform start scores about 1 - 0.77 = 0.23; the
    // untrained policy, with unit action noise, flings the mass away (about
    // -2.6 here). Reaching and holding the origin within ~1.5 s scores above 0.6.
    assert!(first < 0.45, "untrained policy already scores {first}");
    assert!(
        last > 0.6,
        "return did not rise: first {first}, last {last}"
    );
}
