//! PNG line charts for run reports. The font (DejaVu Sans, assets/fonts) is
//! compiled in and registered with plotters once, so charts render the same
//! on any machine.

#![warn(missing_docs)]

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

mod text;

/// A chart could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct PlotError {
    /// The PNG file.
    pub path: String,
    /// What failed.
    pub reason: String,
}

static FONT: Once = Once::new();
const FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Registers the font with plotters (its text layout: anchors, label areas)
/// and returns it for [`text::Bearings`], which draws the glyphs.
fn font() -> ab_glyph::FontRef<'static> {
    FONT.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES)
            .unwrap_or_else(|_| panic!("embedded DejaVu Sans is a valid font"));
    });
    ab_glyph::FontRef::try_from_slice(FONT_BYTES)
        .unwrap_or_else(|_| panic!("embedded DejaVu Sans is a valid font"))
}

/// One line of a chart.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// An interval around the line, drawn as a translucent band in its
    /// colour: (x, low, high), in x order (empty: none).
    pub band: Vec<(f64, f64, f64)>,
    /// The palette entry to draw in (`None`: the series' own index), so
    /// that several lines of one learner share a colour; a series with an
    /// empty label has no legend entry.
    pub colour: Option<usize>,
}

/// A line chart.
#[derive(Clone, Debug)]
pub struct LineChart {
    /// Title.
    pub title: String,
    /// X-axis label.
    pub x_label: String,
    /// Y-axis label.
    pub y_label: String,
    /// Y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Horizontal reference lines (value, label).
    pub h_lines: Vec<(f64, String)>,
    /// The lines.
    pub series: Vec<Series>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Draws `chart` into a `width x height` PNG at `path` (a temporary file,
/// then a rename).
pub fn line_chart(
    chart: &LineChart,
    path: &Path,
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    let font = font();
    let err = |e: String| PlotError {
        path: path.display().to_string(),
        reason: e,
    };
    let tmp = path.with_extension("tmp.png");
    {
        let backend = BitMapBackend::new(&tmp, (width, height));
        let root = text::Bearings::new(backend, font).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let bands = chart
            .series
            .iter()
            .flat_map(|s| s.band.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]));
        let pts = chart
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .chain(bands);
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (x, y) in pts {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        let (y0, y1) = chart
            .y_range
            .unwrap_or((y0, if y1 > y0 { y1 } else { y0 + 1.0 }));
        let mut c = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(e.to_string()))?;
        c.configure_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for (v, label) in &chart.h_lines {
            let style = ShapeStyle::from(&BLACK.mix(0.5)).stroke_width(1);
            c.draw_series(LineSeries::new(vec![(x0, *v), (x1, *v)], style))
                .map_err(|e| err(e.to_string()))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        }
        for (i, s) in chart.series.iter().enumerate() {
            let colour = COLOURS[s.colour.unwrap_or(i) % COLOURS.len()];
            let band: Vec<&(f64, f64, f64)> = s
                .band
                .iter()
                .filter(|b| b.0.is_finite() && b.1.is_finite() && b.2.is_finite())
                .collect();
            if band.len() > 1 {
                // The upper edge left to right, then the lower edge back.
                let outline: Vec<(f64, f64)> = band
                    .iter()
                    .map(|b| (b.0, b.2))
                    .chain(band.iter().rev().map(|b| (b.0, b.1)))
                    .collect();
                c.draw_series(std::iter::once(Polygon::new(
                    outline,
                    colour.mix(0.18).filled(),
                )))
                .map_err(|e| err(e.to_string()))?;
            }
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            let drawn = c
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?;
            if !s.label.is_empty() {
                drawn.label(s.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
            }
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels of `png` that are neither white nor grey (the series' ink),
    /// in the rows and columns of the plot area's middle third.
    fn tinted_pixels(png: &Path) -> usize {
        let img = image::open(png).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        let mut n = 0;
        for y in h / 3..2 * h / 3 {
            for x in w / 3..2 * w / 3 {
                let [r, g, b] = img.get_pixel(x, y).0;
                n += usize::from(r.max(g).max(b) - r.min(g).min(b) > 20);
            }
        }
        n
    }

    #[test]
    fn a_band_is_drawn_around_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let line = Series {
            label: "rate".into(),
            points: vec![(0.0, 0.5), (1.0, 0.5)],
            ..Default::default()
        };
        let chart = |s: Series| LineChart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            y_range: Some((0.0, 1.0)),
            h_lines: vec![],
            series: vec![s],
        };
        let (bare, banded) = (dir.path().join("bare.png"), dir.path().join("band.png"));
        line_chart(&chart(line.clone()), &bare, 300, 200).unwrap();
        let with_band = Series {
            band: vec![(0.0, 0.2, 0.8), (1.0, 0.2, 0.8)],
            ..line
        };
        line_chart(&chart(with_band), &banded, 300, 200).unwrap();
        // The line alone inks a thin stripe; the band fills the middle.
        let (a, b) = (tinted_pixels(&bare), tinted_pixels(&banded));
        assert!(b > 10 * a.max(1), "band {b} pixels against line {a}");
    }
}
