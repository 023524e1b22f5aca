//! The one runner of every run kind (rsl_rl's `OnPolicyRunner.learn` over
//! its algorithms): each iteration runs the phases collect, reduce, update,
//! end (the task source reacts), log and save, and the stopping rules, the
//! episode window, the logs, the progress display, the checkpoints and the
//! resume are the same for PPO training and DAgger distillation. The
//! algorithm supplies the phases' contents ([`Algorithm`]).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;
use tacl_dist::Comm;

use crate::core::checkpoint::{Checkpoints, RunnerState};
use crate::core::folder::StartGuard;
use crate::core::logger::Logger;
use crate::core::progress::Progress;
use crate::core::ranks;
use crate::core::settings::{Runner, RunnerKind};
use crate::error::Result;
use crate::faults::Faults;
use crate::metrics::{EpisodeStat, mean};

/// Options of one call of a run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Continue the run in the output folder from its newest resume point.
    pub resume: bool,
    /// Stop after this many iterations of this call (tests; 0: no limit).
    pub stop_after: u64,
    /// Write no checkpoint (`tacl bench train`: the loop without its disk writes).
    pub no_checkpoints: bool,
}

/// How a call of a run ended.
#[derive(Clone, Debug, Serialize)]
pub struct RunEnd {
    /// Iterations done in all.
    pub iterations: u64,
    /// Environment steps in all.
    pub env_steps: u64,
    /// Wall time in all, s.
    pub wall_s: f64,
    /// The last checkpoint written.
    pub checkpoint: PathBuf,
    /// Mean waypoint completion over the last episode window.
    pub waypoint_completion: f64,
    /// The budget that ended this call (a stopping rule and its value).
    pub stopped_by: String,
    /// Iterations this call ran (0 when the run's budget was already spent).
    pub iterations_this_call: u64,
}

/// Seconds each phase of an iteration took.
#[derive(Clone, Copy, Debug, Default)]
pub struct Phases {
    /// Collect (the rollout) and reduce.
    pub collect_s: f64,
    /// The update.
    pub learn_s: f64,
    /// The task source's end of iteration (curriculum updates).
    pub curriculum_s: f64,
    /// The whole iteration.
    pub iteration_s: f64,
}

/// What the log phase hands the algorithm for its metrics line.
pub struct Done<'a> {
    /// The counters after the iteration.
    pub state: &'a RunnerState,
    /// The episode window.
    pub window: &'a VecDeque<EpisodeStat>,
    /// Environment steps of the iteration (all ranks).
    pub steps: u64,
    /// The phases' times.
    pub phases: Phases,
}

/// An algorithm the runner drives: PPO (tacl-train) or DAgger (tacl-distill).
pub trait Algorithm {
    /// One line of `metrics.jsonl`.
    type Record: Serialize;
    /// Whether the environments restart before `iteration` (`first`: this
    /// call's first). By default at every save interval too, so that a
    /// checkpoint that keeps no environment state resumes exactly.
    fn restarts_before(&self, iteration: u64, first: bool, save_interval: u64) -> bool {
        first || iteration.is_multiple_of(save_interval)
    }
    /// Restarts every environment (and the algorithm's own recurrent state)
    /// from the seeds of `iteration`, where [`Algorithm::restarts_before`]
    /// says.
    fn restart(&mut self, iteration: u64) -> Result<()>;
    /// Collect: iteration `iteration`'s rollout; finished episodes go to
    /// `episodes`.
    fn collect(&mut self, iteration: u64, episodes: &mut Vec<EpisodeStat>) -> Result<()>;
    /// Reduce: sums over the ranks of what this rank collected (the
    /// runner gathers the episodes).
    fn reduce(&mut self, _comm: &dyn Comm) {}
    /// Update: learns from the rollout of `iteration`.
    fn update(&mut self, iteration: u64) -> Result<()>;
    /// End: the task source reacts to the `done` iterations so far.
    fn end_iteration(&mut self, _done: u64) -> Result<()> {
        Ok(())
    }
    /// Log: the iteration's metrics line.
    fn record(&mut self, done: &Done) -> Result<Self::Record>;
    /// The progress display's figures of `record`.
    fn message(&self, record: &Self::Record, window: &VecDeque<EpisodeStat>) -> String;
    /// Every rank, before a checkpoint is written.
    fn before_checkpoint(&mut self) -> Result<()> {
        Ok(())
    }
    /// Save: writes the checkpoint's files into `dir` (rank 0).
    fn save(&self, dir: &Path) -> Result<()>;
    /// Loads the files [`Algorithm::save`] wrote into `dir`.
    fn load(&mut self, dir: &Path) -> Result<()>;
    /// After every iteration, on every rank: the tests' `faults` that
    /// concern the algorithm (writing its weights).
    fn after_iteration(&mut self, _iteration: u64, _faults: &Faults) -> Result<()> {
        Ok(())
    }
}

