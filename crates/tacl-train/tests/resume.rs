//! Resumption from any checkpoint: a run stopped off the save interval (by
//! an iteration limit or by its wall-time budget) resumes to the
//! uninterrupted run's logs and weights; a corrupt newest checkpoint is
//! named and the one before it used; non-finite weights are refused by
//! tensor; a start that fails leaves no folder behind.

use std::path::Path;

use tacl_learn::tch::{Kind, Tensor};
use tacl_train::{TrainConfig, TrainOptions, train};

mod common;

/// The runner tests' small run (a checkpoint every 2 iterations), for 6
/// iterations, every checkpoint kept.
fn tiny() -> TrainConfig {
    let mut c = common::tiny_config();
    c.seed = 11;
    c.runner.max_iterations = 6;
    c.runner.keep_checkpoints = 0;
    c
}

/// libtorch's generator is global to the process: runs take turns.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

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

fn weights(dir: &Path, it: u64) -> Vec<u8> {
    std::fs::read(dir.join(format!("checkpoints/ckpt_{it:08}/policy.safetensors"))).unwrap()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        match e.file_type().unwrap().is_dir() {
            true => copy_dir(&e.path(), &dest),
            false => drop(std::fs::copy(e.path(), dest).unwrap()),
        }
    }
}

fn run(cfg: Option<&TrainConfig>, out: &Path, resume: bool) -> tacl_train::Result<u64> {
    let opts = TrainOptions {
        resume,
        ..Default::default()
    };
    train(cfg, out, &opts).map(|s| s.iterations)
}

#[test]
fn a_run_stopped_off_the_save_interval_resumes_exactly() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let cfg = tiny();
    let full = root.path().join("full");
    assert_eq!(run(Some(&cfg), &full, false).unwrap(), 6);

    // Stopped by an iteration limit at 3 (the save interval is 2): the
    // stop writes a checkpoint at 3, for evaluation; the resume continues.
    let by_it = root.path().join("by-iterations");
    let mut short = cfg.clone();
    short.runner.max_iterations = 3;
    assert_eq!(run(Some(&short), &by_it, false).unwrap(), 3);
    assert!(by_it.join("checkpoints/ckpt_00000003/state.json").is_file());
    assert_eq!(run(Some(&cfg), &by_it, true).unwrap(), 6);

    // Stopped by the wall-time budget after the first iteration.
    let by_wall = root.path().join("by-wall-time");
    let mut brief = cfg.clone();
    brief.runner.max_wall_s = 1e-9;
    assert_eq!(run(Some(&brief), &by_wall, false).unwrap(), 1);
    assert_eq!(run(Some(&cfg), &by_wall, true).unwrap(), 6);

    // Committed as results keep a run: the log compressed, only the
    // newest checkpoint (a resume point) with its optimiser state.
    let committed = root.path().join("committed");
    let mut four = cfg.clone();
    four.runner.max_iterations = 4;
    assert_eq!(run(Some(&four), &committed, false).unwrap(), 4);
    let layout = tacl_train::core::folder::RunLayout::new(&committed);
    layout.compress_metrics_into(&committed).unwrap();
    std::fs::remove_file(layout.metrics()).unwrap();
    std::fs::remove_dir_all(committed.join("checkpoints/ckpt_00000002")).unwrap();
    assert_eq!(
        layout.read_metrics().unwrap().lines().count(),
        4,
        "the compressed log reads back"
    );
    assert_eq!(run(Some(&cfg), &committed, true).unwrap(), 6);
    assert!(
        !layout.metrics_gz().exists(),
        "the resume unpacked the log and goes on in metrics.jsonl"
    );

    let want = logs(&full);
    assert_eq!(want.len(), 6);
    for dir in [&by_it, &by_wall, &committed] {
        let got = logs(dir);
        assert_eq!(got.len(), 6, "{}: one line per iteration", dir.display());
        for (i, (a, b)) in want.iter().zip(&got).enumerate() {
            assert_eq!(a, b, "{}: iteration {} differs", dir.display(), i + 1);
        }
        assert!(weights(&full, 6) == weights(dir, 6), "{}", dir.display());
    }
}

#[test]
fn a_corrupt_newest_checkpoint_is_named_and_the_one_before_it_is_used() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let cfg = tiny();
    let full = root.path().join("full");
    run(Some(&cfg), &full, false).unwrap();
    let b = root.path().join("b");
    let mut four = cfg.clone();
    four.runner.max_iterations = 4;
    run(Some(&four), &b, false).unwrap();
    let bad = b.join("checkpoints/ckpt_00000004/policy.safetensors");
    std::fs::write(&bad, b"not a safetensors file").unwrap();

    // Evaluation and export take the newest checkpoint that loads...
    let loaded = tacl_train::export::load_run(&b, None).unwrap();
    assert_eq!(loaded.iteration, 2);
    // ... and the corrupt one, asked for by number, is refused naming the
    // file and the other checkpoints.
    let e = tacl_train::export::load_run(&b, Some(4))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("ckpt_00000004") && e.contains("[2]"), "{e}");

    // The resume goes on from 2 and ends as the uninterrupted run.
    assert_eq!(run(Some(&cfg), &b, true).unwrap(), 6);
    assert!(weights(&full, 6) == weights(&b, 6));
    assert_eq!(logs(&full), logs(&b));
}

