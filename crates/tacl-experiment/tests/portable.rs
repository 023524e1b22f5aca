//! An experiment folder inside a repository names its files relative to
//! itself: `experiment.toml` read back from a moved tree (another clone's
//! path) names the moved base configuration and initial policy, and so does
//! a snapshot's, which is written for its own place.

use tacl_experiment::ExperimentConfig;

#[test]
fn experiment_files_read_back_from_a_moved_tree() {
    let root = tempfile::tempdir().unwrap();
    let repo = root.path().join("repo");
    let configs = repo.join("configs/experiments");
    std::fs::create_dir_all(&configs).unwrap();
    std::fs::create_dir_all(repo.join("assets")).unwrap();
    // `runs()` only checks that the initial policy is a file.
    std::fs::write(repo.join("assets/init.safetensors"), b"weights").unwrap();
    std::fs::write(configs.join("base.toml"), "[runner]\nnum_envs = 8\n").unwrap();
    let text = r#"
methods = ["randst"]
seeds = [1]
env_steps = 1000
base_config = "base.toml"
[train.runner]
init_policy = "../../assets/init.safetensors"
[train.map]
preset = "flat"
"#;
    std::fs::write(configs.join("e.toml"), text).unwrap();
    let cfg = ExperimentConfig::load(&configs.join("e.toml")).unwrap();
    let write = |dir: &std::path::Path| {
        std::fs::create_dir_all(dir).unwrap();
        let t = toml::to_string(&cfg.with_paths_relative_to(dir)).unwrap();
        std::fs::write(dir.join("experiment.toml"), &t).unwrap();
        t
    };
    let out = repo.join("docs/results/study");
    let t = write(&out);
    assert!(
        t.contains("base_config = \"../../../configs/experiments/base.toml\""),
        "{t}"
    );
    assert!(!t.contains(&root.path().display().to_string()), "{t}");
    assert!(
        t.contains("init_policy = \"../../../assets/init.safetensors\""),
        "{t}"
    );
    let snap = repo.join("out/study");
    write(&snap);

    let moved = root.path().join("elsewhere/clone");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&repo, &moved).unwrap();
    let want = moved
        .join("assets/init.safetensors")
        .canonicalize()
        .unwrap();
    for dir in ["docs/results/study", "out/study"] {
        let back = ExperimentConfig::load(&moved.join(dir).join("experiment.toml")).unwrap();
        let runs = back.runs().unwrap();
        let init = runs[0].config.runner.kind.init_policy.clone().unwrap();
        assert_eq!(init.canonicalize().unwrap(), want, "{dir}");
        assert_eq!(runs[0].config.runner.num_envs, 8);
    }
}
