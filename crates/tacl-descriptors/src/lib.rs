//! Transition context descriptors `xi_i = (H_p, M_p, H_c, M_c, delta_i)` of
//! the paper, batched over many segments.
//!
//! A patch is a `rows x cols` grid laid along its segment: row `r` lies
//! `(r + 0.5) * row_step_m` from the segment's start along its direction,
//! column `c` lies `(c - (cols - 1) / 2) * col_step_m` to its left. Heights
//! are sampled bilinearly and start-referenced (the mean of the first
//! `ref_rows` rows of the `ref_cols` central columns is subtracted); the mask
//! is 1 on the rows within the segment's actual length. Segment 0's previous
//! patch is flat with a zero mask, and its yaw is 0.
//!
//! Storage is structure-of-arrays: every patch of a batch is one contiguous
//! run of `rows * cols` values in one vector per part, which is what the
//! networks read.

#![warn(missing_docs)]

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tacl_tasks::Trajectory;
use tacl_terrain::HeightMap;

/// Patch geometry. The paper leaves it open; the defaults cover the longest
/// default segment (2.0 m) with 0.4 m to spare and 0.8 m across, at a
/// resolution the 2-core sampler can afford (see docs/curriculum.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DescriptorConfig {
    /// Rows along the segment. Range [2, 256].
    pub rows: usize,
    /// Columns across it. Range [1, 256].
    pub cols: usize,
    /// Row spacing, m. Range (0, 1].
    pub row_step_m: f32,
    /// Column spacing, m. Range (0, 1].
    pub col_step_m: f32,
    /// Rows of the start reference. Range [1, rows].
    pub ref_rows: usize,
    /// Central columns of the start reference. Range [1, cols].
    pub ref_cols: usize,
}

impl Default for DescriptorConfig {
    fn default() -> Self {
        Self {
            rows: 16,
            cols: 8,
            row_step_m: 0.15,
            col_step_m: 0.1,
            ref_rows: 2,
            ref_cols: 2,
        }
    }
}

/// A descriptor configuration field out of range.
#[derive(Debug, thiserror::Error)]
#[error("descriptor configuration: field `{field}`: {reason}")]
pub struct DescriptorError {
    /// Field name.
    pub field: String,
    /// What is wrong, with the range.
    pub reason: String,
}

impl DescriptorConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), DescriptorError> {
        let bad = |field: &str, reason: String| {
            Err(DescriptorError {
                field: field.into(),
                reason,
            })
        };
        if !(2..=256).contains(&self.rows) {
            return bad(
                "rows",
                format!("{} is outside the range [2, 256]", self.rows),
            );
        }
        if !(1..=256).contains(&self.cols) {
            return bad(
                "cols",
                format!("{} is outside the range [1, 256]", self.cols),
            );
        }
        for (f, v) in [
            ("row_step_m", self.row_step_m),
            ("col_step_m", self.col_step_m),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return bad(f, format!("{v} is outside the range (0, 1]"));
            }
        }
        if !(1..=self.rows).contains(&self.ref_rows) {
            return bad(
                "ref_rows",
                format!(
                    "{} is outside the range [1, rows = {}]",
                    self.ref_rows, self.rows
                ),
            );
        }
        if !(1..=self.cols).contains(&self.ref_cols) {
            return bad(
                "ref_cols",
                format!(
                    "{} is outside the range [1, cols = {}]",
                    self.ref_cols, self.cols
                ),
            );
        }
        Ok(())
    }

    /// Cells of one patch.
    pub fn cells(&self) -> usize {
        self.rows * self.cols
    }

    /// Patch length along the segment, m.
    pub fn length_m(&self) -> f32 {
        self.rows as f32 * self.row_step_m
    }
}

/// Heading of the segment `a -> b`, rad.
#[inline]
pub fn heading_rad(a: [f32; 2], b: [f32; 2]) -> f32 {
    (b[1] - a[1]).atan2(b[0] - a[0])
}

