//! The vectorised Go2 teacher environment of a run configuration, with its
//! task source, from Python.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tacl_sim::camera::{DepthCameraConfig, DepthRig};
use tacl_sim::obs::{N_OBS, layout};
use tacl_sim::robot::NUM_JOINTS;
use tacl_train::environment::Environment;

use crate::arrays::{array, floats};
use crate::errors;

/// `config.runner.num_envs` Go2 environments on the configuration's map,
/// stepped over `config.runner.num_threads` threads, with the task source of
/// `config.tasks.source` (RandST, a file, HCL-E or the TACL curriculum), built
/// and restarted as `tacl train` does, so the same configuration and seed
/// give the same observations as the Rust runner.
///
/// `step` writes into arrays the environment allocates once and returns them
/// every step (as Isaac Lab's buffers are): copy what you keep.
#[pyclass(name = "Env", module = "tacl", unsendable)]
pub struct PyEnv {
    env: Environment,
    obs: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f32>>,
    dones: Py<PyArray1<bool>>,
    time_outs: Py<PyArray1<bool>>,
    depth: Option<(DepthRig, Py<PyArray3<f32>>, bool)>,
    _scratch: Option<tempfile::TempDir>,
}

type StepOut = (
    Py<PyArray2<f32>>,
    Py<PyArray1<f32>>,
    Py<PyArray1<bool>>,
    Py<PyArray1<bool>>,
);

impl PyEnv {
    fn copy_out(&self, py: Python<'_>) -> PyResult<()> {
        let e = &self.env.env;
        let mut o = self.obs.bind(py).readwrite();
        o.as_slice_mut()?.copy_from_slice(e.observations());
        let mut r = self.rewards.bind(py).readwrite();
        r.as_slice_mut()?.copy_from_slice(e.rewards());
        let mut d = self.dones.bind(py).readwrite();
        d.as_slice_mut()?.copy_from_slice(e.dones());
        let mut t = self.time_outs.bind(py).readwrite();
        t.as_slice_mut()?.copy_from_slice(e.time_outs());
        if let Some((rig, frames, _)) = &self.depth {
            let mut f = frames.bind(py).readwrite();
            f.as_slice_mut()?.copy_from_slice(rig.frames());
        }
        Ok(())
    }

    /// Lets the depth rig see the last step (or a restart, `dones` all
    /// false after `restart`).
    fn observe_depth(&mut self, py: Python<'_>, restarted: bool) {
        let env = &self.env.env;
        if let Some((rig, _, updated)) = &mut self.depth {
            if restarted {
                rig.restart();
            }
            // After a restart every history is refilled anyway: no dones.
            let dones: &[bool] = if restarted { &[] } else { env.dones() };
            *updated = errors::without_gil(py, || rig.observe(env, dones));
        }
    }

    fn outputs(&self, py: Python<'_>) -> StepOut {
        (
            self.obs.clone_ref(py),
            self.rewards.clone_ref(py),
            self.dones.clone_ref(py),
            self.time_outs.clone_ref(py),
        )
    }
}

#[pymethods]
impl PyEnv {
    /// `config`: `None`, a dict, TOML text or a path (a `tacl train`
    /// configuration); `run_dir`: where a curriculum writes its update
    /// records (default: a temporary folder removed with the environment).
    #[new]
    #[pyo3(signature = (config = None, run_dir = None))]
    fn new(
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
        run_dir: Option<PathBuf>,
    ) -> PyResult<Self> {
        let cfg = crate::config::read(config)?;
        let (dir, scratch) = match run_dir {
            Some(d) => (d, None),
            None => {
                let t = tempfile::tempdir().map_err(errors::os)?;
                (t.path().to_path_buf(), Some(t))
            }
        };
        std::fs::create_dir_all(&dir).map_err(|e| errors::os(format!("{}: {e}", dir.display())))?;
        let n = cfg.runner.num_envs;
        let env = errors::without_gil(py, || {
            Environment::new(cfg, &dir).map_err(|e| e.to_string())
        })
        .map_err(errors::value)?;
        let me = Self {
            env,
            obs: PyArray2::zeros(py, [n, N_OBS], false).unbind(),
            rewards: PyArray1::zeros(py, n, false).unbind(),
            dones: PyArray1::zeros(py, n, false).unbind(),
            time_outs: PyArray1::zeros(py, n, false).unbind(),
            depth: None,
            _scratch: scratch,
        };
        me.copy_out(py)?;
        Ok(me)
    }

