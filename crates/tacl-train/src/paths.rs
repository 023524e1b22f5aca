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
    /// This configuration with `f` applied to its file paths (map folder,
    /// task file, initial policy, robot MJCF).
    fn map_paths(&self, f: impl Fn(&Path) -> PathBuf) -> TrainConfig {
        let mut c = self.clone();
        for p in [
            &mut c.map.dir,
            &mut c.tasks.file,
            &mut c.runner.init_policy,
            &mut c.robot.mjcf,
        ]
        .into_iter()
        .flatten()
        {
            *p = f(p);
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