/// `a` wrapped to `[-pi, pi]`.
#[inline]
pub fn wrap_rad(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    let w = (a + std::f32::consts::PI).rem_euclid(t) - std::f32::consts::PI;
    if w < -std::f32::consts::PI { w + t } else { w }
}

/// Writes the height patch and mask of the segment `a -> b` into `h` and `m`
/// (`rows * cols` each, row-major).
pub fn patch(
    map: &HeightMap,
    cfg: &DescriptorConfig,
    a: [f32; 2],
    b: [f32; 2],
    h: &mut [f32],
    m: &mut [f32],
) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let (ux, uy) = if len > 0.0 {
        (dx / len, dy / len)
    } else {
        (1.0, 0.0)
    };
    // Left of the direction of travel.
    let (vx, vy) = (-uy, ux);
    let half = (cfg.cols as f32 - 1.0) / 2.0;
    for r in 0..cfg.rows {
        let along = (r as f32 + 0.5) * cfg.row_step_m;
        let inside = if along <= len { 1.0 } else { 0.0 };
        let (cx, cy) = (a[0] + ux * along, a[1] + uy * along);
        for c in 0..cfg.cols {
            let across = (c as f32 - half) * cfg.col_step_m;
            let k = r * cfg.cols + c;
            h[k] = map.sample_bilinear(cx + vx * across, cy + vy * across);
            m[k] = inside;
        }
    }
    let c0 = (cfg.cols - cfg.ref_cols) / 2;
    let mut s = 0.0;
    for r in 0..cfg.ref_rows {
        for c in c0..c0 + cfg.ref_cols {
            s += h[r * cfg.cols + c];
        }
    }
    let reference = s / (cfg.ref_rows * cfg.ref_cols) as f32;
    for v in h.iter_mut() {
        *v -= reference;
    }
}

/// One segment to describe: its waypoints and, unless it is a trajectory's
/// first, the previous segment's start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentRef {
    /// Start of the previous segment (`None` for segment 0).
    pub prev: Option<[f32; 2]>,
    /// Start of this segment.
    pub start: [f32; 2],
    /// End of this segment.
    pub end: [f32; 2],
}

impl SegmentRef {
    /// Segment `i` of `t`.
    pub fn of(t: &Trajectory, i: usize) -> Self {
        let w = &t.waypoints_m;
        Self {
            prev: (i > 0).then(|| w[i - 1]),
            start: w[i],
            end: w[i + 1],
        }
    }
}

/// Descriptors of many segments, structure of arrays.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DescriptorBatch {
    /// Segments in the batch.
    pub len: usize,
    /// Cells per patch.
    pub cells: usize,
    /// Current-segment heights, `len x cells`.
    pub h_c: Vec<f32>,
    /// Current-segment masks.
    pub m_c: Vec<f32>,
    /// Previous-segment heights.
    pub h_p: Vec<f32>,
    /// Previous-segment masks.
    pub m_p: Vec<f32>,
    /// Relative yaw, rad in `[-pi, pi]`.
    pub yaw: Vec<f32>,
}

impl DescriptorBatch {
    /// An empty batch for patches of `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            cells,
            ..Default::default()
        }
    }

    /// Empties the batch, keeping its storage.
    pub fn clear(&mut self) {
        self.len = 0;
        for v in [&mut self.h_c, &mut self.m_c, &mut self.h_p, &mut self.m_p] {
            v.clear();
        }
        self.yaw.clear();
    }

    /// Resizes to `len` segments (contents unspecified until written).
    pub fn resize(&mut self, len: usize) {
        self.len = len;
        let n = len * self.cells;
        for v in [&mut self.h_c, &mut self.m_c, &mut self.h_p, &mut self.m_p] {
            v.resize(n, 0.0);
        }
        self.yaw.resize(len, 0.0);
    }

    /// Copies segment `j` of `other` into slot `i`.
    pub fn copy_from(&mut self, i: usize, other: &DescriptorBatch, j: usize) {
        let c = self.cells;
        let (d, s) = (i * c..(i + 1) * c, j * c..(j + 1) * c);
        self.h_c[d.clone()].copy_from_slice(&other.h_c[s.clone()]);
        self.m_c[d.clone()].copy_from_slice(&other.m_c[s.clone()]);
        self.h_p[d.clone()].copy_from_slice(&other.h_p[s.clone()]);
        self.m_p[d].copy_from_slice(&other.m_p[s]);
        self.yaw[i] = other.yaw[j];
    }
}

