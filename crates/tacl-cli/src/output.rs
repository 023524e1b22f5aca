//! Output folders that appear whole or not at all: files are written into a
//! staging folder beside the target and moved in only when every one succeeded.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// A staging folder for the files of one command.
pub struct Staging {
    tmp: tempfile::TempDir,
    target: PathBuf,
}

impl Staging {
    /// Starts staging files for `target` (created on commit if absent).
    pub fn new(target: &Path) -> Result<Self> {
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("{}: cannot create folder", parent.display()))?;
        let tmp = tempfile::Builder::new()
            .prefix(".tacl-staging-")
            .tempdir_in(&parent)
            .with_context(|| format!("{}: cannot create a staging folder", parent.display()))?;
        Ok(Self {
            tmp,
            target: target.to_path_buf(),
        })
    }

    /// Where to write file `name` now.
    pub fn path(&self, name: &str) -> PathBuf {
        self.tmp.path().join(name)
    }

    /// Moves every staged file into the target folder. A target that does not
    /// exist yet is replaced by the staging folder in one rename.
    pub fn commit(self) -> Result<PathBuf> {
        let target = self.target.clone();
        if !target.exists() {
            let staged = self.tmp.keep();
            // Staging folders are created private; the result is an ordinary folder.
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(&staged, std::fs::Permissions::from_mode(0o755))?;
            }
            std::fs::rename(&staged, &target)
                .with_context(|| format!("{}: cannot move output into place", target.display()))?;
            return Ok(target);
        }
        if !target.is_dir() {
            anyhow::bail!("{}: exists and is not a folder", target.display());
        }
        for entry in std::fs::read_dir(self.tmp.path())? {
            let entry = entry?;
            let dst = target.join(entry.file_name());
            std::fs::rename(entry.path(), &dst)
                .with_context(|| format!("{}: cannot move into place", dst.display()))?;
        }
        Ok(target)
    }
}
