//! The runner: a resumed run reproduces the uninterrupted one; logs and
//! checkpoints are written; bad configurations are named.

use std::path::Path;

use tacl_train::{TrainConfig, TrainOptions, train};

mod common;
use common::tiny_config;

/// libtorch's generator is global to the process: runs in one test binary
/// take turns.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn metrics(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The fields of a metrics record that must match between runs (not the
/// timings).
fn comparable(v: &serde_json::Value) -> serde_json::Value {
    let mut v = v.clone();
    let o = v.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("perf");
    v
}

#[test]
fn a_resumed_run_reproduces_the_uninterrupted_run() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let cfg = tiny_config();
    let root = tempfile::tempdir().unwrap();
    let (a, b) = (root.path().join("a"), root.path().join("b"));
    let full = train(Some(&cfg), &a, &TrainOptions::default()).unwrap();
    assert_eq!(full.iterations, 4);
    assert_eq!(full.env_steps, 4 * 8 * 8);

    // Stop after 2 iterations (the checkpoint at 2), then resume.
    let opts = TrainOptions {
        resume: false,
        stop_after: 2,
        ..Default::default()
    };
    let half = train(Some(&cfg), &b, &opts).unwrap();
    assert_eq!(half.iterations, 2);
    let resumed = train(
        None,
        &b,
        &TrainOptions {
            resume: true,
            stop_after: 0,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(resumed.iterations, 4);

    let (ma, mb) = (metrics(&a), metrics(&b));
    assert_eq!(ma.len(), 4);
    assert_eq!(mb.len(), 4, "the resumed run's log reads as one run");
    for (x, y) in ma.iter().zip(&mb) {
        assert_eq!(comparable(x), comparable(y));
    }
    // The same weights at the end.
    let wa = std::fs::read(a.join("checkpoints/ckpt_00000004/policy.safetensors")).unwrap();
    let wb = std::fs::read(b.join("checkpoints/ckpt_00000004/policy.safetensors")).unwrap();
    assert!(wa == wb, "final weights differ");

    // A different seed gives a different run (the comparison can fail).
    let mut other = cfg.clone();
    other.seed = 8;
    let c = root.path().join("c");
    train(Some(&other), &c, &TrainOptions::default()).unwrap();
    assert_ne!(comparable(&metrics(&c)[3]), comparable(&ma[3]));

    // Logs: every iteration has the losses, the learning rate and every
    // reward term's name; the TensorBoard file holds TFRecord frames.
    let last = &ma[3];
    for k in ["loss", "policy", "perf", "train", "episode", "reward"] {
        assert!(last.get(k).is_some(), "metrics lack `{k}`: {last}");
    }
    assert!(last["policy"]["learning_rate"].as_f64().unwrap() > 0.0);
    let tb: Vec<_> = std::fs::read_dir(a.join("tb")).unwrap().collect();
    assert_eq!(tb.len(), 1);
    let bytes = std::fs::read(tb[0].as_ref().unwrap().path()).unwrap();
    let mut at = 0;
    let mut records = 0;
    while at + 12 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        at += 12 + len + 4;
        records += 1;
    }
    assert_eq!(at, bytes.len(), "TFRecord framing");
    assert!(records > 4 * 15, "{records} records");
    let text = String::from_utf8_lossy(&bytes);
    for tag in [
        "policy/learning_rate",
        "loss/value",
        "perf/steps_per_s",
        "reward/tracking_goal_vel",
    ] {
        assert!(text.contains(tag), "no `{tag}` in the event file");
    }
    // The effective configuration is saved and reads back the same, with the
    // CPU kernels it ran on.
    let mut saved = TrainConfig::load(&a.join("config.toml")).unwrap();
    assert_eq!(saved.cpu, tacl_learn::CpuRecord::current());
    saved.cpu = cfg.cpu.clone();
    assert_eq!(saved, cfg);
}

#[test]
fn a_new_run_refuses_a_folder_that_holds_one_and_bad_fields_are_named() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let cfg = tiny_config();
    let root = tempfile::tempdir().unwrap();
    let a = root.path().join("a");
    let mut one = cfg.clone();
    one.runner.max_iterations = 1;
    train(Some(&one), &a, &TrainOptions::default()).unwrap();
    let e = train(Some(&one), &a, &TrainOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("already holds a run"), "{e}");

    let write = |name: &str, text: &str| {
        let p = root.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let p = write("unknown.toml", "[runner]\nnum_envz = 3\n");
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("unknown.toml") && e.contains("num_envz"), "{e}");
    let p = write("range.toml", "[runner]\nnum_envs = 0\n");
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("runner.num_envs") && e.contains("[1, 65536]"),
        "{e}"
    );
    let p = write("ppo.toml", "[ppo]\ngamma = 2.0\n");
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("gamma") && e.contains("(0, 1]"), "{e}");
    let p = write("env.toml", "[env.control]\nkp = 9000.0\n");
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("kp") && e.contains("(0, 500]"), "{e}");
    let p = write("method.toml", "[tasks]\nsource = \"magic\"\n");
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("tasks.source") && e.contains("randst"), "{e}");
}

#[test]
fn the_action_delay_schedule_counts_iterations_done() {
    let mut c = tacl_train::TrainConfig::default();
    c.runner.kind.action_delay_from_iteration = 8000;
    assert_eq!(c.action_delay_at(7999), 0);
    assert_eq!(c.action_delay_at(8000), 1);
    // A checkpoint after n iterations last trained with iteration n - 1's.
    assert_eq!(c.trained_action_delay(0), 0);
    assert_eq!(c.trained_action_delay(8000), 0);
    assert_eq!(c.trained_action_delay(8001), 1);
    assert_eq!(c.trained_action_delay(9766), 1);
    // A configured delay holds throughout, and at least one step after.
    c.env.control.action_delay_steps = 2;
    assert_eq!(c.trained_action_delay(0), 2);
    assert_eq!(c.action_delay_at(9000), 2);
    c.runner.kind.action_delay_from_iteration = 0;
    c.env.control.action_delay_steps = 0;
    assert_eq!(c.trained_action_delay(9766), 0);
}

#[test]
fn portable_kernels_are_refused_in_a_process_that_started_without_them() {
    if tacl_learn::CpuKernels::Portable.missing_env().is_empty() {
        eprintln!("this test process runs portable kernels already");
        return;
    }
    let mut cfg = tiny_config();
    cfg.runner.kind.cpu_kernels = tacl_learn::CpuKernels::Portable;
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("run");
    let e = train(Some(&cfg), &out, &TrainOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("runner.cpu_kernels") && e.contains("ATEN_CPU_CAPABILITY=default"),
        "{e}"
    );
    assert!(!out.exists(), "a refused start leaves nothing behind");
}

#[test]
fn a_new_run_records_the_kernels_it_runs() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let mut cfg = tiny_config();
    cfg.runner.max_iterations = 1;
    // A value given is the machine's business, not the user's.
    cfg.cpu.cpu_capability = "made up".into();
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("run");
    train(Some(&cfg), &out, &TrainOptions::default()).unwrap();
    let saved = tacl_train::TrainConfig::load(&out.join("config.toml")).unwrap();
    assert_eq!(saved.cpu, tacl_learn::CpuRecord::current());
    assert!(
        ["DEFAULT", "AVX2", "AVX512"].contains(&saved.cpu.cpu_capability.as_str()),
        "{:?}",
        saved.cpu
    );
    // A resume with the configuration given compares everything but it.
    let again = TrainOptions {
        resume: true,
        ..Default::default()
    };
    cfg.runner.max_iterations = 2;
    train(Some(&cfg), &out, &again).unwrap();
}
