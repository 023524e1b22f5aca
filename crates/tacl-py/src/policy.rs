//! A teacher's actor from Python: a run's checkpoint, or a new learner of a
//! run configuration; its deployed action means (what `tacl export` writes
//! as ONNX) and its ONNX export.

use std::path::PathBuf;

use pyo3::prelude::*;
use tacl_learn::Ppo;
use tacl_train::TrainConfig;
use tch::Device;

use crate::arrays::{array, floats};
use crate::errors;

/// The actor of a teacher: [`Policy.load`] reads a run's checkpoint (as
/// `tacl export` and `tacl eval` do), the constructor makes a new, untrained
/// learner of a run configuration.
#[pyclass(name = "Policy", module = "tacl", unsendable)]
pub struct PyPolicy {
    pub(crate) ppo: Ppo,
    pub(crate) config: TrainConfig,
    run: Option<PathBuf>,
    iteration: Option<u64>,
}

#[pymethods]
impl PyPolicy {
    /// A new learner of `config` (`None`, a dict, TOML text or a path),
    /// initialised by libtorch's generator seeded with `seed` (the
    /// configuration's `seed` when `None`), as `tacl train` starts one.
    #[new]
    #[pyo3(signature = (config = None, seed = None))]
    fn new(config: Option<&Bound<'_, PyAny>>, seed: Option<u64>) -> PyResult<Self> {
        let config = crate::config::read(config)?;
        crate::manual_seed(seed.unwrap_or(config.seed));
        let ppo = tacl_train::policy::new_learner(&config, Device::Cpu).map_err(errors::train)?;
        Ok(Self {
            ppo,
            config,
            run: None,
            iteration: None,
        })
    }

    /// The checkpoint after `checkpoint` iterations of the run in `run`
    /// (the newest that loads when `None`).
    #[staticmethod]
    #[pyo3(signature = (run, checkpoint = None))]
    fn load(run: PathBuf, checkpoint: Option<u64>) -> PyResult<Self> {
        let r = tacl_train::export::load_run(&run, checkpoint).map_err(errors::train)?;
        Ok(Self {
            ppo: r.ppo,
            config: r.config,
            run: Some(run),
            iteration: Some(r.iteration),
        })
    }

    /// Observation columns (753 for the Go2 teacher).
    #[getter]
    fn num_obs(&self) -> usize {
        self.ppo.ac.layout.num_obs()
    }

    /// Actions (12 joint targets).
    #[getter]
    fn num_actions(&self) -> usize {
        self.ppo.ac.num_actions as usize
    }

    /// Iterations done at the loaded checkpoint; `None` for a new learner.
    #[getter]
    fn iteration(&self) -> Option<u64> {
        self.iteration
    }

    /// Whether the deployed actor reads the estimator's privileged explicit
    /// state in place of the observation's.
    #[getter]
    fn estimator(&self) -> bool {
        self.ppo.estimator.is_some()
    }

    /// The run configuration, as TOML text.
    #[getter]
    fn config(&self) -> PyResult<String> {
        toml::to_string(&self.config).map_err(errors::value)
    }

    /// Deployed action means for `obs` (`(n, num_obs)`, finite): exactly
    /// what the exported ONNX actor computes. Returns `(n, num_actions)`.
    fn act<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, shape) = floats(obs, "obs", &[None, Some(self.num_obs())], true)?;
        let actions = errors::without_gil(py, || self.ppo.act_deterministic(&v));
        array(py, actions, &[shape[0], self.num_actions()])
    }

    /// Writes the deployed actor to `path` as ONNX (input `obs`, output
    /// `actions`, the layout and control settings in its metadata), as
    /// `tacl export` does.
    fn export_onnx(&self, path: PathBuf) -> PyResult<()> {
        let mut source = Vec::new();
        if let (Some(run), Some(it)) = (&self.run, self.iteration) {
            source.push(("tacl.run".to_string(), run.display().to_string()));
            source.push(("tacl.iteration".to_string(), it.to_string()));
        }
        tacl_train::export::write_onnx(&self.ppo, &self.config, source, &path)
            .map_err(errors::train)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPolicy>()?;
    Ok(())
}
