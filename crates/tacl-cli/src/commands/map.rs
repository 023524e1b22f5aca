//! `tacl map`: generate a built-in map, or inspect a user's height map.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use tacl_terrain::generate::hcl::{Family, HclConfig, HclTrajectory};
use tacl_terrain::generate::map_a::{MapAConfig, MapAObstacle};
use tacl_terrain::generate::{hcl, map_a};
use tacl_terrain::io::{self, DEFAULT_VERTICAL_SCALE_M, NpyDtype};
use tacl_terrain::preview::{self, Overlay};
use tacl_terrain::{HeightMap, Preset, TerrainLayers, TraversabilityConfig};

use crate::output::Staging;

/// Arguments of `tacl map`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["preset", "input"])))]
pub struct MapArgs {
    /// Built-in map to generate: map-a or map-hcl.
    #[arg(long)]
    pub preset: Option<String>,
    /// Seed of the generator (test maps: the same preset with another seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Generator configuration (TOML: a [map_a] or [map_hcl] table, and
    /// [traversability]); defaults are the references'.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A height map of your own to inspect: .png or .npy with its sidecar, a
    /// folder `tacl map` wrote, or an MJCF scene (.xml) with one height field.
    #[arg(long, conflicts_with_all = ["seed", "config"])]
    pub input: Option<PathBuf>,
    /// Output folder. With --preset: required. With --input: where preview.png
    /// goes (default: `<input stem>-preview.png` beside the input).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Longest side of preview.png, pixels. Range [16, 20000].
    #[arg(long, default_value_t = 2000)]
    pub preview_px: u32,
    /// With --input: write the loaded heights, in metres as tacl reads them
    /// (MJCF scaling applied), as a float32 `(ny, nx)` .npy with its sidecar
    /// (origin and cell size).
    #[arg(long, requires = "input", value_name = "FILE.npy")]
    pub heights_npy: Option<PathBuf>,
    /// With --input: print the height at world point `X,Y` (metres,
    /// bilinear between samples, as the simulator's lookups); repeatable.
    #[arg(long, requires = "input", value_name = "X,Y")]
    pub at: Vec<String>,
}

/// The optional generator configuration file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapConfigFile {
    /// `map-a` generator settings.
    #[serde(default)]
    pub map_a: MapAConfig,
    /// `map-hcl` generator settings.
    #[serde(default)]
    pub map_hcl: HclConfig,
    /// Waypoint traversability rule.
    #[serde(default)]
    pub traversability: TraversabilityConfig,
}

impl MapConfigFile {
    /// Reads and validates a configuration file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let cfg: Self = toml::from_str(&text).map_err(|e| {
            let at = tacl_train::config::toml_location(&text, &e);
            anyhow::anyhow!("{}: {at}: {}", path.display(), e.message())
        })?;
        cfg.map_a
            .validate()
            .with_context(|| path.display().to_string())?;
        cfg.map_hcl
            .validate()
            .with_context(|| path.display().to_string())?;
        cfg.traversability
            .validate()
            .with_context(|| path.display().to_string())?;
        Ok(cfg)
    }
}

/// Summary written as `map.json` and printed.
#[derive(Debug, Serialize)]
pub struct MapSummary {
    /// Preset name, or the input file.
    pub source: String,
    /// Generator seed (presets only).
    pub seed: Option<u64>,
    /// Samples along x and y.
    pub samples: [usize; 2],
    /// Grid spacing, m.
    pub cell_m: f32,
    /// World position of sample (0, 0), m.
    pub origin_m: [f32; 2],
    /// Covered area, m.
    pub extent_m: [f32; 2],
    /// Lowest and highest height, m.
    pub height_range_m: [f32; 2],
    /// Fraction of cells where a waypoint may be placed.
    pub traversable_fraction: f64,
    /// Fraction of cells beside a cliff.
    pub cliff_edge_fraction: f64,
    /// Fraction of cells in a pit.
    pub pit_fraction: f64,
}

