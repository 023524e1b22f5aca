//! The TACL curriculum with its loop's verbs, segment descriptors, and the
//! known-answer capability model with its closed loop.

use std::path::PathBuf;

use pyo3::prelude::*;
use tacl_curriculum::known_answer::{self, LoopConfig};
use tacl_curriculum::synthetic::CapabilityModel;
use tacl_curriculum::tacl::Tacl;
use tacl_descriptors::{DescriptorBatch, SegmentRef, describe as describe_segments};
use tacl_train::Method;

use crate::arrays::{array, waypoint_array, waypoints};
use crate::errors;
use crate::terrain::PyTerrain;

/// JSON-serialisable Rust value as a Python object.
fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(errors::value)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The TACL curriculum on a terrain: it hands out waypoint tasks, takes the
/// outcomes of their segments and episodes, and at its trigger refits the
/// difficulty model and draws the next task set. Environments
/// `0 .. eval_envs` run random feasible trajectories whose labels train the
/// model (the paper's evaluation rollouts); the others run the task set.
#[pyclass(name = "Curriculum", module = "tacl", unsendable)]
pub struct PyCurriculum {
    tacl: Tacl,
    energy: tacl_tasks::HardEnergy,
}

#[pymethods]
impl PyCurriculum {
    /// `method`: `tacl` or `tacl-nocvae` (the ablation); `config`: the run
    /// configuration whose `[curriculum]` and `[tasks.sampler]` tables are
    /// read (default: the terrain's); `seed`: default the configuration's.
    #[new]
    #[pyo3(signature = (terrain, num_envs, method = "tacl", seed = None, config = None))]
    fn new(
        terrain: &PyTerrain,
        num_envs: usize,
        method: &str,
        seed: Option<u64>,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = Method::parse(method).map_err(errors::train)?;
        if !m.is_tacl() {
            return Err(errors::value(format!(
                "method: `{method}` is not a curriculum: expected tacl or tacl-nocvae"
            )));
        }
        if !(2..=tacl_sim::MAX_ENVS).contains(&num_envs) {
            return Err(errors::value(format!(
                "num_envs: {num_envs} is outside [2, {}]",
                tacl_sim::MAX_ENVS
            )));
        }
        let cfg = match config {
            Some(c) if !c.is_none() => crate::config::read(Some(c))?,
            _ => terrain.cfg.clone(),
        };
        let tacl = Tacl::new(
            cfg.curriculum.clone(),
            terrain.energy.clone(),
            cfg.tasks.sampler.clone(),
            num_envs,
            m.cvae(),
            seed.unwrap_or(cfg.seed),
        )
        .map_err(errors::value)?;
        Ok(Self {
            tacl,
            energy: terrain.energy.clone(),
        })
    }

    /// Environments `0 .. eval_envs` run evaluation rollouts.
    #[getter]
    fn eval_envs(&self) -> usize {
        self.tacl.eval_envs()
    }

