//! The distillation's progress bar, or a line every 10 iterations without a
//! terminal.

use crate::config::DistillConfig;
use crate::metrics::DistillRecord;

pub(crate) fn progress_bar(cfg: &DistillConfig, start: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !cfg.runner.progress || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(cfg.runner.max_iterations);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} it ({per_sec}, ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b.set_position(start);
    b.reset_eta();
    Some(b)
}

/// The progress bar, or a line every 10 iterations without a terminal.
pub(crate) fn report(bar: Option<&indicatif::ProgressBar>, rec: &DistillRecord, max: u64) {
    let completion = rec
        .episode
        .waypoint_completion
        .map_or("-".into(), |c| format!("{:.1} %", 100.0 * c));
    let msg = format!(
        "{:.0} steps/s  action loss {:.3}  yaw loss {:.3}  completion {completion}",
        rec.perf.steps_per_s, rec.loss.action, rec.loss.yaw
    );
    if let Some(b) = bar {
        b.set_position(rec.iteration);
        b.set_message(msg);
    } else if rec.iteration.is_multiple_of(10) || rec.iteration == 1 {
        eprintln!(
            "iteration {}/{max}  {msg}  wall {:.0} s",
            rec.iteration, rec.wall_s
        );
    }
}
