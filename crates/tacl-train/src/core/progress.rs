//! Progress of a run of any kind: a bar with rate and ETA on a terminal, or
//! a line every 10 iterations (and after the first) without one.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// The display of one call of a run.
pub struct Progress {
    bar: Option<ProgressBar>,
    max_iterations: u64,
}

impl Progress {
    /// Shown on rank 0 (`show`) when `enabled` (`runner.progress`); a bar
    /// only when stderr is a terminal. `start`: the iterations done before.
    pub fn new(show: bool, enabled: bool, max_iterations: u64, start: u64) -> Self {
        let bar = (show && enabled && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(max_iterations);
            b.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} it ({per_sec}, ETA {eta}) {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b.set_position(start);
            b.reset_eta();
            b
        });
        Self {
            bar,
            max_iterations,
        }
    }

    /// Shows iteration `it` done, with `msg` (the kind's figures) and the
    /// run's wall time `wall_s` so far.
    pub fn report(&self, it: u64, msg: &str, wall_s: f64) {
        if let Some(b) = &self.bar {
            b.set_position(it);
            b.set_message(msg.to_string());
        } else if it.is_multiple_of(10) || it == 1 {
            // The run's mean pace so far (curriculum updates included).
            let left = self.max_iterations.saturating_sub(it) as f64;
            let eta = (wall_s / it.max(1) as f64 * left).round() as u64;
            eprintln!(
                "iteration {it}/{}  {msg}  wall {wall_s:.0} s  ETA {}:{:02}:{:02}",
                self.max_iterations,
                eta / 3600,
                eta / 60 % 60,
                eta % 60
            );
        }
    }

    /// Ends the bar.
    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish();
        }
    }
}