impl MapSummary {
    fn new(source: String, seed: Option<u64>, map: &HeightMap, layers: &TerrainLayers) -> Self {
        let (lo, hi) = map.range_m();
        Self {
            source,
            seed,
            samples: [map.nx(), map.ny()],
            cell_m: map.cell_m(),
            origin_m: map.origin_m(),
            extent_m: map.extent_m(),
            height_range_m: [lo, hi],
            traversable_fraction: layers.traversable.fraction(),
            cliff_edge_fraction: layers.cliff_edges.fraction(),
            pit_fraction: layers.pits.fraction(),
        }
    }

    fn print(&self) {
        println!("map          {}", self.source);
        if let Some(s) = self.seed {
            println!("seed         {s}");
        }
        println!(
            "size         {} x {} samples at {} m = {:.2} m x {:.2} m, origin ({}, {}) m",
            self.samples[0],
            self.samples[1],
            self.cell_m,
            self.extent_m[0],
            self.extent_m[1],
            self.origin_m[0],
            self.origin_m[1]
        );
        println!(
            "heights      {:.3} m .. {:.3} m",
            self.height_range_m[0], self.height_range_m[1]
        );
        println!(
            "traversable  {:.1} % (cliff edges {:.1} %, pits {:.1} %)",
            100.0 * self.traversable_fraction,
            100.0 * self.cliff_edge_fraction,
            100.0 * self.pit_fraction
        );
    }
}

#[derive(Serialize)]
struct MapATrajectories<'a> {
    preset: &'static str,
    seed: u64,
    config: &'a MapAConfig,
    obstacles: &'a [MapAObstacle],
}

#[derive(Serialize)]
struct HclTrajectories<'a> {
    preset: &'static str,
    seed: u64,
    config: &'a HclConfig,
    sub_terrain_size_m: [f32; 2],
    trajectories: &'a [HclTrajectory],
}

/// Colour of a family's trajectories in previews.
pub fn family_colour(f: Family) -> [u8; 3] {
    match f {
        Family::Parkour => [255, 140, 0],
        Family::Hurdle => [230, 30, 60],
        Family::Step => [255, 255, 255],
        Family::Gap => [0, 220, 255],
    }
}

/// What a generated preset leaves behind, for the report.
pub struct Generated {
    /// Summary as in map.json.
    pub summary: MapSummary,
    /// Folder written.
    pub out: PathBuf,
}

