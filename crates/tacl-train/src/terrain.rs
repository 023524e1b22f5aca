//! The terrain of a run: its height map (a preset or a `tacl map` folder),
//! traversability layers, and what the map's generator knows (map-hcl's
//! lanes, map-a's obstacles), with the task samplers built on it.

use std::path::PathBuf;
use std::sync::Arc;

use tacl_tasks::{HardEnergy, RandomFeasibleSampler};
use tacl_terrain::generate::hcl::HclTrajectory;
use tacl_terrain::generate::map_a::MapAObstacle;
use tacl_terrain::{HeightMap, TerrainLayers};

use crate::config::TrainConfig;
use crate::error::{Result, TrainError};

/// The terrain of a run and its layers.
pub struct Terrain {
    /// Heights.
    pub map: Arc<HeightMap>,
    /// Traversability layers.
    pub layers: TerrainLayers,
    /// The map folder, when the map came from one.
    pub dir: Option<PathBuf>,
    /// map-hcl's predefined trajectories (HCL-E), when the map is one.
    pub hcl: Option<Vec<HclTrajectory>>,
    /// map-a's platforms and blocks, when the map is one.
    pub obstacles: Option<Vec<MapAObstacle>>,
}

/// The part of a map folder's `trajectories.json` that map-hcl writes.
#[derive(serde::Deserialize)]
struct HclFile {
    trajectories: Vec<HclTrajectory>,
}

/// The part of a map folder's `trajectories.json` that map-a writes.
#[derive(serde::Deserialize)]
struct MapAFile {
    obstacles: Vec<MapAObstacle>,
}

/// Reads a height map from a map folder (its `heightmap.png` or
/// `heightmap.npy`, as `tacl map` writes it), a `.png` or `.npy` file with
/// its sidecar, or an MJCF scene (`.xml`) with one height-field geom.
pub fn load_heightmap(path: &std::path::Path) -> Result<HeightMap> {
    let file = if path.is_dir() {
        ["heightmap.png", "heightmap.npy"]
            .iter()
            .map(|f| path.join(f))
            .find(|p| p.is_file())
            .ok_or_else(|| {
                TrainError::io(path, "no heightmap.png or heightmap.npy in this folder")
            })?
    } else {
        path.to_path_buf()
    };
    let is_xml = file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml") || e.eq_ignore_ascii_case("mjcf"));
    if is_xml {
        Ok(tacl_sim::mjcf_terrain::heightmap_from_mjcf(&file)?)
    } else {
        Ok(tacl_terrain::io::load(&file)?)
    }
}

/// Builds or reads the map of `cfg`.
pub fn load_terrain(cfg: &TrainConfig) -> Result<Terrain> {
    use tacl_terrain::generate::{hcl, map_a};
    let m = &cfg.map;
    let mut hcl_trajectories = None;
    let mut obstacles = None;
    let (map, dir) = match &m.dir {
        Some(d) => {
            let dir = d.is_dir().then(|| d.clone());
            if let Some(text) = dir
                .as_ref()
                .and_then(|d| std::fs::read_to_string(d.join("trajectories.json")).ok())
            {
                hcl_trajectories = serde_json::from_str::<HclFile>(&text)
                    .ok()
                    .map(|f| f.trajectories);
                obstacles = serde_json::from_str::<MapAFile>(&text)
                    .ok()
                    .map(|f| f.obstacles);
            }
            (load_heightmap(d)?, dir)
        }
        None => match m.preset.as_str() {
            "flat" => {
                let cell = tacl_terrain::generate::CELL_M as f32;
                let nx = (m.flat_size_m[0] / cell).round() as usize;
                let ny = (m.flat_size_m[1] / cell).round() as usize;
                (HeightMap::flat(nx, ny, cell, [0.0, 0.0], 0.0), None)
            }
            "map-a" => {
                let a = map_a::generate(&m.map_a, m.seed)?;
                obstacles = Some(a.obstacles);
                (a.map, None)
            }
            _ => {
                let h = hcl::generate(&m.map_hcl, &m.traversability, m.seed)?;
                hcl_trajectories = Some(h.trajectories);
                (h.map, None)
            }
        },
    };
    let layers = TerrainLayers::compute(&map, &m.traversability)?;
    Ok(Terrain {
        map: Arc::new(map),
        layers,
        dir,
        hcl: hcl_trajectories,
        obstacles,
    })
}

impl Terrain {
    /// The hard energy of trajectories on this map, with `cfg`'s limits.
    pub fn energy(&self, cfg: &TrainConfig) -> Result<HardEnergy> {
        Ok(HardEnergy::new(
            self.map.clone(),
            self.layers.traversable.clone(),
            cfg.tasks.feasibility.clone(),
        )?)
    }

    /// The uniformly random feasible sampler of `cfg` on this map (RandST).
    pub fn random_feasible(&self, cfg: &TrainConfig) -> Result<RandomFeasibleSampler> {
        Ok(RandomFeasibleSampler::new(
            self.energy(cfg)?,
            cfg.tasks.sampler.clone(),
        )?)
    }

    /// The TACL loop of `num_envs` environments on this map (`cvae`: the
    /// paper's model, otherwise the ablation).
    pub fn tacl(
        &self,
        cfg: &TrainConfig,
        cvae: bool,
        num_envs: usize,
    ) -> Result<tacl_curriculum::tacl::Tacl> {
        tacl_curriculum::tacl::Tacl::new(
            cfg.curriculum.clone(),
            self.energy(cfg)?,
            cfg.tasks.sampler.clone(),
            num_envs,
            cvae,
            cfg.seed,
        )
        .map_err(|e| TrainError::config("curriculum", e))
    }
}
