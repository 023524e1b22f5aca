//! `tacl export`: a run's actor as ONNX.

use std::path::PathBuf;

use anyhow::Result;

/// Arguments of `tacl export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// Run folder.
    #[arg(long)]
    pub run: PathBuf,
    /// Checkpoint (iterations done); default the newest.
    #[arg(long)]
    pub checkpoint: Option<u64>,
    /// Output ONNX file: input `obs` (batch x 753), output `actions` (batch x 12).
    /// For a distillation (`tacl distill`), the student's actor (inputs `obs`
    /// and `scan_latent`); its encoder goes beside it as `<stem>_encoder.onnx`.
    #[arg(long)]
    pub onnx: PathBuf,
}

/// Runs `tacl export`.
pub fn run(a: &ExportArgs) -> Result<()> {
    if tacl_train::core::folder::RunKind::is_distillation(&a.run) {
        let s = tacl_student::export::export_onnx(&a.run, a.checkpoint, &a.onnx)?;
        println!(
            "exported the student of {} (iteration {}): actor {}, encoder {}",
            a.run.display(),
            s.state.iteration,
            a.onnx.display(),
            tacl_student::export::encoder_path(&a.onnx).display()
        );
        return Ok(());
    }
    let r = tacl_train::export::export_onnx(&a.run, a.checkpoint, &a.onnx)?;
    println!(
        "exported the actor of {} (iteration {}) to {}",
        r.checkpoint.display(),
        r.iteration,
        a.onnx.display()
    );
    Ok(())
}