    /// The next task of environment `env`: `(trajectory_id, waypoints)`,
    /// waypoints `(n, 2)` float32 m (the robot starts at the first, facing
    /// the second, and tracks the rest in order).
    fn next_task<'py>(
        &mut self,
        py: Python<'py>,
        env: usize,
    ) -> PyResult<(u64, Bound<'py, PyAny>)> {
        let t = self.tacl.next_task(env).map_err(errors::value)?;
        Ok((t.id, waypoint_array(py, &t.waypoints_m)?))
    }

    /// A segment's outcome: `success` when waypoint `segment + 1` was reached
    /// within its time limit.
    fn record_segment(&mut self, trajectory_id: u64, segment: usize, success: bool) {
        self.tacl.record_segment(trajectory_id, segment, success);
    }

    /// Many outcomes at once: three equal-length sequences.
    fn record_segments(
        &mut self,
        trajectory_ids: Vec<u64>,
        segments: Vec<usize>,
        successes: Vec<bool>,
    ) -> PyResult<()> {
        if trajectory_ids.len() != segments.len() || segments.len() != successes.len() {
            return Err(errors::value(format!(
                "record_segments: lengths differ: {} ids, {} segments, {} successes",
                trajectory_ids.len(),
                segments.len(),
                successes.len()
            )));
        }
        for ((id, s), ok) in trajectory_ids.into_iter().zip(segments).zip(successes) {
            self.tacl.record_segment(id, s, ok);
        }
        Ok(())
    }

    /// An episode ended with `completion` of its waypoints reached, in [0, 1].
    fn record_episode(&mut self, trajectory_id: u64, completion: f32) -> PyResult<()> {
        if !(0.0..=1.0).contains(&completion) {
            return Err(errors::value(format!(
                "completion: {completion} is outside [0, 1]"
            )));
        }
        self.tacl.record_episode(trajectory_id, completion);
        Ok(())
    }

    /// Call after each policy iteration (counting from 1): updates when the
    /// trigger fires and enough labels are held; returns the update's log
    /// (a dict) or `None`.
    fn maybe_update<'py>(
        &mut self,
        py: Python<'py>,
        iteration: u64,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let tacl = &mut self.tacl;
        let r = errors::without_gil(py, || {
            tacl.maybe_update(iteration).map_err(|e| e.to_string())
        });
        match r.map_err(errors::value)? {
            Some(r) => Ok(Some(to_py(py, &r.log)?)),
            None => Ok(None),
        }
    }

    /// Writes the curriculum's state and model weights into folder `dir`.
    fn save(&self, dir: PathBuf) -> PyResult<()> {
        std::fs::create_dir_all(&dir).map_err(|e| errors::os(format!("{}: {e}", dir.display())))?;
        self.tacl.save(&dir).map_err(errors::value)
    }

    /// Restores what `save` wrote.
    fn load(&mut self, dir: PathBuf) -> PyResult<()> {
        self.tacl.load(&dir).map_err(errors::value)
    }

    /// Reseeds the draws (every environment then needs a new task).
    fn reseed(&mut self, seed: u64) {
        self.tacl.reseed(seed);
    }

    /// The current task set: a list of `(n, 2)` waypoint arrays.
    #[getter]
    fn tasks<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.tacl
            .tasks()
            .iter()
            .map(|t| waypoint_array(py, &t.waypoints_m))
            .collect()
    }

    /// Predicted failure probability of each segment of a trajectory
    /// (waypoints `(n, 2)`), prior-corrected as the sampler reads it.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        waypoints_m: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let w = waypoints(waypoints_m, "waypoints_m")?;
        let segs: Vec<SegmentRef> = (0..w.len() - 1).map(|i| SegmentRef::along(&w, i)).collect();
        let p = self.tacl.predict_segments(&segs);
        let n = p.len();
        array(py, p, &[n])
    }

    /// Updates so far.
    #[getter]
    fn updates(&self) -> u64 {
        self.tacl.updates()
    }

    /// Whether a model has been fitted.
    #[getter]
    fn is_fitted(&self) -> bool {
        self.tacl.is_fitted()
    }

    /// Labels held: `(successes, failures)`.
    #[getter]
    fn label_counts(&self) -> (usize, usize) {
        self.tacl.label_counts()
    }

    /// Mean waypoint completion of recent curriculum episodes.
    #[getter]
    fn completion(&self) -> f64 {
        self.tacl.completion()
    }

    /// `cvae` or `nocvae`.
    #[getter]
    fn model_name(&self) -> &'static str {
        self.tacl.model_name()
    }

    /// The figures of the known-answer loop on this curriculum's state
    /// (`tacl.known_answer_loop` returns the same for its own loop).
    #[pyo3(signature = (capability, heldout_trajectories = 300, seed = 1))]
    fn known_answer_figures<'py>(
        &self,
        py: Python<'py>,
        capability: &PyCapability,
        heldout_trajectories: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let cfg = LoopConfig {
            iterations: 0,
            heldout_trajectories,
            seed,
        };
        let f = known_answer::figures(&self.tacl, &self.energy, &capability.model, &cfg)
            .map_err(errors::value)?;
        to_py(py, &f)
    }
}

/// The known-answer capability model of `tacl bench curriculum`: a stand-in
/// for a policy with a known failure probability per segment (never a
/// policy; only for checking a curriculum against the truth).
#[pyclass(name = "CapabilityModel", module = "tacl", frozen)]
pub struct PyCapability {
    model: CapabilityModel,
}

