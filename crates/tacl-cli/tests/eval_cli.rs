//! `tacl eval` end to end on a tiny flat run, and its bad input: an unknown
//! protocol, a run without checkpoints, a protocol whose map the run lacks;
//! `tacl render` of one of its trials to an MP4.

use std::process::Command;

const TINY: &str = r#"
seed = 3
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 8
num_threads = 1
steps_per_env = 8
max_iterations = 2
save_interval = 2
progress = false
[env.episode]
episode_length_s = 4.0
[policy]
actor_hidden = [32, 32]
critic_hidden = [32, 32]
scan_encoder = [16, 8]
priv_encoder = [16, 8]
estimator_hidden = [16]
[ppo]
mini_batches = 2
learning_epochs = 1
"#;

fn tacl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs")
}

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn eval_runs_protocols_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let run = dir.path().join("run");
    let run_s = run.to_str().unwrap();

    // A run folder without a checkpoint.
    std::fs::create_dir_all(&run).unwrap();
    std::fs::copy(&cfg, run.join("config.toml")).unwrap();
    let o = tacl(&["eval", "--run", run_s, "--protocol", "approach"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("no complete checkpoint"), "{}", text(&o));
    std::fs::remove_dir_all(&run).unwrap();

    let o = tacl(&["train", "--config", cfg.to_str().unwrap(), "--out", run_s]);
    assert!(o.status.success(), "{}", text(&o));

    let o = tacl(&["eval", "--run", run_s, "--protocol", "stairs"]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(t.contains("stairs") && t.contains("map-a-climb"), "{t}");

    for (p, needs) in [("map-a-climb", "map-a"), ("hcl-max", "map-hcl")] {
        let o = tacl(&["eval", "--run", run_s, "--protocol", p]);
        assert!(!o.status.success());
        let t = text(&o);
        assert!(
            t.contains(p) && t.contains(needs) && t.contains("flat"),
            "{t}"
        );
    }

    // A protocol file with an out-of-range field.
    let pc = dir.path().join("protocol.toml");
    std::fs::write(&pc, "random_trials = 0\n").unwrap();
    let o = tacl(&[
        "eval",
        "--run",
        run_s,
        "--protocol",
        "random-feasible",
        "--protocol-config",
        pc.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("random_trials"), "{}", text(&o));

    // random-feasible on the run's own map, seeded: twice the same result.
    std::fs::write(&pc, "random_trials = 6\n").unwrap();
    let json = dir.path().join("rf.json");
    let args = [
        "eval",
        "--run",
        run_s,
        "--protocol",
        "random-feasible",
        "--protocol-config",
        pc.to_str().unwrap(),
        "--envs",
        "4",
        "--threads",
        "1",
        "--json",
        json.to_str().unwrap(),
    ];
    let o = tacl(&args);
    assert!(o.status.success(), "{}", text(&o));
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(a["success"]["trials"], 6);
    assert_eq!(a["iteration"], 2);
    assert!(tacl(&args).status.success());
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(a["success"], b["success"]);
    assert_eq!(a["mean_completion"], b["mean_completion"]);
    // The training policy instead of the deployed actor, named as such.
    let mut sampled = args.to_vec();
    sampled.push("--stochastic");
    let o = tacl(&sampled);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("training policy"), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(s["stochastic"], true);

    // Thread counts out of [1, 256], and a protocol file's TOML error with
    // its line and column.
    for t in ["0", "257", "100000"] {
        let mut bad = args;
        bad[10] = t;
        let o = tacl(&bad);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        assert!(
            text(&o).contains("--threads") && text(&o).contains("[1, 256]"),
            "{}",
            text(&o)
        );
    }
    std::fs::write(&pc, "random_trials = 6\nrandom_trials_x = 1\n").unwrap();
    let o = tacl(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("line 2, column 1"), "{}", text(&o));
}

#[test]
fn render_writes_an_mp4_of_one_trial_and_refuses_a_trial_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(
        &cfg,
        TINY.replace("episode_length_s = 4.0", "episode_length_s = 1.0"),
    )
    .unwrap();
    let run = dir.path().join("run");
    let (c, r) = (cfg.to_str().unwrap(), run.to_str().unwrap());
    let o = tacl(&["train", "--config", c, "--out", r]);
    assert!(o.status.success(), "{}", text(&o));
    let mp4 = dir.path().join("v/trial.mp4");
    let m = mp4.to_str().unwrap();
    let args = [
        "render", "--run", r, "--out", m, "--width", "96", "--height", "64",
    ];
    let o = tacl(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("frames/s"), "{}", text(&o));
    let bytes = std::fs::read(&mp4).unwrap();
    assert_eq!(&bytes[4..8], b"ftyp", "not an MP4");
    let mut bad = args.to_vec();
    bad.extend(["--trial", "100000"]);
    let o = tacl(&bad);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("--trial 100000 is outside"),
        "{}",
        text(&o)
    );
    // `tacl eval --video` keeps the first trials as videos.
    let pc = dir.path().join("pc.toml");
    std::fs::write(&pc, "random_trials = 2\n").unwrap();
    let vids = dir.path().join("vids");
    let o = tacl(&[
        "eval",
        "--run",
        r,
        "--protocol",
        "random-feasible",
        "--protocol-config",
        pc.to_str().unwrap(),
        "--envs",
        "2",
        "--threads",
        "1",
        "--video",
        vids.to_str().unwrap(),
        "--videos",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(vids.join("trial-0.mp4").is_file());
    assert!(!vids.join("trial-1.mp4").exists());
    // A trajectory of a file in place of a protocol's trial, with a still.
    let traj = dir.path().join("t.json");
    std::fs::write(
        &traj,
        r#"{"trajectories": [{"waypoints_m": [[1, 1], [2.5, 1.5]]}, {"waypoints_m": [[2, 2], [3, 3]]}]}"#,
    )
    .unwrap();
    let png = dir.path().join("v/still.png");
    let mut with_file = args.to_vec();
    with_file.extend([
        "--trajectory",
        traj.to_str().unwrap(),
        "--still",
        png.to_str().unwrap(),
        "--still-at-s",
        "0.5",
    ]);
    let o = tacl(&with_file);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("trajectory 0 of"), "{}", text(&o));
    assert_eq!(image::open(&png).unwrap().width(), 96);
    let off = dir.path().join("off.json");
    std::fs::write(
        &off,
        r#"{"trajectories": [{"waypoints_m": [[1, 1], [30, 1]]}]}"#,
    )
    .unwrap();
    let mut off_map = args.to_vec();
    off_map.extend(["--trajectory", off.to_str().unwrap()]);
    let o = tacl(&off_map);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("--trajectory")
            && text(&o).contains("off.json")
            && text(&o).contains("off the map"),
        "{}",
        text(&o)
    );
    let mut bad_still = with_file.clone();
    bad_still[with_file.len() - 1] = "NaN";
    let o = tacl(&bad_still);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--still-at-s"), "{}", text(&o));
    // `tacl view` needs a display, and says so without one.
    let view = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_tacl"))
            .args(["view", "--run", r])
            .args(extra)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap()
    };
    let o = view(&[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("no display"), "{}", text(&o));
    let o = view(&["--speed", "0"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--speed"), "{}", text(&o));
    let mut bad = args.to_vec();
    bad[6] = "4000";
    let o = tacl(&bad);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--width/--height"), "{}", text(&o));
}

/// A study 3a policy: 9 766 iterations, the last 1 766 with a one-step
/// action delay (`runner.action_delay_from_iteration = 8000`).
const STUDY_3A_RUN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../docs/results/study-3a-map-hcl/in-progress/runs/tacl-seed1"
);

#[test]
fn eval_uses_the_action_delay_the_checkpoint_trained_with_unless_told() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    std::fs::write(
        p("one-trial.toml"),
        "approach_heights_m = [0.1]\napproach_directions = 1\napproach_trials = 1\n\
         episode_length_s = 1.0\n",
    )
    .unwrap();
    let eval = |extra: &[&str], json: &str| {
        let mut args = vec![
            "eval",
            "--run",
            STUDY_3A_RUN,
            "--protocol",
            "approach",
            "--protocol-config",
        ];
        let (cfg, out) = (p("one-trial.toml"), p(json));
        args.extend([
            cfg.as_str(),
            "--envs",
            "1",
            "--threads",
            "1",
            "--json",
            out.as_str(),
        ]);
        args.extend(extra);
        let o = tacl(&args);
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p(json)).unwrap()).unwrap();
        (text(&o), v)
    };
    let (t, v) = eval(&[], "default.json");
    assert_eq!(v["iteration"], 9766);
    assert_eq!(v["action_delay_steps"], 1, "{t}");
    assert!(t.contains("action delay 1 steps"), "{t}");
    let (t, v) = eval(&["--action-delay", "0"], "none.json");
    assert_eq!(v["action_delay_steps"], 0, "{t}");
    let o = tacl(&[
        "eval",
        "--run",
        STUDY_3A_RUN,
        "--protocol",
        "approach",
        "--action-delay",
        "9",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--action-delay") && text(&o).contains("[0, 7]"));
}
