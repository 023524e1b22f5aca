//! What the experiment tests share: the CPU profile's network shape and the
//! committed walking policy, tiny loop sizes.

use std::path::Path;

/// The committed flat-ground walking policy.
pub fn policy() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/policies/go2-flat-cpu.safetensors")
        .display()
        .to_string()
}

/// The CPU profile's network shape (the committed walking policy's), tiny
/// loop sizes, and small clips (rendering them is most of a tiny
/// experiment's time).
pub fn train_table(map: &str) -> String {
    format!(
        r#"
[clips]
width_px = 160
height_px = 120
fps = 5.0
[train.runner]
init_policy = "{policy}"
num_envs = 16
num_threads = 1
steps_per_env = 48
progress = false
[train.env.episode]
episode_length_s = 8.0
[train.policy]
actor_hidden = [256, 128, 64]
critic_hidden = [256, 128, 64]
[train.ppo]
estimator = false
mini_batches = 2
learning_epochs = 1
[train.curriculum]
update_every_iterations = 2
min_update_gap_iterations = 1
min_labels_per_class = 1
eval_fraction = 0.5
# Half the balanced labels held out: with the default tenth, a tiny run's
# few labels (how few depends on the machine's floating point) could leave
# no held-out accuracy to report.
holdout_fraction = 0.5
queue_size = 256
[train.curriculum.model]
epochs = 1
[train.curriculum.sampler]
chains = 16
iterations = 3
{map}
"#,
        policy = policy()
    )
}

/// A small map-a: 10 x 8 m, four obstacles.
pub const TINY_MAP_A: &str = r#"[train.map]
preset = "map-a"
[train.map.map_a]
length_m = 10.0
width_m = 8.0
obstacles = 4
bands = 2
margin_m = 1.0"#;
