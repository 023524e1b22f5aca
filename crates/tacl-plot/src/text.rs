//! Text drawn with its glyphs' side bearings. plotters 0.3.7 draws each
//! glyph's ink box at the pen position, dropping the left side bearing, so
//! narrow letters run into the one before ("tacl" reads "tad").
//! [`Bearings`] wraps a backend and draws text itself, placing every glyph
//! where the font puts it; everything else passes through unchanged.

use ab_glyph::{Font, FontRef, ScaleFont, point};
use plotters::prelude::DrawingBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

/// A backend whose text keeps its side bearings.
pub(crate) struct Bearings<B> {
    inner: B,
    font: FontRef<'static>,
    /// Coverage of the text being drawn, reused between calls.
    pixels: Vec<(i32, i32, f32)>,
}

impl<B> Bearings<B> {
    /// Wraps `inner`; all text is drawn in `font`.
    pub(crate) fn new(inner: B, font: FontRef<'static>) -> Self {
        Self {
            inner,
            font,
            pixels: Vec::new(),
        }
    }

    /// The coverage of `text` at `size` px, relative to the pen's start,
    /// with plotters' vertical placement (the ink's top at `size / 2` below
    /// the baseline offset it uses), so only the horizontal layout changes.
    fn rasterise(&mut self, text: &str, size: f32) {
        self.pixels.clear();
        let font = self.font.as_scaled(size);
        let mut pen = 0.0f32;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += font.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(size, point(pen, 0.0));
            if let Some(outline) = font.outline_glyph(glyph) {
                let ink = outline.px_bounds();
                let x0 = ink.min.x.floor() as i32;
                let y0 = (size / 2.0 + ink.min.y) as i32;
                let pixels = &mut self.pixels;
                outline.draw(|x, y, a| pixels.push((x0 + x as i32, y0 + y as i32, a)));
            }
            pen += font.h_advance(id);
        }
    }
}

impl<B: DrawingBackend> DrawingBackend for Bearings<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    /// As plotters' own: the layout box (advances and kerning) anchors the
    /// text and the transform rotates it; only the glyphs' placement differs.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => min_x - max_x,
            HPos::Center => (min_x - max_x) / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => (min_y - max_y) / 2,
            VPos::Bottom => min_y - max_y,
        };
        self.rasterise(text, style.size() as f32);
        let trans = style.transform();
        let (w, h) = self.inner.get_size();
        let pixels = std::mem::take(&mut self.pixels);
        let mut result = Ok(());
        for &(x, y, a) in &pixels {
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                let ink = BackendColor {
                    alpha: color.alpha * f64::from(a),
                    rgb: color.rgb,
                };
                result = self.inner.draw_pixel((x, y), ink);
                if result.is_err() {
                    break;
                }
            }
        }
        self.pixels = pixels;
        result
    }
}

#[cfg(test)]
mod tests {
    use plotters::prelude::*;

    use super::Bearings;

    /// The runs of inked columns of `text` drawn at 14 px, with or without
    /// the fix.
    fn ink_runs(text: &str, fixed: bool) -> usize {
        let font = crate::font();
        let (w, h) = (80u32, 30u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let style = ("sans-serif", 14).into_font().color(&BLACK);
            let backend = BitMapBackend::with_buffer(&mut buf, (w, h));
            if fixed {
                let root = Bearings::new(backend, font).into_drawing_area();
                root.draw_text(text, &style, (4, 4)).unwrap();
                root.present().unwrap();
            } else {
                let root = backend.into_drawing_area();
                root.draw_text(text, &style, (4, 4)).unwrap();
                root.present().unwrap();
            }
        }
        let inked = |x: u32| (0..h).any(|y| buf[((y * w + x) * 3) as usize] < 160);
        (0..w)
            .map(inked)
            .collect::<Vec<_>>()
            .windows(2)
            .filter(|p| p[1] && !p[0])
            .count()
            + usize::from(inked(0))
    }

    #[test]
    fn letters_keep_their_side_bearings() {
        // "c" and "l" stand apart with the fix; plotters alone runs them
        // together (the bug this module works around).
        assert_eq!(ink_runs("cl", true), 2);
        assert_eq!(ink_runs("cl", false), 1);
        assert_eq!(ink_runs("il", true), 2);
    }
}
