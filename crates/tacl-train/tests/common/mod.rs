//! The small run the runner's tests train.

use tacl_train::TrainConfig;

/// A run small enough for a test: 8 environments on one thread, small
/// networks, a flat 8 m map, three-waypoint trajectories.
pub fn tiny_config() -> TrainConfig {
    let text = r#"
        seed = 7
        [map]
        preset = "flat"
        flat_size_m = [8.0, 8.0]
        [runner]
        num_envs = 8
        num_threads = 1
        steps_per_env = 8
        max_iterations = 4
        save_interval = 2
        progress = false
        [tasks.sampler]
        num_waypoints = 3
        [env.episode]
        # Short episodes, so that some end within the run and the episode
        # statistics are logged.
        episode_length_s = 0.4
        [policy]
        actor_hidden = [32, 32]
        critic_hidden = [32, 32]
        scan_encoder = [16, 8]
        priv_encoder = [16, 8]
        estimator_hidden = [16]
        [ppo]
        mini_batches = 2
        learning_epochs = 2
        dagger_update_freq = 3
    "#;
    toml::from_str(text).unwrap()
}
