//! Text drawn into a frame (run, iteration, trial, time, command, outcome):
//! DejaVu Sans (embedded, as in tacl-plot) rasterised by ab_glyph, white on a
//! dark band so it reads over any terrain.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Draws `lines` at the top left of an RGB frame (`width` pixels a row, top
/// row first), `px` pixels high each.
pub fn draw_lines(rgb: &mut [u8], width: usize, lines: &[String], px: f32) {
    let font = FontRef::try_from_slice(FONT).expect("the embedded font parses");
    let scaled = font.as_scaled(PxScale::from(px));
    let height = rgb.len() / (3 * width);
    let line_h = (px * 1.2).ceil() as usize;
    let band_h = (line_h * lines.len() + 6).min(height);
    let band_w = lines
        .iter()
        .map(|l| {
            l.chars()
                .map(|c| scaled.h_advance(font.glyph_id(c)))
                .sum::<f32>()
        })
        .fold(0.0f32, f32::max)
        .ceil() as usize
        + 12;
    // Darken the band behind the text.
    for y in 0..band_h {
        for x in 0..band_w.min(width) {
            for v in &mut rgb[(y * width + x) * 3..(y * width + x) * 3 + 3] {
                *v /= 3;
            }
        }
    }
    for (k, line) in lines.iter().enumerate() {
        let mut x = 6.0;
        let baseline = 3.0 + (k * line_h) as f32 + scaled.ascent();
        for c in line.chars() {
            let id = font.glyph_id(c);
            let glyph = id.with_scale_and_position(PxScale::from(px), point(x, baseline));
            x += scaled.h_advance(id);
            let Some(outline) = font.outline_glyph(glyph) else {
                continue;
            };
            let b = outline.px_bounds();
            outline.draw(|gx, gy, cov| {
                let (px_x, px_y) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
                if px_x < 0 || px_y < 0 || px_x as usize >= width || px_y as usize >= height {
                    return;
                }
                let i = (px_y as usize * width + px_x as usize) * 3;
                for v in &mut rgb[i..i + 3] {
                    *v = (*v as f32 * (1.0 - cov) + 255.0 * cov) as u8;
                }
            });
        }
    }
}

/// Draws a depth frame (`w x h` values normalised to [-0.5, 0.5], row 0 at
/// the top) into the bottom-right corner of an RGB frame of `width x
/// height`, grey from white (near) to black (the far plane), scaled by a
/// whole factor to about a quarter of the frame's width (the nearest), with a white
/// border.
pub fn draw_depth_inset(
    rgb: &mut [u8],
    width: usize,
    height: usize,
    depth: &[f32],
    w: usize,
    h: usize,
) {
    if w == 0 || h == 0 || depth.len() < w * h {
        return;
    }
    let k = ((width / 4) as f64 / w as f64).round().max(1.0) as usize;
    let (iw, ih) = (w * k, h * k);
    if iw + 4 > width || ih + 4 > height {
        return;
    }
    let (x0, y0) = (width - iw - 2, height - ih - 2);
    for y in y0 - 1..=y0 + ih {
        for x in x0 - 1..=x0 + iw {
            let inside = (x0..x0 + iw).contains(&x) && (y0..y0 + ih).contains(&y);
            let v = if inside {
                let d = depth[((y - y0) / k) * w + (x - x0) / k];
                (255.0 * (0.5 - d).clamp(0.0, 1.0)) as u8
            } else {
                255
            };
            rgb[(y * width + x) * 3..(y * width + x) * 3 + 3].fill(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_lights_pixels_in_its_band_only() {
        let (w, h) = (200, 100);
        let mut rgb = vec![90u8; w * h * 3];
        draw_lines(&mut rgb, w, &["iteration 1500".into()], 14.0);
        let px = |x: usize, y: usize| rgb[(y * w + x) * 3];
        let bright = (0..20).flat_map(|y| (0..120).map(move |x| (x, y)));
        assert!(bright.filter(|&(x, y)| px(x, y) > 200).count() > 30);
        assert_eq!(px(150, 80), 90, "below the band the frame is untouched");
        assert_eq!(px(2, 2), 30, "the band is darkened");
    }

    #[test]
    fn the_depth_inset_sits_bottom_right_near_white_far_black() {
        let (w, h) = (400usize, 300usize);
        let mut rgb = vec![100u8; w * h * 3];
        // 4 x 2: the left half at the lens (-0.5), the right at the far plane.
        let depth = [-0.5f32, -0.5, 0.5, 0.5, -0.5, -0.5, 0.5, 0.5];
        super::draw_depth_inset(&mut rgb, w, h, &depth, 4, 2);
        let px = |x: usize, y: usize| rgb[(y * w + x) * 3];
        // Scale 400 / 4 / 4 = 25: 100 x 50 pixels ending 2 from the corner.
        assert_eq!(px(w - 3 - 80, h - 3), 255, "near is white");
        assert_eq!(px(w - 3, h - 3), 0, "far is black");
        assert_eq!(px(10, 10), 100, "the rest untouched");
        assert_eq!(px(w - 2 - 100 - 1, h - 3), 255, "border");
        assert_eq!(px(w - 2 - 100 - 2, h - 3), 100);
    }
}
