//! Every configuration file the repository ships loads and validates with
//! the type that owns it, so a renamed or re-ranged field cannot leave a
//! study's file behind: the training profiles (configs/*.toml, the shared
//! CPU profile), the distillation's, and every experiment, expanded into its
//! runs (each run's configuration checked).

use std::path::{Path, PathBuf};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn tomls(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_config_loads() {
    let mut checked = 0;
    for p in tomls(&configs()) {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("distill") {
            tacl_student::config::DistillConfig::load(&p)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        } else {
            tacl_train::TrainConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
        checked += 1;
    }
    for p in tomls(&configs().join("experiments")) {
        if p.ends_with("cpu-profile.toml") {
            // The studies' shared base: a training configuration.
            tacl_train::TrainConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        } else {
            let cfg = tacl_experiment::ExperimentConfig::load(&p)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let runs = cfg
                .runs()
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert_eq!(
                runs.len(),
                cfg.arms().len() * cfg.seeds.len(),
                "{}",
                p.display()
            );
        }
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} files");
}
