//! `tacl bench learn` end to end: every seed trains to the budget in its
//! own folder (a second call reads them, training nothing), the milestones
//! of every learner reach the JSON, a reference's curves are read, and bad
//! input is refused by name.

use std::process::Command;

fn tacl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs")
}

/// A tiny flat-ground run with short episodes, so that completions are
/// logged within a few iterations; its wall budget (a microsecond) must not
/// stop a seed short of the equal steps.
const TINY: &str = "seed = 3\n[map]\npreset = \"flat\"\nflat_size_m = [6.0, 6.0]\n\
    [runner]\nnum_envs = 4\nsteps_per_env = 8\nnum_threads = 1\nsave_interval = 2\nprogress = false\n\
    max_wall_s = 0.000001\n\
    [env.episode]\nepisode_length_s = 0.4\n[tasks.sampler]\nnum_waypoints = 3\n\
    [policy]\nactor_hidden = [32, 32]\ncritic_hidden = [32, 32]\n";

#[test]
fn bench_learn_trains_every_seed_once_and_reports_each_milestone() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(&cfg, TINY).unwrap();
    // A reference learner whose seed 1 reaches 40 % at 64 steps, seed 2 never.
    let refs = dir.path().join("ref");
    for (s, lines) in [
        (
            1,
            "{\"env_steps\": 32, \"waypoint_completion\": 0.25}\n{\"env_steps\": 64, \"waypoint_completion\": 0.5, \"return\": 1}\n",
        ),
        (2, "{\"env_steps\": 32, \"waypoint_completion\": 0.1}\n"),
    ] {
        std::fs::create_dir_all(refs.join(format!("seed-{s}"))).unwrap();
        std::fs::write(refs.join(format!("seed-{s}/curve.jsonl")), lines).unwrap();
    }
    let out = dir.path().join("runs");
    let json = dir.path().join("learn.json");
    let fig = dir.path().join("learn.png");
    let args = [
        "bench",
        "learn",
        "--config",
        cfg.to_str().unwrap(),
        "--seeds",
        "1,2",
        "--env-steps",
        "160",
        "--out",
        out.to_str().unwrap(),
        "--reference",
        &format!("other={}", refs.display()),
        "--json",
        json.to_str().unwrap(),
        "--figure",
        fig.to_str().unwrap(),
    ];
    let o = tacl(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for learner in ["tacl", "other"] {
        for m in ["20", "40", "60"] {
            assert_eq!(v[learner][m].as_array().unwrap().len(), 2, "{learner} {m}");
        }
    }
    assert_eq!(v["other"]["20"], serde_json::json!([32, null]));
    assert_eq!(v["other"]["40"], serde_json::json!([64, null]));
    assert!(std::fs::metadata(&fig).unwrap().len() > 1000);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("median"), "{stdout}");
    // Each seed trained to the budget (160 steps: 5 iterations of 32).
    for s in [1, 2] {
        let log = std::fs::read_to_string(out.join(format!("seed-{s}/metrics.jsonl"))).unwrap();
        assert_eq!(log.lines().count(), 5, "seed {s}");
    }
    // Again: the runs are read, not trained again, and the figures repeat.
    let first = std::fs::read(&json).unwrap();
    let o = tacl(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&json).unwrap(), first);
    let log = std::fs::read_to_string(out.join("seed-1/metrics.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 5);
    // tacl runs as a reference (another configuration's folder): the same
    // milestones as when they were this learner.
    let runs = format!("runs={}", out.display());
    let o = tacl(&[&args[..], &["--reference", &runs]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["runs"], v["tacl"]);
}

#[test]
fn bench_learn_refuses_bad_input_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = dir.path().join("runs");
    let (c, o) = (cfg.to_str().unwrap(), out.to_str().unwrap());
    let e = tacl(&[
        "bench",
        "learn",
        "--config",
        c,
        "--env-steps",
        "0",
        "--out",
        o,
    ]);
    assert_eq!(e.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&e.stderr).contains("--env-steps 0"));
    let e = tacl(&[
        "bench",
        "learn",
        "--config",
        c,
        "--env-steps",
        "32",
        "--seeds",
        "1",
        "--out",
        o,
        "--reference",
        "nolabel",
    ]);
    assert_eq!(e.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&e.stderr).contains("LABEL=DIR"));
    let e = tacl(&[
        "bench",
        "learn",
        "--config",
        c,
        "--env-steps",
        "32",
        "--seeds",
        "1",
        "--out",
        o,
        "--reference",
        &format!("x={}", dir.path().join("none").display()),
    ]);
    assert_eq!(e.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&e.stderr).contains("curve.jsonl"));
}
