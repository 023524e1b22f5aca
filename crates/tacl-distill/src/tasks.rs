//! The task source of a distillation: a method's source on the teacher's
//! map, by default the teacher's own with its state at the teacher
//! checkpoint (a TACL teacher's last task set), frozen there.

use std::path::Path;

use tacl_curriculum::tacl::UpdateLog;
use tacl_sim::{EpisodeInfo, SegmentOutcome, TaskSource, Trajectory};
use tacl_train::error::Result;
use tacl_train::export::LoadedRun;
use tacl_train::sources::task_source;
use tacl_train::terrain::Terrain;
use tacl_train::{Method, TrainingTasks};

use crate::config::DistillConfig;

/// A source that hands out tasks as it was and never adapts.
struct Frozen(Box<dyn TrainingTasks>);

impl TaskSource for Frozen {
    fn next_task(&mut self, env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        self.0.next_task(env, task)
    }
}

impl TrainingTasks for Frozen {
    fn method(&self) -> Method {
        self.0.method()
    }
    fn reseed(&mut self, seed: u64) {
        self.0.reseed(seed);
    }
    fn observe(&mut self, _segments: &[SegmentOutcome], _episodes: &[EpisodeInfo]) {}
    fn end_iteration(&mut self, _iteration: u64) -> Result<Option<UpdateLog>> {
        Ok(None)
    }
    fn scalars(&self) -> Vec<(&'static str, f64)> {
        self.0.scalars()
    }
    fn save(&self, dir: &Path) -> Result<()> {
        self.0.save(dir)
    }
    fn load(&mut self, dir: &Path) -> Result<()> {
        self.0.load(dir)
    }
}

/// The task source of `cfg` for the teacher `teacher` on `terrain`; a
/// curriculum that adapts writes its records into `out`.
pub fn distill_tasks(
    cfg: &DistillConfig,
    teacher: &LoadedRun,
    terrain: &Terrain,
    out: &Path,
) -> Result<Box<dyn TrainingTasks>> {
    let mut tcfg = teacher.config.clone();
    let method = cfg.tasks.source.unwrap_or(tcfg.tasks.source);
    tcfg.tasks.source = method;
    tcfg.runner.num_envs = cfg.runner.num_envs;
    tcfg.seed = cfg.seed;
    let mut source = task_source(method, &tcfg, terrain, out)?;
    if cfg.tasks.source.is_none() {
        source.load(&teacher.checkpoint.join("tasks"))?;
    }
    Ok(if cfg.tasks.frozen {
        Box::new(Frozen(source))
    } else {
        source
    })
}
