//! The safetensors side of PPO: the optimiser state a checkpoint keeps, and
//! the weights of a network, each tensor checked for shape and finiteness
//! before anything is copied.

use std::collections::HashMap;
use std::path::Path;

use tch::{Tensor, nn};

use super::Ppo;
use crate::error::{LearnError, Result};

impl Ppo {
    /// Writes the optimiser state (moments, learning rate, counter) to
    /// `path` as safetensors; the weights go through [`Self::vs`].
    pub fn save_optimizer(&self, path: &Path) -> Result<()> {
        let mut t = self.opt.state("main");
        if let Some(o) = &self.est_opt {
            t.extend(o.state("estimator"));
        }
        if let Some(o) = &self.hist_opt {
            t.extend(o.state("history"));
        }
        t.push((
            "learning_rate".into(),
            Tensor::from_slice(&[self.learning_rate]),
        ));
        t.push(("counter".into(), Tensor::from_slice(&[self.counter as i64])));
        Tensor::write_safetensors(&t, path).map_err(|e| LearnError::Torch(e.to_string()))
    }

    /// Restores what [`Self::save_optimizer`] wrote.
    pub fn load_optimizer(&mut self, path: &Path) -> Result<()> {
        let bad = |reason: String| LearnError::Checkpoint {
            path: path.display().to_string(),
            reason,
        };
        let tensors = read_checked(path)?;
        self.opt.load_state("main", &tensors).map_err(bad)?;
        if let Some(o) = &mut self.est_opt {
            o.load_state("estimator", &tensors).map_err(bad)?;
        }
        if let Some(o) = &mut self.hist_opt {
            o.load_state("history", &tensors).map_err(bad)?;
        }
        let get = |k: &str| {
            tensors
                .get(k)
                .ok_or_else(|| bad(format!("`{k}` is missing")))
        };
        self.learning_rate = get("learning_rate")?.double_value(&[0]);
        self.counter = get("counter")?.int64_value(&[0]) as u64;
        Ok(())
    }

    /// Loads weights from a safetensors file, naming the file and the
    /// mismatch when the network has another shape.
    pub fn load_weights(&mut self, path: &Path) -> Result<()> {
        load_weights(&self.vs, path)
    }
}

/// Loads every variable of `vs` from the safetensors file `path` (extra
/// tensors in the file are ignored), naming the file and the tensor that is
/// missing, of another shape or not finite. Everything is checked before
/// anything is copied: a file that is refused leaves the weights as they were.
pub fn load_weights(vs: &nn::VarStore, path: &Path) -> Result<()> {
    let bad = |reason: String| LearnError::Checkpoint {
        path: path.display().to_string(),
        reason,
    };
    let file = read_tensors(path).map_err(bad)?;
    let vars = vs.variables();
    let mut names: Vec<&String> = vars.keys().collect();
    names.sort();
    for name in &names {
        let want = vars[*name].size();
        let t = file
            .get(*name)
            .ok_or_else(|| bad(format!("tensor `{name}` is missing")))?;
        if t.size() != want {
            return Err(bad(format!(
                "tensor `{name}` has shape {:?}, the configured network needs {want:?} \
                 (a policy of another `[policy]` configuration?)",
                t.size()
            )));
        }
        check_finite(name, t).map_err(bad)?;
    }
    tch::no_grad(|| {
        for name in names {
            let mut v = vars[name].shallow_clone();
            v.copy_(&file[name]);
        }
    });
    Ok(())
}

/// The tensors of the safetensors file `path`, each checked finite; errors
/// name the file and the tensor.
pub fn read_checked(path: &Path) -> Result<HashMap<String, Tensor>> {
    let bad = |reason: String| LearnError::Checkpoint {
        path: path.display().to_string(),
        reason,
    };
    let tensors = read_tensors(path).map_err(bad)?;
    let mut names: Vec<&String> = tensors.keys().collect();
    names.sort();
    for name in names {
        check_finite(name, &tensors[name]).map_err(bad)?;
    }
    Ok(tensors)
}

/// The tensors of a safetensors file by name, with a reason in plain words
/// when the file is missing, unreadable or not a safetensors file.
fn read_tensors(path: &Path) -> std::result::Result<HashMap<String, Tensor>, String> {
    std::fs::File::open(path).map_err(|e| format!("cannot read it: {e}"))?;
    let t = Tensor::read_safetensors(path).map_err(|e| {
        let msg = crate::error::plain_torch(&e.to_string());
        // tch repeats the path; keep what follows it.
        let what = msg.rsplit(": ").next().unwrap_or(&msg).to_string();
        format!("not a readable safetensors file ({what})")
    })?;
    Ok(t.into_iter().collect())
}

/// Refuses a tensor holding NaN or infinite values, by name.
fn check_finite(name: &str, t: &Tensor) -> std::result::Result<(), String> {
    if !t.is_floating_point() {
        return Ok(());
    }
    let finite = t.isfinite();
    let n_bad = finite.numel() as i64 - finite.sum(tch::Kind::Int64).int64_value(&[]);
    if n_bad > 0 {
        return Err(format!(
            "tensor `{name}` holds {n_bad} NaN or infinite value(s) of {}",
            t.numel()
        ));
    }
    Ok(())
}
