//! File paths as a saved configuration writes them: relative to the folder
//! the file is saved in, so that a run or experiment folder committed inside
//! a repository names the same files from any clone of it (reading resolves
//! relative paths against the file's folder again).

use std::path::{Path, PathBuf};

use crate::config::TrainConfig;

/// `path` relative to the folder `dir`, both taken as they are on disk
/// (`..` and links resolved); `path` unchanged when either does not exist
/// (a file named but missing keeps its error on reading).
pub fn relative_to(path: &Path, dir: &Path) -> PathBuf {
    match (path.canonicalize(), dir.canonicalize()) {
        (Ok(p), Ok(d)) => pathdiff::diff_paths(&p, &d).unwrap_or(p),
        _ => path.to_path_buf(),
    }
}

impl TrainConfig {
    /// Every file path of the configuration, with its table and key in the
    /// TOML file: the one list of them (map folder, task file, initial
    /// policy, robot MJCF).
    pub fn paths_mut(&mut self) -> [(&'static str, &'static str, &mut Option<PathBuf>); 4] {
        [
            ("map", "dir", &mut self.map.dir),
            ("tasks", "file", &mut self.tasks.file),
            ("runner", "init_policy", &mut self.runner.kind.init_policy),
            ("robot", "mjcf", &mut self.robot.mjcf),
        ]
    }

    /// This configuration with `f` applied to its file paths.
    fn map_paths(&self, f: impl Fn(&Path) -> PathBuf) -> TrainConfig {
        let mut c = self.clone();
        for (_, _, p) in c.paths_mut() {
            if let Some(p) = p {
                *p = f(p);
            }
        }
        c
    }

    /// This configuration with its file paths relative to `dir`, the folder
    /// it is saved in.
    pub fn with_paths_relative_to(&self, dir: &Path) -> TrainConfig {
        self.map_paths(|p| relative_to(p, dir))
    }

    /// This configuration with its file paths as they are on disk (those that
    /// exist), for comparing two configurations by the files they name.
    pub fn with_canonical_paths(&self) -> TrainConfig {
        self.map_paths(|p| p.canonicalize().unwrap_or_else(|_| p.to_path_buf()))
    }
}

/// Applies `f` to the file paths [`TrainConfig::paths_mut`] names that a
/// raw training table holds (an experiment's `[train]` table, which a
/// variant's overrides are merged into before it is read as a whole).
pub fn map_table_paths(train: &mut toml::Table, f: impl Fn(&Path) -> PathBuf) {
    for (table, key, _) in TrainConfig::default().paths_mut() {
        if let Some(toml::Value::Table(t)) = train.get_mut(table)
            && let Some(toml::Value::String(p)) = t.get_mut(key)
        {
            *p = f(Path::new(p.as_str())).display().to_string();
        }
    }
}

/// Sets `runner.init_policy` of a raw training table to `policy` (what
/// `tacl demo` does to its embedded experiment, whose initial policy it
/// writes beside the report).
pub fn set_table_init_policy(train: &mut toml::Table, policy: &Path) {
    let runner = train
        .entry("runner")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(t) = runner {
        t.insert(
            "init_policy".into(),
            toml::Value::String(policy.display().to_string()),
        );
    }
}