/// Generates `preset` into `out` (all files or none).
pub fn generate_preset(
    preset: Preset,
    seed: u64,
    cfg: &MapConfigFile,
    out: &Path,
    preview_px: u32,
) -> Result<Generated> {
    let staging = Staging::new(out)?;
    let (map, trajectories_json, overlay) = match preset {
        Preset::MapA => {
            let a = map_a::generate(&cfg.map_a, seed)?;
            let json = serde_json::to_string_pretty(&MapATrajectories {
                preset: preset.name(),
                seed,
                config: &cfg.map_a,
                obstacles: &a.obstacles,
            })?;
            let overlay = Overlay {
                paths: vec![],
                dots: a
                    .obstacles
                    .iter()
                    .map(|o| (o.centre_m, [255, 255, 255], 3))
                    .collect(),
            };
            (a.map, json, overlay)
        }
        Preset::MapHcl => {
            let h = hcl::generate(&cfg.map_hcl, &cfg.traversability, seed)?;
            let json = serde_json::to_string_pretty(&HclTrajectories {
                preset: preset.name(),
                seed,
                config: &cfg.map_hcl,
                sub_terrain_size_m: [18.0, 4.0],
                trajectories: &h.trajectories,
            })?;
            let mut overlay = Overlay::default();
            for t in &h.trajectories {
                let colour = family_colour(t.family);
                overlay.paths.push((t.path_m(), colour));
                overlay
                    .dots
                    .extend(t.waypoints_m.iter().map(|&p| (p, colour, 2)));
            }
            (h.map, json, overlay)
        }
    };
    let layers = TerrainLayers::compute(&map, &cfg.traversability)?;
    // The .npy first: the PNG's sidecar (written second, same name) adds the
    // integer scale to the grid fields, and serves both files.
    io::save_npy(
        &map,
        &staging.path("heightmap.npy"),
        NpyDtype::F32,
        DEFAULT_VERTICAL_SCALE_M,
    )?;
    io::save_png16(
        &map,
        &staging.path("heightmap.png"),
        DEFAULT_VERTICAL_SCALE_M,
    )?;
    std::fs::write(staging.path("trajectories.json"), trajectories_json)?;
    let img = preview::render(&map, &overlay, preview_px);
    preview::save_rgb_png(&img, &staging.path("preview.png"))?;
    let summary = MapSummary::new(preset.name().to_string(), Some(seed), &map, &layers);
    std::fs::write(
        staging.path("map.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    let out = staging.commit()?;
    Ok(Generated { summary, out })
}

/// Runs `tacl map`.
pub fn run(args: &MapArgs) -> Result<()> {
    anyhow::ensure!(
        (16..=20_000).contains(&args.preview_px),
        "--preview-px {} is outside the range [16, 20000]",
        args.preview_px
    );
    if let Some(input) = &args.input {
        let map = tacl_train::terrain::load_heightmap(input)?;
        // Every argument is checked before anything is written.
        let points = args
            .at
            .iter()
            .map(|p| world_point(p, &map))
            .collect::<Result<Vec<_>>>()?;
        if let Some(npy) = &args.heights_npy {
            anyhow::ensure!(
                npy.extension().is_some_and(|e| e == "npy"),
                "--heights-npy {}: the file name must end in .npy",
                npy.display()
            );
        }
        let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default())?;
        let preview_path = match &args.out {
            Some(dir) => {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("{}: cannot create folder", dir.display()))?;
                dir.join("preview.png")
            }
            None => {
                let stem = input.file_stem().and_then(|s| s.to_str()).unwrap_or("map");
                input.with_file_name(format!("{stem}-preview.png"))
            }
        };
        let img = preview::render(&map, &Overlay::default(), args.preview_px);
        preview::save_rgb_png(&img, &preview_path)?;
        MapSummary::new(input.display().to_string(), None, &map, &layers).print();
        println!("preview      {}", preview_path.display());
        if let Some(npy) = &args.heights_npy {
            io::save_npy(&map, npy, NpyDtype::F32, DEFAULT_VERTICAL_SCALE_M)?;
            println!("heights      {} (and its sidecar)", npy.display());
        }
        for [x, y] in points {
            println!("height at ({x}, {y}) m: {:.4} m", map.sample_bilinear(x, y));
        }
        return Ok(());
    }
    let preset: Preset = args.preset.as_deref().unwrap_or_default().parse()?;
    let Some(out) = &args.out else {
        bail!("--out <dir> is required with --preset");
    };
    let cfg = match &args.config {
        Some(p) => MapConfigFile::load(p)?,
        None => MapConfigFile::default(),
    };
    let g = generate_preset(preset, args.seed, &cfg, out, args.preview_px)?;
    g.summary.print();
    println!("written      {}", g.out.display());
    Ok(())
}

/// Parses `--at X,Y` and refuses a point off the map, naming its extent.
fn world_point(text: &str, map: &HeightMap) -> Result<[f32; 2]> {
    let parsed: Option<Vec<f32>> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>().ok().filter(|v| v.is_finite()))
        .collect();
    let Some([x, y]) = parsed.as_deref().and_then(|v| <[f32; 2]>::try_from(v).ok()) else {
        bail!("--at {text}: expected two finite numbers `X,Y` in metres");
    };
    if !map.contains(x, y) {
        let ([ox, oy], [ex, ey]) = (map.origin_m(), map.extent_m());
        bail!(
            "--at {text}: the point is off the map, which covers x [{ox}, {}] m, y [{oy}, {}] m",
            ox + ex,
            oy + ey
        );
    }
    Ok([x, y])
}
