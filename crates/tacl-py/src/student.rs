//! The depth student from Python: a distillation's checkpoint, or a new
//! student of a teacher; one encoder step with its GRU state explicit, the
//! actor on the encoder's latent, and the ONNX export of both (what
//! `tacl export` writes for a distillation).

use std::path::PathBuf;

use pyo3::prelude::*;
use tacl_student::config::DistillConfig;
use tacl_student::student::{Student, to_vec};
use tacl_train::TrainConfig;
use tch::{Device, Tensor};

use crate::arrays::{array, floats};
use crate::errors;
use crate::policy::PyPolicy;

/// The student: the depth encoder (frames and proprioception in, the scan
/// latent and the yaw errors out, a GRU state carried between frames) and
/// the actor on its latent.
#[pyclass(name = "Student", module = "tacl", unsendable)]
pub struct PyStudent {
    student: Student,
    teacher: TrainConfig,
    config: DistillConfig,
    source: Vec<(String, String)>,
}

impl PyStudent {
    fn sizes(&self) -> (usize, usize, usize, [usize; 2]) {
        let c = self.student.encoder.config();
        (
            self.student.actor.layout.n_proprio,
            c.latent as usize,
            c.gru_hidden as usize,
            [c.image_px[0] as usize, c.image_px[1] as usize],
        )
    }
}

/// `v` of `shape` as a tensor.
fn tensor(v: &[f32], shape: &[usize]) -> Tensor {
    let dims: Vec<i64> = shape.iter().map(|&s| s as i64).collect();
    Tensor::from_slice(v).view(dims.as_slice())
}

#[pymethods]
impl PyStudent {
    /// A new student of `teacher` (its actor and estimator copied, the
    /// encoder initialised by libtorch's generator seeded with `seed`, the
    /// configuration's `seed` when `None`), sized by `config`, a
    /// distillation configuration (`None`, a dict, TOML text or a path;
    /// its `[student]` and `[camera]` tables are used).
    #[new]
    #[pyo3(signature = (teacher, config = None, seed = None))]
    fn new(
        teacher: PyRef<'_, PyPolicy>,
        config: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        let config: DistillConfig = crate::config::read_as(config)?;
        crate::manual_seed(seed.unwrap_or(config.seed));
        let student = Student::new(
            &teacher.ppo,
            &teacher.config.policy,
            config.student.clone(),
            Device::Cpu,
        )
        .map_err(errors::train)?;
        Ok(Self {
            student,
            teacher: teacher.config.clone(),
            config,
            source: Vec::new(),
        })
    }

    /// The checkpoint after `checkpoint` iterations of the distillation in
    /// `run` (the newest when `None`).
    #[staticmethod]
    #[pyo3(signature = (run, checkpoint = None))]
    fn load(run: PathBuf, checkpoint: Option<u64>) -> PyResult<Self> {
        let s = tacl_student::eval::load_student(&run, checkpoint).map_err(errors::train)?;
        let source = vec![
            ("tacl.run".to_string(), run.display().to_string()),
            ("tacl.iteration".to_string(), s.state.iteration.to_string()),
        ];
        Ok(Self {
            student: s.student,
            teacher: s.teacher.config,
            config: s.config,
            source,
        })
    }

    /// Observation columns of the actor (the teacher's).
    #[getter]
    fn num_obs(&self) -> usize {
        self.student.actor.layout.num_obs()
    }

    /// Proprioception columns the encoder takes (`obs[:, :n_proprio]`).
    #[getter]
    fn n_proprio(&self) -> usize {
        self.sizes().0
    }

    /// Size of the scan latent.
    #[getter]
    fn latent_size(&self) -> usize {
        self.sizes().1
    }

    /// Size of the GRU state.
    #[getter]
    fn state_size(&self) -> usize {
        self.sizes().2
    }

    /// Depth frame (height, width) in pixels.
    #[getter]
    fn image_shape(&self) -> (usize, usize) {
        let [h, w] = self.sizes().3;
        (h, w)
    }

    /// A zero GRU state for `n` environments, `(1, n, state_size)`.
    fn zero_state<'py>(&self, py: Python<'py>, n: usize) -> PyResult<Bound<'py, PyAny>> {
        let g = self.state_size();
        array(py, vec![0.0f32; n * g], &[1, n, g])
    }

    /// One encoder step: `depth` `(n, height, width)`, `proprio`
    /// `(n, n_proprio)` and `state` `(1, n, state_size)` in; the scan latent
    /// `(n, latent_size)`, the yaw errors `(n, 2)` and the next state out.
    fn encode<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        proprio: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (n_proprio, latent, g, [h, w]) = self.sizes();
        let (d, ds) = floats(depth, "depth", &[None, Some(h), Some(w)], true)?;
        let n = ds[0];
        let (p, _) = floats(proprio, "proprio", &[Some(n), Some(n_proprio)], true)?;
        let (s, _) = floats(state, "state", &[Some(1), Some(n), Some(g)], true)?;
        let (l, y, next) = errors::without_gil(py, || {
            tch::no_grad(|| {
                let (out, next) = self.student.encoder.step(
                    &tensor(&d, &ds),
                    &tensor(&p, &[n, n_proprio]),
                    &tensor(&s, &[1, n, g]),
                );
                (to_vec(&out.latent), to_vec(&out.yaw), to_vec(&next))
            })
        });
        Ok((
            array(py, l, &[n, latent])?,
            array(py, y, &[n, 2])?,
            array(py, next, &[1, n, g])?,
        ))
    }

    /// The actor's action means for `obs` `(n, num_obs)` (the encoder's yaw
    /// errors written into it) and `scan_latent` `(n, latent_size)`: what
    /// the exported ONNX actor computes.
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        scan_latent: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (o, os) = floats(obs, "obs", &[None, Some(self.num_obs())], true)?;
        let n = os[0];
        let latent = self.latent_size();
        let (l, _) = floats(scan_latent, "scan_latent", &[Some(n), Some(latent)], true)?;
        let a = errors::without_gil(py, || {
            tch::no_grad(|| {
                to_vec(
                    &self
                        .student
                        .deployed_action(&tensor(&o, &os), &tensor(&l, &[n, latent])),
                )
            })
        });
        array(py, a, &[n, self.student.actor.num_actions as usize])
    }

    /// Writes the actor to `path` and the encoder beside it
    /// (`<stem>_encoder.onnx`) as ONNX, as `tacl export` does.
    fn export_onnx(&self, path: PathBuf) -> PyResult<()> {
        tacl_student::export::write_onnx(
            &self.student,
            &self.teacher,
            &self.config,
            self.source.clone(),
            &path,
        )
        .map_err(errors::train)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyStudent>()?;
    Ok(())
}
