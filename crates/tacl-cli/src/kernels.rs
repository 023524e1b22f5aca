//! Runs the program on the CPU kernels a configuration names
//! (`runner.cpu_kernels`, docs/learning.md): libtorch reads its variables
//! once, before its first operation, so the program starts itself again
//! with them.

use std::os::unix::process::CommandExt;

use tacl_learn::CpuKernels;

/// Starts this program again with the environment `kernels` needs, unless
/// it has it; returns only when it has. Call before the first tensor
/// operation and before MPI starts.
pub fn ensure(kernels: CpuKernels) -> anyhow::Result<()> {
    let missing = kernels.missing_env();
    if missing.is_empty() {
        return Ok(());
    }
    for (k, v) in &missing {
        if let Ok(old) = std::env::var(k) {
            eprintln!(
                "note: runner.cpu_kernels = \"{}\" sets {k}={v} (it was {old})",
                kernels.name()
            );
        }
    }
    let exe = std::env::current_exe()?;
    let err = std::process::Command::new(exe)
        .args(std::env::args_os().skip(1))
        .envs(missing.iter().copied())
        .exec();
    anyhow::bail!(
        "runner.cpu_kernels = \"{}\": could not start again with {}: {err}",
        kernels.name(),
        missing
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" ")
    )
}

/// [`ensure`] with the kernels the run in `dir` trained with: a training
/// run's own, a distillation's teacher's. A folder that is neither is left
/// to the command to refuse.
pub fn ensure_for_run(dir: &std::path::Path) -> anyhow::Result<()> {
    let teacher = dir
        .join(tacl_train::core::folder::RunLayout::TEACHER)
        .join(tacl_train::core::folder::RunLayout::TRAIN_CONFIG);
    let cfg = [
        dir.join(tacl_train::core::folder::RunLayout::TRAIN_CONFIG),
        teacher,
    ]
    .into_iter()
    .find(|p| p.is_file())
    .and_then(|p| tacl_train::TrainConfig::load(&p).ok());
    match cfg {
        Some(c) => ensure(c.runner.kind.cpu_kernels),
        None => Ok(()),
    }
}
