//! `tacl descriptors`: the transition descriptors of given trajectories as
//! PNGs, to check them against the map's preview.

use std::path::PathBuf;

use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, SegmentRef, describe};

/// Arguments of `tacl descriptors`.
#[derive(clap::Args, Debug)]
pub struct DescriptorsArgs {
    /// Map folder written by `tacl map` (or a height-map file with its sidecar).
    #[arg(long)]
    pub map: PathBuf,
    /// Trajectory file (JSON, as `tacl map` writes).
    #[arg(long)]
    pub trajectories: PathBuf,
    /// Output folder: one PNG per segment, `traj<id>_seg<i>.png`.
    #[arg(long)]
    pub out: PathBuf,
    /// At most this many trajectories.
    #[arg(long, default_value_t = 20)]
    pub limit: usize,
    /// Pixels per patch cell.
    #[arg(long, default_value_t = 12)]
    pub scale: u32,
}

/// Runs `tacl descriptors`.
pub fn run(a: &DescriptorsArgs) -> Result<()> {
    let map = tacl_train::terrain::load_heightmap(&a.map)?;
    let trajs = tacl_tasks::io::load(&a.trajectories)?;
    let where_ = a.trajectories.display();
    if let Some((first, k, id)) = tacl_tasks::io::duplicate_id(&trajs) {
        anyhow::bail!(
            "{where_}: trajectories {first} and {k} have the same id {id} (their images would \
             overwrite each other)"
        );
    }
    let ([x0, y0], [ex, ey]) = (map.origin_m(), map.extent_m());
    for (k, t) in trajs.iter().enumerate() {
        if let Some(i) = t.waypoints_m.iter().position(|p| !map.contains(p[0], p[1])) {
            let p = t.waypoints_m[i];
            anyhow::bail!(
                "{where_}: trajectory {k}: waypoint {i} ({}, {}) m is off the map, which spans \
                 x [{x0}, {}] and y [{y0}, {}] m",
                p[0],
                p[1],
                x0 + ex,
                y0 + ey
            );
        }
    }
    let cfg = DescriptorConfig::default();
    let segs: Vec<(u64, usize, SegmentRef)> = trajs
        .iter()
        .take(a.limit)
        .flat_map(|t| (0..t.num_segments()).map(move |i| (t.id, i, SegmentRef::of(t, i))))
        .collect();
    let refs: Vec<SegmentRef> = segs.iter().map(|s| s.2).collect();
    let mut b = DescriptorBatch::new(cfg.cells());
    describe(&map, &cfg, &refs, &mut b);
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let (rows, cols, s) = (cfg.rows as u32, cfg.cols as u32, a.scale.max(1));
    let gap = 4;
    let panel_w = cols * s;
    for (k, (id, i, _)) in segs.iter().enumerate() {
        // Four panels left to right: H_p, M_p, H_c, M_c; row 0 (the segment's
        // start) at the bottom, so the patch reads in the direction of travel.
        let mut img = RgbImage::from_pixel(4 * panel_w + 3 * gap, rows * s, Rgb([255, 255, 255]));
        let cells = cfg.cells();
        let parts = [&b.h_p, &b.m_p, &b.h_c, &b.m_c];
        for (p, part) in parts.iter().enumerate() {
            let v = &part[k * cells..(k + 1) * cells];
            for r in 0..rows {
                for c in 0..cols {
                    let x = v[(r * cols + c) as usize];
                    let col = if p % 2 == 1 {
                        let g = (x * 255.0) as u8;
                        [g, g, g]
                    } else {
                        let t = ((x + 0.6) / 1.2).clamp(0.0, 1.0) as f64;
                        let c = colorous::VIRIDIS.eval_continuous(t);
                        [c.r, c.g, c.b]
                    };
                    for dy in 0..s {
                        for dx in 0..s {
                            // Columns run to the left of the direction: draw
                            // column 0 on the right.
                            let px = p as u32 * (panel_w + gap) + (cols - 1 - c) * s + dx;
                            let py = (rows - 1 - r) * s + dy;
                            img.put_pixel(px, py, Rgb(col));
                        }
                    }
                }
            }
        }
        let path = a.out.join(format!("traj{id}_seg{i}.png"));
        tacl_terrain::preview::save_rgb_png(&img, &path)?;
    }
    println!(
        "{} segments of {} trajectories -> {} (panels: H_p, M_p, H_c, M_c; heights -0.6..0.6 m viridis; yaw per segment below)",
        segs.len(),
        trajs.len().min(a.limit),
        a.out.display()
    );
    for (k, (id, i, _)) in segs.iter().enumerate() {
        println!(
            "traj {id} segment {i}: relative yaw {:+.1} deg",
            b.yaw[k].to_degrees()
        );
    }
    Ok(())
}