/// One slot of a batch: current heights and mask, previous heights and
/// mask, yaw.
type Slot<'a> = (
    &'a mut [f32],
    &'a mut [f32],
    &'a mut [f32],
    &'a mut [f32],
    &'a mut f32,
);

/// Describes one segment into one slot of a batch.
fn describe_into(map: &HeightMap, cfg: &DescriptorConfig, s: &SegmentRef, parts: Slot) {
    let (h_c, m_c, h_p, m_p, yaw) = parts;
    patch(map, cfg, s.start, s.end, h_c, m_c);
    match s.prev {
        Some(p) => {
            patch(map, cfg, p, s.start, h_p, m_p);
            *yaw = wrap_rad(heading_rad(s.start, s.end) - heading_rad(p, s.start));
        }
        None => {
            h_p.fill(0.0);
            m_p.fill(0.0);
            *yaw = 0.0;
        }
    }
}

/// Describes `segments` into `out` (resized), in parallel over segments on
/// the current rayon pool.
pub fn describe(
    map: &HeightMap,
    cfg: &DescriptorConfig,
    segments: &[SegmentRef],
    out: &mut DescriptorBatch,
) {
    let c = cfg.cells();
    out.cells = c;
    out.resize(segments.len());
    out.h_c
        .par_chunks_mut(c)
        .zip(out.m_c.par_chunks_mut(c))
        .zip(out.h_p.par_chunks_mut(c))
        .zip(out.m_p.par_chunks_mut(c))
        .zip(out.yaw.par_iter_mut())
        .zip(segments.par_iter())
        .with_min_len(64)
        .for_each(|(((((h_c, m_c), h_p), m_p), yaw), s)| {
            describe_into(map, cfg, s, (h_c, m_c, h_p, m_p, yaw));
        });
}

/// Describes the segments `idx` of `segments` into the same slots of `out`
/// (the sampler's partial recomputation), in parallel.
pub fn describe_some(
    map: &HeightMap,
    cfg: &DescriptorConfig,
    segments: &[SegmentRef],
    idx: &[usize],
    out: &mut DescriptorBatch,
) {
    let c = cfg.cells();
    // Disjoint slots: hand each index its own slices through raw chunks.
    let mut slots: Vec<Option<Slot>> = out
        .h_c
        .chunks_mut(c)
        .zip(out.m_c.chunks_mut(c))
        .zip(out.h_p.chunks_mut(c))
        .zip(out.m_p.chunks_mut(c))
        .zip(out.yaw.iter_mut())
        .map(|((((a, b), d), e), y)| Some((a, b, d, e, y)))
        .collect();
    let mut work: Vec<_> = idx
        .iter()
        .filter_map(|&i| slots[i].take().map(|s| (i, s)))
        .collect();
    work.par_iter_mut().with_min_len(64).for_each(|(i, s)| {
        let (a, b, d, e, y) = s;
        describe_into(map, cfg, &segments[*i], (a, b, d, e, y));
    });
}

/// Every segment of every trajectory, in order.
pub fn segments_of(trajectories: &[Trajectory]) -> Vec<SegmentRef> {
    trajectories
        .iter()
        .flat_map(|t| (0..t.num_segments()).map(move |i| SegmentRef::of(t, i)))
        .collect()
}
