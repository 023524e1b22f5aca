//! `mpirun -np 2 tacl train` on one machine (oversubscribed): the ranks'
//! parameters stay bit-identical, the run matches a one-process run of the
//! same total environments within what different seed streams allow, a
//! resumed 2-rank run continues exactly, a TACL run updates its curriculum
//! with labels from both ranks, and a rank that dies ends the job. Built
//! with `--features mpi` only (`make test` runs it; it installs OpenMPI).
#![cfg(feature = "mpi")]

use std::path::Path;
use std::process::{Command, Output};

const TINY: &str = r#"
seed = 5
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 8
num_threads = 1
steps_per_env = 16
max_iterations = 4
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
learning_epochs = 2
"#;

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `tacl args` on `ranks` MPI ranks (1: without mpirun).
fn tacl(ranks: usize, args: &[&str], env: &[(&str, &str)]) -> Output {
    let bin = env!("CARGO_BIN_EXE_tacl");
    let mut c = if ranks == 1 {
        Command::new(bin)
    } else {
        // A deadlock fails the test instead of hanging it.
        let mut c = Command::new("timeout");
        c.args([
            "300",
            "mpirun",
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
        ])
        .arg(ranks.to_string())
        .arg(bin);
        c
    };
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output()
        .expect("mpirun runs (make test installs OpenMPI)")
}

/// The metrics lines without their timings.
fn metrics(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("perf");
            v.as_object_mut().unwrap().remove("wall_s");
            v
        })
        .collect()
}