/// One call of a run in its prepared folder.
pub struct RunLoop<'a> {
    /// The run folder.
    pub out: &'a Path,
    /// The options of this call.
    pub opts: &'a RunOptions,
    /// The ranks (one outside `mpirun`).
    pub comm: Arc<dyn Comm>,
    /// Environment steps of one iteration, over every rank.
    pub steps_per_iteration: u64,
    /// Removes what a failed start wrote; disarmed at the first checkpoint.
    pub guard: StartGuard,
}

/// The stopping rule: the first budget of `r` that is spent after the
/// iterations of `state`, `since_start` of them in this call, named by its
/// setting and value; `None` while the run goes on.
pub fn stop_reason<K: RunnerKind>(
    r: &Runner<K>,
    opts: &RunOptions,
    state: &RunnerState,
    since_start: u64,
) -> Option<String> {
    if state.iteration >= r.max_iterations {
        Some(format!("runner.max_iterations = {}", r.max_iterations))
    } else if r.max_env_steps > 0 && state.env_steps >= r.max_env_steps {
        Some(format!("runner.max_env_steps = {}", r.max_env_steps))
    } else if r.max_wall_s > 0.0 && state.wall_s >= r.max_wall_s {
        Some(format!(
            "runner.max_wall_s = {} (the run's wall time is {:.1} s)",
            r.max_wall_s, state.wall_s
        ))
    } else if opts.stop_after > 0 && since_start >= opts.stop_after {
        Some(format!("{} iterations of this call", opts.stop_after))
    } else {
        None
    }
}

/// Loads the newest whole resume point of the run in `out` through `load`
/// and returns its counters; `None` when there is none (the run starts
/// over). A checkpoint that does not load is named in a warning and the one
/// before it is tried; a newer checkpoint off the save interval is
/// recomputed.
pub fn resume(
    out: &Path,
    save_interval: u64,
    load: impl FnMut(&Path) -> Result<()>,
) -> Result<Option<RunnerState>> {
    let ckpts = Checkpoints::new(out);
    let newest = ckpts.latest();
    let loaded = ckpts.load_resume_point(save_interval, load)?;
    if let Some((it, dir, state)) = loaded {
        eprintln!(
            "resuming {} from {} ({} iterations, {} env steps)",
            out.display(),
            dir.display(),
            state.iteration,
            state.env_steps
        );
        if let Some((n, _)) = newest.as_ref().filter(|(n, _)| *n > it) {
            eprintln!(
                "  (the newest checkpoint is after {n} iterations: iterations {it}..{n} are \
                 recomputed, exactly as before)"
            );
        }
        return Ok(Some(state));
    }
    if let Some((n, _)) = newest {
        eprintln!(
            "resuming {}: no checkpoint on the save interval of {save_interval} yet; iterations \
             0..{n} are recomputed, exactly as before",
            out.display()
        );
    }
    Ok(None)
}

