//! A run folder keeps its own copy of its initial policy and names its files
//! relative to itself, so that a clone at another path (the whole tree
//! moved) loads and resumes its runs; a copy of its configuration into a
//! folder at another depth is rewritten for its place.

use std::path::Path;

use tacl_train::{TrainConfig, TrainOptions, train};

mod common;

fn run(cfg: Option<&TrainConfig>, out: &Path, resume: bool) -> u64 {
    let opts = TrainOptions {
        resume,
        ..Default::default()
    };
    train(cfg, out, &opts).unwrap().iterations
}

#[test]
fn a_run_tree_moved_elsewhere_loads_and_resumes_with_its_initial_policy() {
    tacl_learn::tch::set_num_threads(1);
    let root = tempfile::tempdir().unwrap();
    let repo = root.path().join("repo");
    let mut cfg = common::tiny_config();
    cfg.runner.max_iterations = 2;
    let first = repo.join("policies/first");
    run(Some(&cfg), &first, false);

    // A second run from the first one's policy, named through `..`, in a
    // folder two levels deeper.
    let mut second = cfg.clone();
    second.runner.kind.init_policy =
        Some(repo.join("policies/first/../first/checkpoints/ckpt_00000002/policy.safetensors"));
    let b = repo.join("results/study/runs/b");
    run(Some(&second), &b, false);
    let text = std::fs::read_to_string(b.join("config.toml")).unwrap();
    assert!(
        text.contains("init_policy = \"initial-policy.safetensors\""),
        "{text}"
    );
    assert!(!text.contains(&root.path().display().to_string()), "{text}");
    let source = first.join("checkpoints/ckpt_00000002/policy.safetensors");
    assert_eq!(
        std::fs::read(b.join("initial-policy.safetensors")).unwrap(),
        std::fs::read(&source).unwrap()
    );

    // The tree moved (another clone's path): the run's configuration loads,
    // names the moved policy, and the run resumes, also when given the
    // configuration it was started with, its paths spelled another way.
    let moved = root.path().join("elsewhere/clone");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&repo, &moved).unwrap();
    let b = moved.join("results/study/runs/b");
    let loaded = TrainConfig::load(&b.join("config.toml")).unwrap();
    let want = b.join("initial-policy.safetensors");
    assert_eq!(loaded.runner.kind.init_policy.unwrap(), want);
    let mut longer = second.clone();
    longer.runner.max_iterations = 4;
    longer.runner.kind.init_policy =
        Some(moved.join(
            "results/study/../../policies/first/checkpoints/ckpt_00000002/policy.safetensors",
        ));
    assert_eq!(run(Some(&longer), &b, true), 4);
    // Without the policy it started from (a clone that lacks it) too.
    std::fs::remove_dir_all(moved.join("policies")).unwrap();
    assert!(TrainConfig::load(&b.join("config.toml")).is_ok());

    // Its configuration copied one level up is rewritten for that place.
    let copy = moved.join("results/b-copy");
    tacl_train::run_dir::copy_config(&b, &copy).unwrap();
    let c = TrainConfig::load(&copy.join("config.toml")).unwrap();
    assert_eq!(
        c.runner.kind.init_policy.unwrap(),
        copy.join("initial-policy.safetensors")
    );
    assert_eq!(
        std::fs::read(copy.join("initial-policy.safetensors")).unwrap(),
        std::fs::read(&want).unwrap()
    );
}