fn field(v: &serde_json::Value, path: &[&str]) -> f64 {
    path.iter()
        .fold(v, |v, k| &v[*k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path:?} in {v}"))
}

#[test]
fn two_ranks_keep_identical_parameters_and_resume_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let c = cfg.to_str().unwrap();
    let (two, one) = (dir.path().join("two"), dir.path().join("one"));
    let weights = dir.path().join("weights");
    std::fs::create_dir_all(&weights).unwrap();
    let o = tacl(
        2,
        &["train", "--config", c, "--out", two.to_str().unwrap()],
        &[("TACL_RANK_WEIGHTS_DIR", weights.to_str().unwrap())],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("ranks               2"), "{}", text(&o));
    // After the last step both ranks hold the same bits.
    let w0 = std::fs::read(weights.join("rank-0.safetensors")).unwrap();
    let w1 = std::fs::read(weights.join("rank-1.safetensors")).unwrap();
    assert!(!w0.is_empty());
    assert!(w0 == w1, "the ranks' parameters differ");
    // Only rank 0 wrote the folder, and its policy is the ranks' one.
    let p = std::fs::read(two.join("checkpoints/ckpt_00000004/policy.safetensors")).unwrap();
    assert!(p == w0, "the checkpoint is not the ranks' parameters");
    let m2 = metrics(&two);
    assert_eq!(m2.len(), 4);

    // One process, the same 8 environments in all: the same step counts;
    // other seed streams on rank 1's environments, so the figures agree
    // only roughly.
    let o = tacl(
        1,
        &["train", "--config", c, "--out", one.to_str().unwrap()],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let m1 = metrics(&one);
    for (a, b) in m1.iter().zip(&m2) {
        assert_eq!(a["env_steps"], b["env_steps"]);
        let (ra, rb) = (
            field(a, &["train", "mean_step_reward"]),
            field(b, &["train", "mean_step_reward"]),
        );
        assert!(
            (ra - rb).abs() <= 0.5 * ra.abs().max(rb.abs()) + 1e-3,
            "step reward {ra} (one process) vs {rb} (two ranks)"
        );
    }
    assert!(m1 != m2, "two ranks drew what one process draws");

    // Two ranks again, stopped after 2 iterations and resumed: the same
    // metrics and weights as the uninterrupted run.
    let re = dir.path().join("resumed");
    let r = re.to_str().unwrap();
    let o = tacl(
        2,
        &["train", "--config", c, "--out", r, "--max-iterations", "2"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = tacl(
        2,
        &["train", "--resume", "--out", r, "--max-iterations", "4"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(metrics(&re), m2, "the resumed 2-rank run differs");
    let p2 = std::fs::read(re.join("checkpoints/ckpt_00000004/policy.safetensors")).unwrap();
    assert!(p2 == p, "the resumed weights differ");
}

#[test]
fn a_rank_that_dies_ends_the_job_and_bad_splits_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let c = cfg.to_str().unwrap();
    let run = dir.path().join("dies");
    let o = tacl(
        2,
        &["train", "--config", c, "--out", run.to_str().unwrap()],
        &[("TACL_ABORT_RANK", "1:3")],
    );
    assert!(!o.status.success(), "{}", text(&o));
    // Checkpoint 2 (before the death) is whole and resumable in one process.
    assert!(run.join("checkpoints/ckpt_00000002/state.json").is_file());
    // 8 environments do not split over 3 ranks.
    let bad = dir.path().join("bad");
    let o = tacl(
        3,
        &["train", "--config", c, "--out", bad.to_str().unwrap()],
        &[],
    );
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("runner.num_envs"), "{}", text(&o));
    assert!(!bad.exists(), "a failed start left {}", bad.display());
}

#[test]
fn a_two_rank_tacl_run_updates_on_labels_from_both_ranks() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tacl.toml");
    let policy = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/policies/go2-flat-cpu.safetensors");
    std::fs::write(
        &cfg,
        format!(
            r#"
seed = 2
[map]
preset = "map-a"
[map.map_a]
length_m = 10.0
width_m = 8.0
obstacles = 4
bands = 2
margin_m = 1.0
[tasks]
source = "tacl"
[runner]
init_policy = "{}"
num_envs = 16
num_threads = 1
steps_per_env = 48
max_iterations = 12
save_interval = 6
progress = false
[env.episode]
episode_length_s = 8.0
[policy]
actor_hidden = [256, 128, 64]
critic_hidden = [256, 128, 64]
[ppo]
estimator = false
mini_batches = 2
learning_epochs = 1
[curriculum]
update_every_iterations = 2
min_update_gap_iterations = 1
min_labels_per_class = 1
eval_fraction = 0.5
queue_size = 256
[curriculum.model]
epochs = 1
[curriculum.sampler]
chains = 16
iterations = 3
"#,
            policy.display()
        ),
    )
    .unwrap();
    let run = dir.path().join("tacl");
    let o = tacl(
        2,
        &[
            "train",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let m = metrics(&run);
    let updated: Vec<&serde_json::Value> =
        m.iter().filter(|l| !l["curriculum"].is_null()).collect();
    assert!(!updated.is_empty(), "no curriculum update: {m:?}");
    let from_others = field(updated[0], &["tasks", "labels_other_ranks"]);
    assert!(from_others > 0.0, "no label from rank 1: {:?}", updated[0]);
    assert!(run.join("curriculum/update_0001.json").is_file());
}

#[test]
fn a_two_rank_hcl_run_checkpoints_every_ranks_levels_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("hcl.toml");
    let hcl = TINY
        .replace(
            "[map]\npreset = \"flat\"\nflat_size_m = [8.0, 8.0]",
            "[map]\npreset = \"map-hcl\"\n[map.map_hcl]\nlevels = 2\ninstances = 1\nborder_m = 1.0\n[tasks]\nsource = \"hcl\"",
        )
        .replace("episode_length_s = 4.0", "episode_length_s = 0.5");
    std::fs::write(&cfg, hcl).unwrap();
    let c = cfg.to_str().unwrap();
    let (full, re) = (dir.path().join("full"), dir.path().join("re"));
    let o = tacl(
        2,
        &["train", "--config", c, "--out", full.to_str().unwrap()],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    // Both ranks' 4 environments' levels, in rank order.
    let levels: Vec<u32> = serde_json::from_slice(
        &std::fs::read(full.join("checkpoints/ckpt_00000004/tasks/hcl_levels.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(levels.len(), 8);
    let r = re.to_str().unwrap();
    let o = tacl(
        2,
        &["train", "--config", c, "--out", r, "--max-iterations", "2"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = tacl(
        2,
        &["train", "--resume", "--out", r, "--max-iterations", "4"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        metrics(&re),
        metrics(&full),
        "the resumed HCL-E run differs"
    );
    // One process of the same 8 environments takes every rank's levels.
    let one = tacl(
        1,
        &["train", "--resume", "--out", r, "--max-iterations", "6"],
        &[],
    );
    assert!(one.status.success(), "{}", text(&one));
}

#[test]
fn a_two_rank_experiment_trains_together_and_rank_0_evaluates_and_reports() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("exp.toml");
    std::fs::write(
        &cfg,
        r#"
title = "two ranks"
methods = ["randst"]
seeds = [1]
env_steps = 512
eval_every_iterations = 2
protocols = ["random-feasible"]
eval_envs = 4
videos = false
[protocol]
random_trials = 4
[train]
seed = 3
[train.map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[train.runner]
num_envs = 8
num_threads = 1
steps_per_env = 16
save_interval = 2
progress = false
[train.env.episode]
episode_length_s = 2.0
[train.policy]
actor_hidden = [32, 32]
critic_hidden = [32, 32]
scan_encoder = [16, 8]
priv_encoder = [16, 8]
estimator_hidden = [16]
[train.ppo]
mini_batches = 2
learning_epochs = 1
"#,
    )
    .unwrap();
    let out = dir.path().join("exp");
    let o = tacl(
        2,
        &[
            "experiment",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    // One report and one line of figures (rank 0's), the run trained to its
    // budget on both ranks' environments, each checkpoint evaluated once.
    assert_eq!(text(&o).matches("report: ").count(), 1, "{}", text(&o));
    assert!(out.join("report.md").is_file());
    let m = metrics(&out.join("runs/randst-seed1"));
    assert_eq!(m.last().unwrap()["env_steps"], 512);
    for it in [2, 4] {
        assert!(
            out.join(format!("evals/randst-seed1/random-feasible-{it:08}.json"))
                .is_file()
        );
    }
}