#[test]
fn non_finite_weights_are_refused_by_tensor_and_a_failed_start_leaves_nothing() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let mut cfg = tiny();
    cfg.runner.max_iterations = 2;
    let a = root.path().join("a");
    run(Some(&cfg), &a, false).unwrap();

    // A NaN in one tensor of the checkpoint's policy.
    let p = a.join("checkpoints/ckpt_00000002/policy.safetensors");
    let mut tensors = Tensor::read_safetensors(&p).unwrap();
    tensors.sort_by(|x, y| x.0.cmp(&y.0));
    let name = tensors[0].0.clone();
    let t = &tensors[0].1;
    let poisoned = t.ones_like().to_kind(Kind::Float) * f64::NAN;
    tensors[0].1 = poisoned.to_kind(t.kind());
    let nan_file = root.path().join("nan.safetensors");
    Tensor::write_safetensors(&tensors, &nan_file).unwrap();
    std::fs::copy(&nan_file, &p).unwrap();
    let e = tacl_train::export::load_run(&a, Some(2))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains(&name) && e.contains("NaN"), "{e}");

    // As the initial policy of a new run: refused, and the new run's
    // folder is gone again (a corrected rerun is not refused).
    let b = root.path().join("b");
    let mut with_init = cfg.clone();
    with_init.runner.kind.init_policy = Some(nan_file.clone());
    let e = run(Some(&with_init), &b, false).err().unwrap().to_string();
    assert!(e.contains(&name), "{e}");
    // Named as the file configured, not as the run folder's copy that the
    // failed start removes.
    assert!(
        e.contains(&nan_file.display().to_string()) && !e.contains("initial-policy"),
        "{e}"
    );
    assert!(!b.exists(), "a failed start left {}", b.display());

    // A folder that existed keeps what it held, and only that.
    std::fs::create_dir_all(&b).unwrap();
    std::fs::write(b.join("notes.txt"), "mine").unwrap();
    let mut no_cuda = cfg.clone();
    no_cuda.runner.device = "cuda:7".into();
    assert!(run(Some(&no_cuda), &b, false).is_err());
    let left: Vec<_> = std::fs::read_dir(&b)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["notes.txt"]);
    assert_eq!(run(Some(&cfg), &b, false).unwrap(), 2);
}

#[test]
fn saving_changes_nothing_and_checkpoints_keep_the_environments() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let mut every = tiny();
    every.runner.save_interval = 1;
    every.runner.save_initial = true;
    let mut never = tiny();
    never.runner.save_interval = 1000;
    let (a, b) = (root.path().join("every"), root.path().join("never"));
    assert_eq!(run(Some(&every), &a, false).unwrap(), 6);
    assert_eq!(run(Some(&never), &b, false).unwrap(), 6);
    let (la, lb) = (logs(&a), logs(&b));
    assert_eq!(la.len(), 6);
    for (i, (x, y)) in la.iter().zip(&lb).enumerate() {
        assert_eq!(
            x,
            y,
            "iteration {} differs with a checkpoint at every one",
            i + 1
        );
    }
    assert!(weights(&a, 6) == weights(&b, 6), "the final weights differ");
    for it in 0..=6 {
        let env = a.join(format!("checkpoints/ckpt_{it:08}/env/rank-0.json.gz"));
        assert!(env.is_file(), "{} is missing", env.display());
    }
    // The initial checkpoint is a resume point like any other: resumed from
    // it, the run repeats itself.
    let c = root.path().join("from-initial");
    copy_dir(&a, &c);
    for it in 1..=6 {
        std::fs::remove_dir_all(c.join(format!("checkpoints/ckpt_{it:08}"))).unwrap();
    }
    assert_eq!(run(None, &c, true).unwrap(), 6);
    assert_eq!(logs(&c), la, "resumed from iteration 0");
    assert!(weights(&c, 6) == weights(&a, 6), "resumed from iteration 0");

    // A run begun before checkpoints kept the environments (no env/ in
    // them) goes on restarting them at every save interval, as it began.
    let old = root.path().join("old");
    let mut three = tiny();
    three.runner.max_iterations = 2;
    assert_eq!(run(Some(&three), &old, false).unwrap(), 2);
    std::fs::remove_dir_all(old.join("checkpoints/ckpt_00000002/env")).unwrap();
    assert_eq!(run(Some(&tiny()), &old, true).unwrap(), 6);
    assert!(!old.join("checkpoints/ckpt_00000004/env").exists());
    let lo = logs(&old);
    assert_eq!(lo[..2], logs(&b)[..2]);
    assert_ne!(
        lo[2],
        logs(&b)[2],
        "the restart at the resume changed the rollout"
    );
}
