//! `tacl train` and `tacl export` end to end: a run killed while writing a
//! checkpoint keeps the previous one and resumes to the same weights as an
//! uninterrupted run; bad configurations, checkpoints of another shape and
//! corrupt checkpoints are refused with the file named, leaving the run
//! folder as it was.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const TINY: &str = r#"
seed = 5
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 8
num_threads = 1
steps_per_env = 8
max_iterations = 6
save_interval = 2
keep_checkpoints = 0
progress = false
[tasks.sampler]
num_waypoints = 3
[policy]
actor_hidden = [32, 32]
critic_hidden = [32, 32]
scan_encoder = [16, 8]
priv_encoder = [16, 8]
estimator_hidden = [16]
[ppo]
mini_batches = 2
learning_epochs = 2
"#;

fn tacl(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tacl"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("tacl runs")
}

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let key = p.strip_prefix(base).unwrap().display().to_string();
                out.insert(key, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

#[test]
fn a_run_killed_mid_checkpoint_keeps_the_previous_one_and_resumes_exactly() {
    let root = tempfile::tempdir().unwrap();
    let cfg = root.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let (full, killed) = (root.path().join("full"), root.path().join("killed"));
    let s = |p: &Path| p.to_str().unwrap().to_string();

    let o = tacl(&["train", "--config", &s(&cfg), "--out", &s(&full)], &[]);
    assert!(o.status.success(), "{}", text(&o));

    // Dies half-way through writing the checkpoint after iteration 4.
    let o = tacl(
        &["train", "--config", &s(&cfg), "--out", &s(&killed)],
        &[("TACL_ABORT_DURING_CHECKPOINT", "4")],
    );
    assert!(!o.status.success(), "the hook must kill the run");
    let ck = killed.join("checkpoints");
    assert!(ck.join("ckpt_00000002/state.json").is_file());
    assert!(
        ck.join(".partial-ckpt_00000004").is_dir(),
        "the kill left a partial folder"
    );
    assert!(!ck.join("ckpt_00000004").exists());
    // The previous checkpoint loads.
    let onnx = root.path().join("actor.onnx");
    let o = tacl(&["export", "--run", &s(&killed), "--onnx", &s(&onnx)], &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("iteration 2"), "{}", text(&o));
    assert!(std::fs::metadata(&onnx).unwrap().len() > 1000);

    // Resume: the run ends where the uninterrupted one did, bit for bit.
    let o = tacl(&["train", "--resume", "--out", &s(&killed)], &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("resuming"), "{}", text(&o));
    for it in ["ckpt_00000004", "ckpt_00000006"] {
        let a =
            std::fs::read(full.join("checkpoints").join(it).join("policy.safetensors")).unwrap();
        let b = std::fs::read(ck.join(it).join("policy.safetensors")).unwrap();
        assert!(a == b, "{it}: weights differ from the uninterrupted run");
    }
    let lines = std::fs::read_to_string(killed.join("metrics.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 6);
}

#[test]
fn a_run_killed_while_pruning_leaves_no_half_checkpoint_and_resumes_exactly() {
    let root = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let full_cfg = root.path().join("full.toml");
    std::fs::write(&full_cfg, TINY).unwrap();
    let keep1 = root.path().join("keep1.toml");
    std::fs::write(
        &keep1,
        TINY.replace("keep_checkpoints = 0", "keep_checkpoints = 1"),
    )
    .unwrap();
    let (full, killed) = (root.path().join("full"), root.path().join("killed"));
    let o = tacl(
        &["train", "--config", &s(&full_cfg), "--out", &s(&full)],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));

    // Dies while removing checkpoint 2, after checkpoint 4 was written.
    let o = tacl(
        &["train", "--config", &s(&keep1), "--out", &s(&killed)],
        &[("TACL_ABORT_DURING_PRUNE", "1")],
    );
    assert!(!o.status.success(), "the hook must kill the run");
    let ck = killed.join("checkpoints");
    assert!(ck.join("ckpt_00000004/state.json").is_file());
    assert!(ck.join(".deleting-ckpt_00000002").is_dir());
    assert!(!ck.join("ckpt_00000002").exists());
    // What an older version's pruning could leave: a checkpoint folder
    // without its state.
    std::fs::create_dir_all(ck.join("ckpt_00000001")).unwrap();
    std::fs::write(ck.join("ckpt_00000001/policy.safetensors"), b"x").unwrap();

    // A resume keeps the run's thread count.
    let o = tacl(
        &["train", "--resume", "--out", &s(&killed), "--threads", "2"],
        &[],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--threads"), "{}", text(&o));
    let o = tacl(&["train", "--resume", "--out", &s(&killed)], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let left: Vec<String> = std::fs::read_dir(&ck)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(left, ["ckpt_00000006"], "only the newest is kept");
    let a = std::fs::read(full.join("checkpoints/ckpt_00000006/policy.safetensors")).unwrap();
    let b = std::fs::read(ck.join("ckpt_00000006/policy.safetensors")).unwrap();
    assert!(a == b, "weights differ from the uninterrupted run");
}

#[test]
fn bad_configurations_and_checkpoints_are_refused_and_leave_the_run_as_it_was() {
    let root = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let write = |name: &str, body: &str| {
        let p = root.path().join(name);
        std::fs::write(&p, body).unwrap();
        p
    };

    // Unknown and out-of-range fields: named, exit 1, no run folder made.
    for (name, body, needles) in [
        (
            "unknown.toml",
            "[runner]\nnum_env = 4\n",
            vec!["unknown.toml", "num_env"],
        ),
        (
            "range.toml",
            "[runner]\nsteps_per_env = 0\n",
            vec!["runner.steps_per_env", "[1, 10000]"],
        ),
        (
            "lr.toml",
            "[ppo]\nlearning_rate = -1.0\n",
            vec!["learning_rate", "(0, 1]"],
        ),
    ] {
        let cfg = write(name, body);
        let out = root.path().join(format!("run-{name}"));
        let o = tacl(&["train", "--config", &s(&cfg), "--out", &s(&out)], &[]);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        for n in needles {
            assert!(text(&o).contains(n), "`{n}` not in: {}", text(&o));
        }
        assert!(
            !out.exists(),
            "a refused config must not create {}",
            out.display()
        );
    }
    // A thread count out of range from the command line, the same way.
    let cfg = write("tiny.toml", TINY);
    let out = root.path().join("run-threads");
    let args = ["train", "--config", &s(&cfg), "--out", &s(&out)];
    let o = tacl(&[&args[..], &["--threads", "0"]].concat(), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("runner.num_threads"), "{}", text(&o));
    assert!(!out.exists(), "--threads 0 created {}", out.display());

    // Two runs of different network shapes.
    let a_cfg = write("a.toml", TINY);
    let b_cfg = write(
        "b.toml",
        &TINY.replace("actor_hidden = [32, 32]", "actor_hidden = [24]"),
    );
    let (a, b) = (root.path().join("a"), root.path().join("b"));
    for (cfg, out) in [(&a_cfg, &a), (&b_cfg, &b)] {
        let o = tacl(
            &[
                "train",
                "--config",
                &s(cfg),
                "--out",
                &s(out),
                "--max-iterations",
                "2",
            ],
            &[],
        );
        assert!(o.status.success(), "{}", text(&o));
    }
    let b_ckpt = b.join("checkpoints/ckpt_00000002/policy.safetensors");
    std::fs::copy(
        a.join("checkpoints/ckpt_00000002/policy.safetensors"),
        &b_ckpt,
    )
    .unwrap();
    let before = snapshot(&b);
    let o = tacl(
        &[
            "train",
            "--resume",
            "--out",
            &s(&b),
            "--max-iterations",
            "4",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("policy.safetensors"), "{}", text(&o));
    assert_eq!(
        snapshot(&b),
        before,
        "a refused resume must leave the run as it was"
    );

    // A corrupt checkpoint.
    std::fs::write(&b_ckpt, b"\x00\x01 not safetensors").unwrap();
    let before = snapshot(&b);
    let o = tacl(&["train", "--resume", "--out", &s(&b)], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("policy.safetensors"), "{}", text(&o));
    let onnx = root.path().join("b.onnx");
    let o = tacl(&["export", "--run", &s(&b), "--onnx", &s(&onnx)], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("policy.safetensors"), "{}", text(&o));
    assert!(!onnx.exists());
    assert_eq!(snapshot(&b), before);

    // Export of a folder without a run, and of a missing checkpoint.
    let o = tacl(
        &["export", "--run", &s(root.path()), "--onnx", &s(&onnx)],
        &[],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("not a run folder"), "{}", text(&o));
    let o = tacl(
        &[
            "export",
            "--run",
            &s(&a),
            "--checkpoint",
            "3",
            "--onnx",
            &s(&onnx),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("no complete checkpoint after 3"),
        "{}",
        text(&o)
    );
}

#[test]
fn descriptors_are_written_as_pngs_and_bad_trajectory_files_are_refused() {
    let root = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let map = root.path().join("map");
    let o = tacl(
        &[
            "map",
            "--preset",
            "map-a",
            "--seed",
            "1",
            "--out",
            &s(&map),
            "--preview-px",
            "200",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let traj = root.path().join("t.json");
    std::fs::write(
        &traj,
        r#"{"trajectories": [{"id": 3, "waypoints_m": [[2.0, 2.0], [3.5, 2.0], [3.5, 3.5]]}]}"#,
    )
    .unwrap();
    let out = root.path().join("desc");
    let o = tacl(
        &[
            "descriptors",
            "--map",
            &s(&map),
            "--trajectories",
            &s(&traj),
            "--out",
            &s(&out),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("traj3_seg0.png").is_file() && out.join("traj3_seg1.png").is_file());
    assert!(
        text(&o).contains("traj 3 segment 1: relative yaw +90.0 deg"),
        "{}",
        text(&o)
    );
    for (body, needle) in [
        (
            r#"{"trajectories": [{"id": 1, "waypoints_m": [[2.0, 2.0]]}]}"#,
            "at least 2",
        ),
        (
            r#"{"trajectories": [{"id": 1, "waypoints_m": [[2.0, 2.0], [1e999, 2.0]]}]}"#,
            "t.json",
        ),
        (
            r#"{"trajectories": [{"id": 1, "waypoints_m": [[2.0, 2.0], [3.0, 2.0]]}, {"id": 1, "waypoints_m": [[2.0, 2.0], [2.0, 3.0]]}]}"#,
            "the same id 1",
        ),
        (
            r#"{"trajectories": [{"id": 1, "waypoints_m": [[2.0, 2.0], [300.0, 2.0]]}]}"#,
            "waypoint 1 (300, 2) m is off the map",
        ),
    ] {
        std::fs::write(&traj, body).unwrap();
        let o = tacl(
            &[
                "descriptors",
                "--map",
                &s(&map),
                "--trajectories",
                &s(&traj),
                "--out",
                &s(&out),
            ],
            &[],
        );
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        assert!(text(&o).contains(needle), "`{needle}` not in {}", text(&o));
    }
}

#[test]
fn resume_overrides_are_kept_like_start_overrides_and_every_stop_names_its_budget() {
    let root = tempfile::tempdir().unwrap();
    let cfg = root.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let run = root.path().join("run");
    let s = |p: &Path| p.to_str().unwrap().to_string();

    // A wall budget given at the start stops the run after one iteration.
    let o = tacl(
        &[
            "train",
            "--config",
            &s(&cfg),
            "--out",
            &s(&run),
            "--max-wall-s",
            "0.001",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("stopped by          runner.max_wall_s = 0.001"),
        "{}",
        text(&o)
    );
    // Lifted at a resume: the run goes on to its 6 iterations...
    let o = tacl(
        &["train", "--resume", "--out", &s(&run), "--max-wall-s", "0"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("iterations          6\n"), "{}", text(&o));
    assert!(
        text(&o).contains("stopped by          runner.max_iterations = 6"),
        "{}",
        text(&o)
    );
    let saved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(saved.contains("max_wall_s = 0.0\n"), "{saved}");
    // ...and stays lifted at the next one, which runs to its new limit.
    let o = tacl(
        &[
            "train",
            "--resume",
            "--out",
            &s(&run),
            "--max-iterations",
            "8",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("iterations          8\n"), "{}", text(&o));
    assert!(
        text(&o).contains("stopped by          runner.max_iterations = 8"),
        "{}",
        text(&o)
    );
    // A resume with nothing left to do says which budget is spent.
    let o = tacl(&["train", "--resume", "--out", &s(&run)], &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("runner.max_iterations = 8 before any iteration"),
        "{}",
        text(&o)
    );
}
