//! `tacl demo`: the main job on its embedded default. Until training lands it
//! generates and renders the built-in maps and writes a report.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use tacl_terrain::Preset;

use super::map::{MapConfigFile, generate_preset};

/// Arguments of `tacl demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Output folder for the maps and report.md.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Seed of the built-in maps.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `tacl demo`.
pub fn run(args: &DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)?;
    let cfg = MapConfigFile::default();
    let mut report =
        String::from("# tacl demo report\n\nBuilt-in maps, generated with `tacl demo`.\n\n");
    writeln!(
        report,
        "| map | seed | samples | extent (m) | heights (m) | traversable |"
    )?;
    writeln!(report, "|---|---|---|---|---|---|")?;
    let mut pictures = String::new();
    for preset in Preset::ALL {
        let g = generate_preset(preset, args.seed, &cfg, &args.out.join(preset.name()), 2000)?;
        let s = &g.summary;
        println!(
            "{}: {} x {} samples, heights {:.3}..{:.3} m, traversable {:.1} %",
            preset,
            s.samples[0],
            s.samples[1],
            s.height_range_m[0],
            s.height_range_m[1],
            100.0 * s.traversable_fraction
        );
        writeln!(
            report,
            "| {} | {} | {} x {} | {:.2} x {:.2} | {:.3} .. {:.3} | {:.1} % |",
            preset,
            args.seed,
            s.samples[0],
            s.samples[1],
            s.extent_m[0],
            s.extent_m[1],
            s.height_range_m[0],
            s.height_range_m[1],
            100.0 * s.traversable_fraction
        )?;
        writeln!(
            pictures,
            "\n## {preset}\n\n![{preset}]({}/preview.png)",
            preset.name()
        )?;
    }
    report.push_str(&pictures);
    let path = args.out.join("report.md");
    std::fs::write(&path, report)?;
    println!("report: {}", path.display());
    Ok(())
}
