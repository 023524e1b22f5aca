//! Run logs: `metrics.jsonl` (one JSON object per iteration; a resume
//! unpacks a committed run's `metrics.jsonl.gz` first) and TensorBoard
//! event files under `tb/`, with the same scalars. Records are
//! [`crate::metrics::MetricsRecord`]s in a training run.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use tensorboard_rs::summary_writer::SummaryWriter;

use crate::error::{Result, TrainError};

/// What the resume filter reads of a line: its iteration.
#[derive(serde::Deserialize)]
struct LineIteration {
    iteration: u64,
}

/// Writes both logs.
pub struct Logger {
    jsonl: fs::File,
    jsonl_path: PathBuf,
    tb: SummaryWriter,
}

impl Logger {
    /// Opens the logs of `run_dir`. On a resume from `iteration`, lines of
    /// `metrics.jsonl` past it (written after the checkpoint, before the kill)
    /// are dropped first, so the file reads as one uninterrupted run.
    pub fn open(run_dir: &Path, resume_from: Option<u64>) -> Result<Self> {
        let layout = crate::core::folder::RunLayout::new(run_dir);
        let jsonl_path = layout.metrics();
        if resume_from.is_some() && !jsonl_path.exists() && layout.metrics_gz().is_file() {
            // A committed run keeps its log compressed: unpack it to go on.
            let text = layout.read_metrics()?;
            tacl_terrain::io::write_bytes_atomic(&jsonl_path, text.as_bytes())?;
            fs::remove_file(layout.metrics_gz())
                .map_err(|e| TrainError::io(&layout.metrics_gz(), e))?;
        }
        if let Some(it) = resume_from
            && jsonl_path.exists()
        {
            let text =
                fs::read_to_string(&jsonl_path).map_err(|e| TrainError::io(&jsonl_path, e))?;
            let kept: Vec<&str> = text
                .lines()
                .filter(|l| {
                    serde_json::from_str::<LineIteration>(l).is_ok_and(|x| x.iteration <= it)
                })
                .collect();
            let tmp = run_dir.join(".metrics.jsonl.tmp");
            let mut body = kept.join("\n");
            if !body.is_empty() {
                body.push('\n');
            }
            fs::write(&tmp, body).map_err(|e| TrainError::io(&tmp, e))?;
            fs::rename(&tmp, &jsonl_path).map_err(|e| TrainError::io(&jsonl_path, e))?;
        }
        let jsonl = fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jsonl_path)
            .map_err(|e| TrainError::io(&jsonl_path, e))?;
        let tb = SummaryWriter::new(run_dir.join(crate::core::folder::RunLayout::TENSORBOARD));
        Ok(Self {
            jsonl,
            jsonl_path,
            tb,
        })
    }

    /// Logs one iteration (a [`MetricsRecord`], or another serialisable
    /// record: the distillation's); the record's numbers (nested names joined with
    /// `/`) also go to TensorBoard at step `iteration`. The line goes through
    /// a `serde_json::Value`, so its keys are sorted.
    pub fn log(&mut self, iteration: u64, record: &impl serde::Serialize) -> Result<()> {
        let record =
            serde_json::to_value(record).map_err(|e| TrainError::io(&self.jsonl_path, e))?;
        let line = record.to_string();
        writeln!(self.jsonl, "{line}").map_err(|e| TrainError::io(&self.jsonl_path, e))?;
        let mut scalars = Vec::new();
        flatten("", &record, &mut scalars);
        for (k, v) in scalars {
            if k != "iteration" {
                self.tb.add_scalar(&k, v as f32, iteration as usize);
            }
        }
        Ok(())
    }

    /// Flushes both logs.
    pub fn flush(&mut self) {
        let _ = self.jsonl.flush();
        self.tb.flush();
    }
}

fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, f64)>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}/{k}")
                };
                flatten(&key, x, out);
            }
        }
        serde_json::Value::Number(n) => {
            if let Some(f) = n.as_f64() {
                out.push((prefix.to_string(), f));
            }
        }
        serde_json::Value::Bool(b) => out.push((prefix.to_string(), f64::from(u8::from(*b)))),
        _ => {}
    }
}
