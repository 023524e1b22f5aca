//! Height maps, the run's terrain (generators and traversability), `E_hard`
//! and the RandST sampler.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tacl_tasks::{HardEnergy, RandomFeasibleSampler, Trajectory};
use tacl_terrain::HeightMap;
use tacl_terrain::layers::{Mask, TerrainLayers};
use tacl_train::TrainConfig;
use tacl_train::terrain::Terrain;

use crate::arrays::{array, floats, waypoint_array, waypoints};
use crate::errors;

/// A height map: float32 heights in metres on square cells, row `iy` along
/// world y, column `ix` along world x (`heights[iy, ix]`), cell (0, 0) at
/// `origin_m`.
#[pyclass(name = "HeightMap", module = "tacl", frozen)]
pub struct PyHeightMap {
    pub map: Arc<HeightMap>,
}

#[pymethods]
impl PyHeightMap {
    /// `heights` of shape `(ny, nx)` (float32 or float64, finite), `cell_m`
    /// the cell size, `origin_m` the world position of `heights[0, 0]`.
    #[new]
    #[pyo3(signature = (heights, cell_m = 0.05, origin_m = (0.0, 0.0)))]
    fn new(heights: &Bound<'_, PyAny>, cell_m: f32, origin_m: (f32, f32)) -> PyResult<Self> {
        let (v, s) = floats(heights, "heights", &[None, None], false)?;
        let map = HeightMap::new("heights", s[1], s[0], cell_m, [origin_m.0, origin_m.1], v)
            .map_err(errors::terrain)?;
        Ok(Self { map: Arc::new(map) })
    }

    /// Reads a map: a `.png` or `.npy` file with its sidecar, a folder written
    /// by `tacl map`, or an MJCF scene with one height field.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        if !path.exists() {
            return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                "{}: no such file or folder",
                path.display()
            )));
        }
        let map = tacl_train::terrain::load_heightmap(&path).map_err(errors::train)?;
        Ok(Self { map: Arc::new(map) })
    }

    /// Writes the map with its sidecar: 16-bit PNG (`.png`, quantised to
    /// `vertical_scale_m`) or float32 NPY (`.npy`).
    #[pyo3(signature = (path, vertical_scale_m = 0.005))]
    fn save(&self, path: PathBuf, vertical_scale_m: f64) -> PyResult<()> {
        use tacl_terrain::io;
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        match ext.to_ascii_lowercase().as_str() {
            "png" => io::save_png16(&self.map, &path, vertical_scale_m),
            "npy" => io::save_npy(&self.map, &path, io::NpyDtype::F32, vertical_scale_m),
            _ => {
                return Err(errors::value(format!(
                    "{}: expected a .png or .npy file name",
                    path.display()
                )));
            }
        }
        .map(|_| ())
        .map_err(errors::terrain)
    }

    /// Heights, `(ny, nx)` float32 (a copy).
    #[getter]
    fn heights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(
            py,
            self.map.heights_m().to_vec(),
            &[self.map.ny(), self.map.nx()],
        )
    }

    /// `(ny, nx)`.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.map.ny(), self.map.nx())
    }

    /// Cell size, m.
    #[getter]
    fn cell_m(&self) -> f32 {
        self.map.cell_m()
    }

    /// World position of `heights[0, 0]`, m.
    #[getter]
    fn origin_m(&self) -> (f32, f32) {
        let o = self.map.origin_m();
        (o[0], o[1])
    }

    /// Extent along x and y, m.
    #[getter]
    fn extent_m(&self) -> (f32, f32) {
        let e = self.map.extent_m();
        (e[0], e[1])
    }

    /// Bilinear height at world `(x_m, y_m)` (clamped to the map).
    fn sample(&self, x_m: f32, y_m: f32) -> f32 {
        self.map.sample_bilinear(x_m, y_m)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.map == other.map
    }

    fn __repr__(&self) -> String {
        let (lo, hi) = self.map.range_m();
        format!(
            "HeightMap({} x {} cells of {} m, origin {:?}, heights {lo:.3} to {hi:.3} m)",
            self.map.ny(),
            self.map.nx(),
            self.map.cell_m(),
            self.map.origin_m()
        )
    }
}

fn mask_array<'py>(py: Python<'py>, m: &Mask) -> PyResult<Bound<'py, PyAny>> {
    array(py, m.cells().to_vec(), &[m.ny(), m.nx()])
}

/// A run's terrain: the map of the configuration's `[map]` table (or `map`
/// itself) with its traversability layers and `E_hard`.
#[pyclass(name = "Terrain", module = "tacl", frozen)]
pub struct PyTerrain {
    pub terrain: Terrain,
    pub cfg: TrainConfig,
    pub energy: HardEnergy,
}