    /// Environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.env.env.num_envs()
    }

    /// Observation size (the teacher's: proprioception, height scan,
    /// privileged parts and history; see `obs_layout`).
    #[getter]
    fn num_obs(&self) -> usize {
        N_OBS
    }

    /// Action size (the Go2's 12 joints, scaled position targets).
    #[getter]
    fn num_actions(&self) -> usize {
        NUM_JOINTS
    }

    /// Slices of the observation: name -> (start, length).
    #[getter]
    fn obs_layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, start, len) in layout() {
            d.set_item(name, (start, len))?;
        }
        Ok(d)
    }

    /// Seconds of one policy step.
    #[getter]
    fn policy_dt_s(&self) -> f64 {
        self.env.cfg.env.policy_dt_s()
    }

    /// Policy steps of a full-length episode.
    #[getter]
    fn max_episode_steps(&self) -> usize {
        (self.env.cfg.env.episode.episode_length_s / self.env.cfg.env.policy_dt_s()).ceil() as usize
    }

    /// The configuration in force, as TOML text.
    #[getter]
    fn config(&self) -> PyResult<String> {
        toml::to_string(&self.env.cfg).map_err(errors::value)
    }

    /// Restarts every environment as the runner does at `iteration` (0: the
    /// start); returns the observations.
    #[pyo3(signature = (iteration = 0))]
    fn reset(&mut self, py: Python<'_>, iteration: u64) -> PyResult<Py<PyArray2<f32>>> {
        let env = &mut self.env;
        errors::without_gil(py, || env.restart(iteration).map_err(|e| e.to_string()))
            .map_err(errors::value)?;
        self.env.env.refresh_observations();
        self.observe_depth(py, true);
        self.copy_out(py)?;
        Ok(self.obs.clone_ref(py))
    }

    /// The current observations, `(num_envs, num_obs)`.
    #[getter]
    fn observations(&self, py: Python<'_>) -> Py<PyArray2<f32>> {
        self.obs.clone_ref(py)
    }

    /// One policy step with `actions` of shape `(num_envs, 12)`; returns
    /// `(observations, rewards, dones, time_outs)`. An environment that is
    /// done has already restarted on its next task: its observation is the
    /// new episode's first.
    fn step(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<StepOut> {
        let n = self.env.env.num_envs();
        let (a, _) = floats(actions, "actions", &[Some(n), Some(NUM_JOINTS)], true)?;
        let env = &mut self.env;
        errors::without_gil(py, || env.step(&a).map_err(|e| e.to_string()))
            .map_err(errors::value)?;
        self.observe_depth(py, false);
        self.copy_out(py)?;
        Ok(self.outputs(py))
    }

    /// Puts the depth camera of Extreme Parkour's student on every
    /// environment (`config`: a dict of `DepthCameraConfig`'s fields,
    /// docs/student.md; `seed` draws the pitches, default the run's seed):
    /// a frame every `update_interval_steps` steps, `depth_frames` showing
    /// the one `latency_frames` renders old. Renders the first frames now.
    #[pyo3(signature = (config = None, seed = None, threads = None))]
    fn enable_depth_camera(
        &mut self,
        py: Python<'_>,
        config: Option<&Bound<'_, PyDict>>,
        seed: Option<u64>,
        threads: Option<usize>,
    ) -> PyResult<()> {
        let cfg: DepthCameraConfig = match config {
            Some(d) => {
                let json: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
                serde_json::from_str(&json).map_err(|e| errors::value(format!("camera: {e}")))?
            }
            None => DepthCameraConfig::default(),
        };
        let threads = threads.unwrap_or(self.env.cfg.runner.num_threads);
        let seed = seed.unwrap_or(self.env.cfg.seed);
        let rig = DepthRig::new(cfg, &self.env.env, threads, seed).map_err(errors::value)?;
        let [w, h] = rig.camera().config().output_px;
        let frames = PyArray3::zeros(py, [self.env.env.num_envs(), h, w], false).unbind();
        self.depth = Some((rig, frames, false));
        self.observe_depth(py, true);
        self.copy_out(py)
    }

    /// The depth frames the policy sees, `(num_envs, height, width)`
    /// (normalised to [-0.5, 0.5]); `None` without a camera. A buffer,
    /// overwritten as the observations are.
    #[getter]
    fn depth_frames(&self, py: Python<'_>) -> Option<Py<PyArray3<f32>>> {
        self.depth.as_ref().map(|(_, f, _)| f.clone_ref(py))
    }

    /// Whether the last step (or reset) brought new depth frames.
    #[getter]
    fn depth_updated(&self) -> bool {
        self.depth.as_ref().is_some_and(|(_, _, u)| *u)
    }

    /// The segment labels of the last step: a dict of arrays `env`,
    /// `trajectory_id`, `segment`, `success`, `duration_s`, `limit_s`.
    fn segment_outcomes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.env.env.segment_outcomes();
        let n = s.len();
        let d = PyDict::new(py);
        d.set_item(
            "env",
            array(py, s.iter().map(|x| x.env as u64).collect(), &[n])?,
        )?;
        d.set_item(
            "trajectory_id",
            array(py, s.iter().map(|x| x.trajectory_id).collect(), &[n])?,
        )?;
        d.set_item(
            "segment",
            array(py, s.iter().map(|x| x.segment).collect(), &[n])?,
        )?;
        d.set_item(
            "success",
            array(py, s.iter().map(|x| x.success).collect(), &[n])?,
        )?;
        d.set_item(
            "duration_s",
            array(py, s.iter().map(|x| x.duration_s).collect(), &[n])?,
        )?;
        d.set_item(
            "limit_s",
            array(py, s.iter().map(|x| x.limit_s).collect(), &[n])?,
        )?;
        Ok(d)
    }

    /// Episodes that ended in the last step: a dict of arrays `env`,
    /// `trajectory_id`, `steps`, `episode_return`, `goals_reached`,
    /// `num_goals`, `waypoint_completion` (tacl's one definition), `success`,
    /// `fell`.
    fn finished_episodes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.env.env.finished_episodes();
        let n = e.len();
        let d = PyDict::new(py);
        d.set_item(
            "env",
            array(py, e.iter().map(|x| x.env as u64).collect(), &[n])?,
        )?;
        d.set_item(
            "trajectory_id",
            array(py, e.iter().map(|x| x.trajectory_id).collect(), &[n])?,
        )?;
        d.set_item(
            "steps",
            array(py, e.iter().map(|x| x.steps).collect(), &[n])?,
        )?;
        d.set_item(
            "episode_return",
            array(py, e.iter().map(|x| x.episode_return).collect(), &[n])?,
        )?;
        d.set_item(
            "goals_reached",
            array(py, e.iter().map(|x| x.goals_reached).collect(), &[n])?,
        )?;
        d.set_item(
            "num_goals",
            array(py, e.iter().map(|x| x.num_goals).collect(), &[n])?,
        )?;
        d.set_item(
            "waypoint_completion",
            array(
                py,
                e.iter().map(|x| x.waypoint_completion()).collect(),
                &[n],
            )?,
        )?;
        d.set_item(
            "success",
            array(py, e.iter().map(|x| x.success).collect(), &[n])?,
        )?;
        d.set_item("fell", array(py, e.iter().map(|x| x.fell).collect(), &[n])?)?;
        Ok(d)
    }

    /// Call after each policy iteration (counting from 1): a curriculum
    /// updates here; returns its update log (a dict) or `None`.
    fn end_iteration<'py>(
        &mut self,
        py: Python<'py>,
        iteration: u64,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let tasks = &mut self.env.tasks;
        let r = errors::without_gil(py, || {
            tasks.end_iteration(iteration).map_err(|e| e.to_string())
        });
        match r.map_err(errors::value)? {
            Some(log) => {
                let text = serde_json::to_string(&log).map_err(errors::value)?;
                Ok(Some(py.import("json")?.call_method1("loads", (text,))?))
            }
            None => Ok(None),
        }
    }

    /// The task source's scalars (what `tacl train` logs every iteration).
    fn task_scalars<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.env.tasks.scalars() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Writes the task source's state (a curriculum's queues, task set and
    /// model) into folder `dir`.
    fn save_tasks(&self, dir: PathBuf) -> PyResult<()> {
        std::fs::create_dir_all(&dir).map_err(|e| errors::os(format!("{}: {e}", dir.display())))?;
        self.env.tasks.save(&dir).map_err(errors::train)
    }

    /// Restores what `save_tasks` wrote.
    fn load_tasks(&mut self, dir: PathBuf) -> PyResult<()> {
        self.env.tasks.load(&dir).map_err(errors::train)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    Ok(())
}
