//! A run configured with a user's robot MJCF (the Go2 with a heavier base)
//! trains, resumes and evaluates with that robot: the run keeps its own copy,
//! so deleting the user's file changes nothing; the built-in Go2 trains
//! otherwise; evaluation reads the run's copy.

use std::path::Path;

use tacl_eval::{EvalOptions, Protocol, ProtocolConfig, evaluate};
use tacl_train::{TrainConfig, TrainOptions, train};

/// One training at a time: libtorch's seed and generator are the process's.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn tiny() -> TrainConfig {
    toml::from_str(
        r#"
        seed = 4
        [map]
        preset = "flat"
        flat_size_m = [8.0, 8.0]
        [runner]
        num_envs = 8
        num_threads = 1
        steps_per_env = 8
        max_iterations = 4
        save_interval = 2
        keep_checkpoints = 0
        progress = false
        [tasks.sampler]
        num_waypoints = 3
        [env.episode]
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
        "#,
    )
    .unwrap()
}

/// The logged lines without their timings.
fn logs(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("wall_s");
            o.remove("perf");
            v
        })
        .collect()
}

/// An evaluation's outcome without its timings.
fn outcome(dir: &Path) -> serde_json::Value {
    outcome_within(dir, None)
}

/// The same, with the protocol's trial time limit `episode_length_s`.
fn outcome_within(dir: &Path, episode_length_s: Option<f64>) -> serde_json::Value {
    let opts = EvalOptions {
        protocol: ProtocolConfig {
            random_trials: 8,
            episode_length_s,
            ..Default::default()
        },
        num_envs: 8,
        num_threads: 1,
        seed: 1,
        progress: false,
        action_delay_steps: None,
        stochastic: false,
    };
    let r = evaluate(dir, None, Protocol::RandomFeasible, &opts).unwrap();
    let mut v = serde_json::to_value(&r).unwrap();
    let o = v.as_object_mut().unwrap();
    o.retain(|k, _| !k.contains("wall") && !k.contains("seconds") && k != "run");
    v
}