impl RunLoop<'_> {
    /// Runs `alg` from the counters `state` (a new run's or a resume
    /// point's) until a stopping rule of `r` holds.
    pub fn run<K: RunnerKind, A: Algorithm>(
        mut self,
        r: &Runner<K>,
        alg: &mut A,
        mut state: RunnerState,
    ) -> Result<RunEnd> {
        let root = self.comm.is_root();
        let mut logger = match root {
            true => Some(Logger::open(
                self.out,
                self.opts.resume.then_some(state.iteration),
            )?),
            false => None,
        };
        let faults = Faults::from_env(self.comm.rank());
        let ckpts = Checkpoints::new(self.out).with_faults(&faults);
        let mut window: VecDeque<EpisodeStat> = state.episodes.iter().cloned().collect();
        let start_it = state.iteration;
        let progress = Progress::new(root, r.progress, r.max_iterations, start_it);
        let mut last_ckpt = ckpts.latest().map(|c| c.1).unwrap_or_default();
        let (call_start, wall_at_start) = (Instant::now(), state.wall_s);
        let mut episodes = Vec::new();
        let mut it = start_it;
        // The initial checkpoint holds the environments iteration 0 starts
        // from, so the loop's first iteration does not restart them again.
        let initial = r.save_initial && it == 0 && !self.opts.resume && !self.opts.no_checkpoints;
        if initial {
            alg.restart(0)?;
            alg.before_checkpoint()?;
            if root {
                last_ckpt = ckpts.write(&state, r.keep_checkpoints, r.save_interval, |dir| {
                    alg.save(dir)
                })?;
            }
        }
        while stop_reason(r, self.opts, &state, it - start_it).is_none() {
            let t0 = Instant::now();
            if alg.restarts_before(it, it == start_it && !initial, r.save_interval) {
                alg.restart(it)?;
            }
            // Collect and reduce.
            episodes.clear();
            alg.collect(it, &mut episodes)?;
            ranks::gather_episodes(&*self.comm, &mut episodes);
            for e in episodes.drain(..) {
                window.push_back(e);
                if window.len() > r.episode_window {
                    window.pop_front();
                }
            }
            alg.reduce(&*self.comm);
            let collect_s = t0.elapsed().as_secs_f64();
            // Update, then the task source's end of iteration.
            let t1 = Instant::now();
            alg.update(it)?;
            let learn_s = t1.elapsed().as_secs_f64();
            it += 1;
            let t2 = Instant::now();
            alg.end_iteration(it)?;
            let curriculum_s = t2.elapsed().as_secs_f64();
            let iteration_s = t0.elapsed().as_secs_f64();
            state.iteration = it;
            state.env_steps += self.steps_per_iteration;
            // Rank 0's clock for every rank: the stopping rules must agree.
            let wall_s = wall_at_start + call_start.elapsed().as_secs_f64();
            state.wall_s = ranks::root_value(&*self.comm, wall_s);
            // Log.
            let done = Done {
                state: &state,
                window: &window,
                steps: self.steps_per_iteration,
                phases: Phases {
                    collect_s,
                    learn_s,
                    curriculum_s,
                    iteration_s,
                },
            };
            let record = alg.record(&done)?;
            alg.after_iteration(it, &faults)?;
            Faults::abort_if(faults.abort_rank_after == Some(it));
            let save = !self.opts.no_checkpoints
                && (it.is_multiple_of(r.save_interval)
                    || stop_reason(r, self.opts, &state, it - start_it).is_some());
            if save {
                alg.before_checkpoint()?;
            }
            let Some(logger) = logger.as_mut() else {
                continue;
            };
            logger.log(it, &record)?;
            progress.report(it, &alg.message(&record, &window), state.wall_s);
            // Save.
            if save {
                state.episodes = window.iter().cloned().collect();
                logger.flush();
                last_ckpt = ckpts.write(&state, r.keep_checkpoints, r.save_interval, |dir| {
                    alg.save(dir)?;
                    // Before the counters: the checkpoint is not whole.
                    Faults::abort_if(faults.abort_during_checkpoint == Some(it));
                    Ok(())
                })?;
                self.guard.disarm();
            }
        }
        self.guard.disarm();
        if let Some(l) = logger.as_mut() {
            l.flush();
        }
        progress.finish();
        Ok(RunEnd {
            iterations: state.iteration,
            env_steps: state.env_steps,
            wall_s: state.wall_s,
            checkpoint: last_ckpt,
            waypoint_completion: mean(window.iter().map(|e| e.waypoint_completion as f64))
                .unwrap_or(0.0),
            stopped_by: stop_reason(r, self.opts, &state, it - start_it).unwrap_or_default(),
            iterations_this_call: it - start_it,
        })
    }
}