#[pymethods]
impl PyCapability {
    #[new]
    #[pyo3(signature = (capability_m = 0.25, sharpness_per_m = 80.0, window_m = 0.2, drop_weight = 0.6, turn_weight_m_per_rad = 0.03))]
    fn new(
        capability_m: f32,
        sharpness_per_m: f32,
        window_m: f32,
        drop_weight: f32,
        turn_weight_m_per_rad: f32,
    ) -> PyResult<Self> {
        for (name, v) in [
            ("capability_m", capability_m),
            ("sharpness_per_m", sharpness_per_m),
            ("window_m", window_m),
            ("drop_weight", drop_weight),
            ("turn_weight_m_per_rad", turn_weight_m_per_rad),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(errors::value(format!(
                    "{name}: {v} is not a finite value >= 0"
                )));
            }
        }
        if window_m <= 0.0 {
            return Err(errors::value("window_m: must be above 0"));
        }
        Ok(Self {
            model: CapabilityModel {
                capability_m,
                sharpness_per_m,
                window_m,
                drop_weight,
                turn_weight_m_per_rad,
            },
        })
    }

    /// Failure probability of each segment of a trajectory.
    fn failure_probability<'py>(
        &self,
        py: Python<'py>,
        terrain: &PyTerrain,
        waypoints_m: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let w = waypoints(waypoints_m, "waypoints_m")?;
        let map = &terrain.terrain.map;
        let p: Vec<f32> = (0..w.len() - 1)
            .map(|i| {
                self.model
                    .failure_probability(map, &SegmentRef::along(&w, i))
            })
            .collect();
        let n = p.len();
        array(py, p, &[n])
    }

    /// The outcomes a rollout would give: one per segment up to and
    /// including the first failure (True: success), drawn from (seed,
    /// trajectory_id, segment) so that any loop gets the same draws.
    fn label(
        &self,
        terrain: &PyTerrain,
        waypoints_m: &Bound<'_, PyAny>,
        seed: u64,
        trajectory_id: u64,
    ) -> PyResult<Vec<bool>> {
        let w = waypoints(waypoints_m, "waypoints_m")?;
        Ok(known_answer::label(
            &terrain.terrain.map,
            &self.model,
            &w,
            seed,
            trajectory_id,
        ))
    }
}

/// The known-answer loop run in Rust: `iterations` rounds in which every
/// environment runs one task under `capability` and the curriculum may
/// update, then the figures. The curriculum is built as
/// `Curriculum(terrain, num_envs, method, seed)` builds it, after
/// `manual_seed(seed)`.
// Python's keyword arguments, one per setting.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (terrain, capability, num_envs, iterations, method = "tacl", seed = 1, heldout_trajectories = 300))]
fn known_answer_loop<'py>(
    py: Python<'py>,
    terrain: &PyTerrain,
    capability: &PyCapability,
    num_envs: usize,
    iterations: u64,
    method: &str,
    seed: u64,
    heldout_trajectories: usize,
) -> PyResult<Bound<'py, PyAny>> {
    crate::manual_seed(seed);
    let mut c = PyCurriculum::new(terrain, num_envs, method, Some(seed), None)?;
    let cfg = LoopConfig {
        iterations,
        heldout_trajectories,
        seed,
    };
    let (tacl, energy, model) = (&mut c.tacl, &terrain.energy, &capability.model);
    let f = errors::without_gil(py, || {
        known_answer::run(tacl, energy, model, num_envs, &cfg).map_err(|e| e.to_string())
    })
    .map_err(errors::value)?;
    to_py(py, &f)
}

/// Descriptors of every segment of a trajectory (waypoints `(n, 2)`) under
/// the `[curriculum.descriptors]` table of `config` (default: the
/// terrain's): a dict of float32 arrays `h_c`, `m_c`, `h_p`, `m_p` of shape
/// `(segments, rows, cols)` and `yaw` of shape `(segments,)`.
#[pyfunction]
#[pyo3(signature = (terrain, waypoints_m, config = None))]
fn describe<'py>(
    py: Python<'py>,
    terrain: &PyTerrain,
    waypoints_m: &Bound<'_, PyAny>,
    config: Option<&Bound<'_, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = match config {
        Some(c) if !c.is_none() => crate::config::read(Some(c))?,
        _ => terrain.cfg.clone(),
    };
    let d = &cfg.curriculum.descriptors;
    let w = waypoints(waypoints_m, "waypoints_m")?;
    let segs: Vec<SegmentRef> = (0..w.len() - 1).map(|i| SegmentRef::along(&w, i)).collect();
    let mut b = DescriptorBatch::new(d.cells());
    describe_segments(&terrain.terrain.map, d, &segs, &mut b);
    let out = pyo3::types::PyDict::new(py);
    let shape = [segs.len(), d.rows, d.cols];
    out.set_item("h_c", array(py, b.h_c, &shape)?)?;
    out.set_item("m_c", array(py, b.m_c, &shape)?)?;
    out.set_item("h_p", array(py, b.h_p, &shape)?)?;
    out.set_item("m_p", array(py, b.m_p, &shape)?)?;
    out.set_item("yaw", array(py, b.yaw, &[segs.len()])?)?;
    Ok(out.into_any())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCurriculum>()?;
    m.add_class::<PyCapability>()?;
    m.add_function(wrap_pyfunction!(known_answer_loop, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    Ok(())
}
