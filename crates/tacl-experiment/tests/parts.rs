//! Parts of an experiment in separate calls: one method's runs alone (no
//! report), a snapshot carried to another folder, the rest trained there and
//! the report written; evaluations alone (`--eval-only`) rewrite what is
//! missing, byte for byte; the report alone (`--report-only`) is the same
//! report.

use tacl_experiment::{ExperimentConfig, RunOptions};
use tacl_train::Method;

mod common;
use common::{TINY_MAP_A, train_table};

#[test]
fn one_method_then_a_snapshot_then_the_rest_and_evaluations_alone() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"
methods = ["tacl", "randst"]
seeds = [1]
env_steps = 2304
eval_every_iterations = 2
checkpoint_every_iterations = 1
protocols = ["map-a-climb"]
eval_envs = 16
[protocol]
climb_trials_per_platform = 1
{}"#,
        train_table(TINY_MAP_A)
    );
    let cfg = ExperimentConfig::parse(&text, dir.path()).unwrap();
    let out = dir.path().join("exp");
    let randst_only = RunOptions {
        methods: Some(vec![Method::Randst]),
        ..Default::default()
    };
    assert!(
        tacl_experiment::run_with(&cfg, &out, &randst_only)
            .unwrap()
            .is_none()
    );
    assert!(
        out.join("runs/randst-seed1/checkpoints/ckpt_00000003")
            .is_dir()
    );
    assert!(
        out.join("evals/randst-seed1/map-a-climb-00000003.json")
            .is_file()
    );
    // Saved every iteration, evaluated at multiples of 2 and at the end.
    assert!(
        out.join("runs/randst-seed1/checkpoints/ckpt_00000001")
            .is_dir()
    );
    assert!(
        !out.join("evals/randst-seed1/map-a-climb-00000001.json")
            .exists()
    );
    let run_cfg = std::fs::read_to_string(out.join("runs/randst-seed1/config.toml")).unwrap();
    assert!(run_cfg.contains("save_interval = 1"), "{run_cfg}");
    assert!(!out.join("runs/tacl-seed1").exists());
    assert!(!out.join("report.md").exists());
    assert!(tacl_experiment::all_evaluated(&cfg, &out, &randst_only).unwrap());
    assert!(!tacl_experiment::all_evaluated(&cfg, &out, &RunOptions::default()).unwrap());
    // A filter outside the experiment is refused by name.
    let bad = RunOptions {
        seeds: Some(vec![7]),
        ..Default::default()
    };
    let e = tacl_experiment::run_with(&cfg, &out, &bad).unwrap_err();
    assert!(e.to_string().contains("--seeds"), "{e}");
    let bad = RunOptions {
        eval_threads: Some(2000),
        ..Default::default()
    };
    let e = tacl_experiment::run_with(&cfg, &out, &bad).unwrap_err();
    assert!(
        e.to_string().contains("--eval-threads") && e.to_string().contains("[1, 256]"),
        "{e}"
    );

    // The snapshot keeps the newest checkpoint, its evaluations and the
    // configuration; not the TensorBoard files, not the evaluated checkpoint,
    // not one between evaluations.
    let snap = dir.path().join("snap");
    let kept = tacl_experiment::snapshot::snapshot(&cfg, &out, &snap).unwrap();
    assert_eq!(kept.len(), 1);
    assert_eq!(kept[0].checkpoints, vec![3]);
    assert!(snap.join("experiment.toml").is_file());
    assert!(snap.join("runs/randst-seed1/config.toml").is_file());
    assert!(!snap.join("runs/randst-seed1/tb").exists());
    for old in ["ckpt_00000001", "ckpt_00000002"] {
        assert!(
            !snap
                .join("runs/randst-seed1/checkpoints")
                .join(old)
                .exists()
        );
    }
    assert!(
        snap.join("evals/randst-seed1/map-a-climb-00000002.json")
            .is_file()
    );

    // From the snapshot: RandST is trained, TACL is trained now, the report
    // covers both.
    let s = tacl_experiment::run(&cfg, &snap, false).unwrap();
    assert_eq!(s.methods.len(), 2);
    assert!(snap.join("report.md").is_file());

    // Evaluations alone: a missing file comes back with the same bytes.
    let f = snap.join("evals/tacl-seed1/map-a-climb-00000002.json");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::remove_file(&f).unwrap();
    let eval_only = RunOptions {
        eval_only: true,
        ..Default::default()
    };
    assert!(
        tacl_experiment::run_with(&cfg, &snap, &eval_only)
            .unwrap()
            .is_none()
    );
    let again = std::fs::read(&f).unwrap();
    let strip = |b: &[u8]| {
        let mut v: serde_json::Value = serde_json::from_slice(b).unwrap();
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    assert_eq!(strip(&again), strip(&bytes));

    // The report alone, from the folder as it is: the same report.
    let report = std::fs::read_to_string(snap.join("report.md")).unwrap();
    std::fs::remove_file(snap.join("report.md")).unwrap();
    let report_only = RunOptions {
        report_only: true,
        ..Default::default()
    };
    assert!(
        tacl_experiment::run_with(&cfg, &snap, &report_only)
            .unwrap()
            .is_some()
    );
    assert_eq!(
        std::fs::read_to_string(snap.join("report.md")).unwrap(),
        report
    );
    // Not from a folder without the runs' files, and not for some runs.
    std::fs::remove_file(snap.join("runs/tacl-seed1/metrics.jsonl")).unwrap();
    let e = tacl_experiment::run_with(&cfg, &snap, &report_only).unwrap_err();
    assert!(
        e.to_string().contains("--report-only") && e.to_string().contains("metrics.jsonl"),
        "{e}"
    );
    let some = RunOptions {
        report_only: true,
        seeds: Some(vec![1]),
        ..Default::default()
    };
    let e = tacl_experiment::run_with(&cfg, &snap, &some).unwrap_err();
    assert!(e.to_string().contains("--seeds"), "{e}");
}
