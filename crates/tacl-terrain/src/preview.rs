//! Shaded-relief previews of height maps with waypoints drawn on top.
//!
//! Colour is height (viridis from the lowest to the highest cell), brightness is
//! a hill shade lit from the north-west, and the image is north-up: world +x
//! to the right, +y up.

use std::io::Write;
use std::path::Path;

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;
use crate::io::write_atomic;

/// What to draw over the relief, in world metres.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// Polylines (waypoint trajectories) with their colour.
    pub paths: Vec<(Vec<[f32; 2]>, [u8; 3])>,
    /// Dots (waypoints, spawn points, platform centres): position, colour, radius in pixels.
    pub dots: Vec<([f32; 2], [u8; 3], i32)>,
}

/// Renders `map` with `overlay`, scaled so the longer side is `max_side_px`
/// pixels (small maps are enlarged at most 4 times).
pub fn render(map: &HeightMap, overlay: &Overlay, max_side_px: u32) -> RgbImage {
    let (nx, ny) = (map.nx(), map.ny());
    let (lo, hi) = map.range_m();
    let span = (hi - lo).max(1e-6);
    let cell = map.cell_m();
    let light = {
        let l = [-1.0f32, 1.0, 1.2];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let mut full = RgbImage::new(nx as u32, ny as u32);
    for iy in 0..ny {
        for ix in 0..nx {
            let h = map.at(ix, iy);
            let dzdx = (map.at((ix + 1).min(nx - 1), iy) - map.at(ix.saturating_sub(1), iy))
                / (2.0 * cell);
            let dzdy = (map.at(ix, (iy + 1).min(ny - 1)) - map.at(ix, iy.saturating_sub(1)))
                / (2.0 * cell);
            let norm = (dzdx * dzdx + dzdy * dzdy + 1.0).sqrt();
            let lambert = (-dzdx * light[0] - dzdy * light[1] + light[2]) / norm;
            let shade = (0.45 + 0.55 * lambert.max(0.0) / light[2]).clamp(0.0, 1.35);
            let c = colorous::VIRIDIS.eval_continuous(((h - lo) / span) as f64);
            let px = |v: u8| (v as f32 * shade).min(255.0) as u8;
            full.put_pixel(
                ix as u32,
                (ny - 1 - iy) as u32,
                Rgb([px(c.r), px(c.g), px(c.b)]),
            );
        }
    }
    let scale = (max_side_px as f32 / nx.max(ny) as f32).min(4.0);
    let mut img = if scale != 1.0 {
        let (w, h) = (
            ((nx as f32 * scale).round() as u32).max(1),
            ((ny as f32 * scale).round() as u32).max(1),
        );
        image::imageops::resize(&full, w, h, image::imageops::FilterType::Triangle)
    } else {
        full
    };
    let (sx, sy) = (
        img.width() as f32 / nx as f32,
        img.height() as f32 / ny as f32,
    );
    let [ox, oy] = map.origin_m();
    let to_px = |p: [f32; 2]| {
        let gx = (p[0] - ox) / cell;
        let gy = (p[1] - oy) / cell;
        ((gx + 0.5) * sx, (ny as f32 - 0.5 - gy) * sy)
    };
    for (path, colour) in &overlay.paths {
        for w in path.windows(2) {
            draw_line_segment_mut(&mut img, to_px(w[0]), to_px(w[1]), Rgb(*colour));
        }
    }
    for (p, colour, r) in &overlay.dots {
        let (x, y) = to_px(*p);
        draw_filled_circle_mut(
            &mut img,
            (x.round() as i32, y.round() as i32),
            *r,
            Rgb(*colour),
        );
    }
    img
}

/// Writes an RGB image as PNG, atomically.
pub fn save_rgb_png(img: &RgbImage, path: &Path) -> Result<()> {
    let mut encoded = std::io::Cursor::new(Vec::new());
    img.write_to(&mut encoded, image::ImageFormat::Png)
        .map_err(|e| TerrainError::format(path, format!("PNG encoding failed: {e}")))?;
    write_atomic(path, |w| w.write_all(encoded.get_ref()))
}