#[test]
fn a_run_with_its_own_robot_trains_resumes_and_evaluates_with_it() {
    let _torch = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let heavy_xml = tacl_sim::robot::GO2_MJCF.replacen("mass=\"6.921\"", "mass=\"9.5\"", 1);
    assert_ne!(heavy_xml, tacl_sim::robot::GO2_MJCF);
    let user_file = root.path().join("my-go2.xml");
    std::fs::write(&user_file, &heavy_xml).unwrap();
    let mut heavy = tiny();
    heavy.robot.mjcf = Some(user_file.clone());

    let (full, split, go2) = (
        root.path().join("full"),
        root.path().join("split"),
        root.path().join("go2"),
    );
    train(Some(&heavy), &full, &TrainOptions::default()).unwrap();
    let half = TrainOptions {
        stop_after: 2,
        ..Default::default()
    };
    train(Some(&heavy), &split, &half).unwrap();
    // The run has its own copy, named relative to its configuration.
    assert_eq!(
        std::fs::read_to_string(split.join("robot.xml")).unwrap(),
        heavy_xml
    );
    let saved = std::fs::read_to_string(split.join("config.toml")).unwrap();
    assert!(saved.contains("mjcf = \"robot.xml\""), "{saved}");
    // Without the user's file, the run resumes with its own copy...
    std::fs::remove_file(&user_file).unwrap();
    let resume = TrainOptions {
        resume: true,
        ..Default::default()
    };
    train(None, &split, &resume).unwrap();
    assert_eq!(logs(&full), logs(&split), "the resumed run differs");
    // ... and the robot matters: the Go2 trains otherwise.
    train(Some(&tiny()), &go2, &TrainOptions::default()).unwrap();
    assert_ne!(logs(&full), logs(&go2));

    // Evaluation uses the run's robot: it runs with the run's copy, and a
    // copy that no longer compiles is named.
    assert_eq!(outcome(&full)["success"]["trials"], 8);
    // The training policy (sampled actions) repeats with its seed, is named
    // in the report, and acts otherwise than the deployed actor (over 20 s
    // trials, where the outcomes can differ).
    let stochastic = |seed: u64| {
        let opts = EvalOptions {
            protocol: ProtocolConfig {
                random_trials: 8,
                episode_length_s: Some(20.0),
                ..Default::default()
            },
            num_envs: 8,
            num_threads: 1,
            seed,
            progress: false,
            action_delay_steps: None,
            stochastic: true,
        };
        let r = evaluate(&full, None, Protocol::RandomFeasible, &opts).unwrap();
        let mut v = serde_json::to_value(&r).unwrap();
        let o = v.as_object_mut().unwrap();
        o.retain(|k, _| !k.contains("wall") && !k.contains("seconds") && k != "run");
        v
    };
    let sampled = stochastic(1);
    assert_eq!(sampled["stochastic"], true);
    assert!(outcome(&full).get("stochastic").is_none());
    assert_eq!(sampled, stochastic(1), "the same seed, the same trials");
    let mut without_flag = sampled.clone();
    without_flag.as_object_mut().unwrap().remove("stochastic");
    assert_ne!(
        without_flag,
        outcome_within(&full, Some(20.0)),
        "sampled actions changed nothing"
    );
    // The protocol's time limit replaces the run's episode length (0.4 s):
    // the same limit, the same outcome; 20 s, the segments run to their own
    // limits instead of the episode's end.
    assert_eq!(outcome_within(&full, Some(0.4)), outcome(&full));
    let long = outcome_within(&full, Some(20.0));
    assert_ne!(
        long["segment_ends"],
        outcome(&full)["segment_ends"],
        "{long}"
    );
    // random-feasible trajectories have the run's waypoint count (3), or
    // the protocol's where it sets one.
    let run = tacl_train::export::load_run(&full, None).unwrap();
    let terrain = tacl_train::terrain::load_terrain(&run.config).unwrap();
    for (set, want) in [(None, 3), (Some(5), 5)] {
        let mut opts = EvalOptions::default();
        opts.protocol.random_trials = 4;
        opts.protocol.random_waypoints = set;
        let (_, trials) =
            tacl_eval::eval::build_trials(Protocol::RandomFeasible, &run, &terrain, &opts).unwrap();
        assert!(
            trials.iter().all(|t| t.waypoints_m.len() == want),
            "{set:?}"
        );
    }
    let mut bad = EvalOptions::default();
    bad.protocol.random_waypoints = Some(1);
    let Err(e) = evaluate(&full, None, Protocol::RandomFeasible, &bad) else {
        panic!("one waypoint must be refused");
    };
    assert!(e.to_string().contains("random_waypoints"), "{e}");
    let mut bad = EvalOptions::default();
    bad.protocol.episode_length_s = Some(0.0);
    let Err(e) = evaluate(&full, None, Protocol::RandomFeasible, &bad) else {
        panic!("a zero time limit must be refused");
    };
    assert!(e.to_string().contains("episode_length_s"), "{e}");
    std::fs::write(full.join("robot.xml"), "<mujoco><worldbody>").unwrap();
    let opts = EvalOptions {
        num_envs: 8,
        num_threads: 1,
        ..Default::default()
    };
    let Err(e) = evaluate(&full, None, Protocol::RandomFeasible, &opts) else {
        panic!("a broken robot must be refused");
    };
    let e = e.to_string();
    assert!(e.contains("robot.xml"), "{e}");
}

#[test]
fn evaluation_takes_the_action_delay_each_checkpoint_trained_with() {
    let _torch = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let run = root.path().join("delayed");
    let mut cfg = tiny();
    // Iterations 0-2 without the delay, iteration 3 with one step.
    cfg.runner.kind.action_delay_from_iteration = 3;
    train(Some(&cfg), &run, &TrainOptions::default()).unwrap();
    let delays: Vec<u64> = logs(&run)
        .iter()
        .map(|l| l["train"]["action_delay_steps"].as_u64().unwrap())
        .collect();
    assert_eq!(delays, [0, 0, 0, 1]);
    let opts = |d: Option<usize>| EvalOptions {
        protocol: ProtocolConfig {
            random_trials: 8,
            ..Default::default()
        },
        num_envs: 8,
        num_threads: 1,
        seed: 1,
        progress: false,
        action_delay_steps: d,
        stochastic: false,
    };
    let at = |it: u64, d: Option<usize>| {
        let r = evaluate(&run, Some(it), Protocol::RandomFeasible, &opts(d)).unwrap();
        let mut v = serde_json::to_value(&r).unwrap();
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    // Checkpoint 2 last trained without the delay, checkpoint 4 with it.
    let (two, four) = (at(2, None), at(4, None));
    assert_eq!(two["action_delay_steps"], 0);
    assert_eq!(four["action_delay_steps"], 1);
    // The default is the explicit setting's trials exactly.
    assert_eq!(four, at(4, Some(1)));
    assert_eq!(two, at(2, Some(0)));
    assert_eq!(at(4, Some(0))["action_delay_steps"], 0);
}