impl PyTerrain {
    /// The terrain of `cfg`, or `map` with `cfg`'s traversability rule.
    pub fn build(cfg: TrainConfig, map: Option<Arc<HeightMap>>) -> PyResult<Self> {
        let terrain = match map {
            None => tacl_train::terrain::load_terrain(&cfg).map_err(errors::train)?,
            Some(map) => Terrain {
                layers: TerrainLayers::compute(&map, &cfg.map.traversability)
                    .map_err(errors::terrain)?,
                map,
                dir: None,
                hcl: None,
                obstacles: None,
            },
        };
        let energy = terrain.energy(&cfg).map_err(errors::train)?;
        Ok(Self {
            terrain,
            cfg,
            energy,
        })
    }

    /// A trajectory from Python waypoints, checked against the map.
    pub fn trajectory(&self, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Trajectory> {
        let t = Trajectory {
            id: 0,
            waypoints_m: waypoints(obj, name)?,
            level: None,
        };
        t.check_on(&self.terrain.map)
            .map_err(|e| errors::value(format!("{name}: {e}")))?;
        Ok(t)
    }
}

#[pymethods]
impl PyTerrain {
    /// `config`: `None`, a dict, TOML text or a path (its `[map]` and
    /// `[tasks]` tables are read); `map`: a HeightMap to use instead of the
    /// configuration's map.
    #[new]
    #[pyo3(signature = (config = None, map = None))]
    fn new(
        config: Option<&Bound<'_, PyAny>>,
        map: Option<PyRef<'_, PyHeightMap>>,
    ) -> PyResult<Self> {
        Self::build(crate::config::read(config)?, map.map(|m| m.map.clone()))
    }

    /// The height map.
    #[getter]
    fn map(&self) -> PyHeightMap {
        PyHeightMap {
            map: self.terrain.map.clone(),
        }
    }

    /// Cells where a waypoint may lie, `(ny, nx)` bool.
    #[getter]
    fn traversable<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        mask_array(py, &self.terrain.layers.traversable)
    }

    /// Cliff edges, `(ny, nx)` bool.
    #[getter]
    fn cliff_edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        mask_array(py, &self.terrain.layers.cliff_edges)
    }

    /// Pits, `(ny, nx)` bool.
    #[getter]
    fn pits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        mask_array(py, &self.terrain.layers.pits)
    }

    /// `E_hard` of a trajectory (waypoints `(n, 2)`, m): 0 when feasible.
    fn hard_energy(&self, waypoints: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(self
            .energy
            .energy(&self.trajectory(waypoints, "waypoints")?))
    }

    /// Whether a trajectory is feasible (`E_hard` = 0).
    fn is_feasible(&self, waypoints: &Bound<'_, PyAny>) -> PyResult<bool> {
        Ok(self
            .energy
            .is_feasible(&self.trajectory(waypoints, "waypoints")?))
    }

    /// RandST's sampler of uniformly random feasible trajectories on this
    /// terrain (`[tasks.sampler]` of the configuration), seeded.
    #[pyo3(signature = (seed = None))]
    fn random_sampler(&self, seed: Option<u64>) -> PyResult<PySampler> {
        let s = self
            .terrain
            .random_feasible(&self.cfg)
            .map_err(errors::train)?;
        Ok(PySampler {
            sampler: s,
            rng: ChaCha8Rng::seed_from_u64(seed.unwrap_or(self.cfg.seed)),
        })
    }

    /// map-hcl's lanes (HCL-E's trajectories): a list of dicts with
    /// `family`, `level`, `instance` and `waypoints_m`; empty for other maps.
    fn lanes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let json = py.import("json")?;
        let mut out = Vec::new();
        for t in self.terrain.hcl.iter().flatten() {
            let text = serde_json::to_string(t).map_err(errors::value)?;
            out.push(json.call_method1("loads", (text,))?);
        }
        Ok(out)
    }
}

/// Uniformly random feasible trajectories (RandST), from a seeded ChaCha8
/// generator: the same seed gives the same trajectories as in Rust.
#[pyclass(name = "RandomFeasibleSampler", module = "tacl", unsendable)]
pub struct PySampler {
    sampler: RandomFeasibleSampler,
    rng: ChaCha8Rng,
}

#[pymethods]
impl PySampler {
    /// One trajectory's waypoints, `(n, 2)` float32, m.
    fn sample<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = self.sampler.sample(&mut self.rng).map_err(errors::value)?;
        waypoint_array(py, &t.waypoints_m)
    }

    /// `n` trajectories, `(n, waypoints, 2)` float32.
    fn sample_batch<'py>(&mut self, py: Python<'py>, n: usize) -> PyResult<Bound<'py, PyAny>> {
        let mut v: Vec<f32> = Vec::new();
        let mut w = 0;
        for _ in 0..n {
            let t = self.sampler.sample(&mut self.rng).map_err(errors::value)?;
            w = t.waypoints_m.len();
            v.extend(t.waypoints_m.iter().flatten());
        }
        array(py, v, &[n, w, 2])
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHeightMap>()?;
    m.add_class::<PyTerrain>()?;
    m.add_class::<PySampler>()?;
    Ok(())
}
