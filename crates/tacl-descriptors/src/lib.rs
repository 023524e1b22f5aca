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
    // Grid coordinates are affine in (row, column): one step along and one
    // across, in cells.
    let inv = 1.0 / map.cell_m();
    let (gx0, gy0) = map.grid_coords(a[0], a[1]);
    let (rx, ry) = (ux * cfg.row_step_m * inv, uy * cfg.row_step_m * inv);
    let (cx, cy) = (vx * cfg.col_step_m * inv, vy * cfg.col_step_m * inv);
    let at = |r: usize, c: usize| {
        let (along, across) = (r as f32 + 0.5, c as f32 - half);
        (
            gx0 + along * rx + across * cx,
            gy0 + along * ry + across * cy,
        )
    };
    // A row's two ends bound it; with a margin for rounding, a row inside the
    // grid needs no clamping (the common case, and the sampler's hot path).
    let (nx, ny) = (map.nx(), map.ny());
    let heights = map.heights_m();
    let inside = |(x, y): (f32, f32)| {
        x >= 0.01 && y >= 0.01 && x <= nx as f32 - 1.01 && y <= ny as f32 - 1.01
    };
    // The fast path's indices are 32-bit.
    let fast = nx >= 2 && ny >= 2 && heights.len() < i32::MAX as usize;
    for r in 0..cfg.rows {
        let along = (r as f32 + 0.5) * cfg.row_step_m;
        let within = if along <= len { 1.0 } else { 0.0 };
        let row_h = &mut h[r * cfg.cols..(r + 1) * cfg.cols];
        m[r * cfg.cols..(r + 1) * cfg.cols].fill(within);
        if fast && inside(at(r, 0)) && inside(at(r, cfg.cols - 1)) {
            let start = at(r, 0);
            patch_row(heights, nx, start, (cx, cy), row_h);
        } else {
            let (px, py) = (a[0] + ux * along, a[1] + uy * along);
            for (c, out) in row_h.iter_mut().enumerate() {
                let across = (c as f32 - half) * cfg.col_step_m;
                *out = map.sample_bilinear(px + vx * across, py + vy * across);
            }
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

/// One row of a patch inside the grid: sample `c` at grid coordinates
/// `(x0 + c cx, y0 + c cy)`, every one of them (the caller's corner test) in
/// `[0, nx - 1) x [0, ny - 1)` with `heights.len() < 2^31`.
#[inline]
fn patch_row(
    heights: &[f32],
    nx: usize,
    (x0, y0): (f32, f32),
    (cx, cy): (f32, f32),
    out: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present; the coordinates are in range (above).
        unsafe { patch_row_avx2(heights, nx, (x0, y0), (cx, cy), out) };
        return;
    }
    for (c, o) in out.iter_mut().enumerate() {
        let (x, y) = (x0 + c as f32 * cx, y0 + c as f32 * cy);
        let (ix, iy) = (x as usize, y as usize);
        let (fx, fy) = (x - ix as f32, y - iy as f32);
        let i0 = iy * nx + ix;
        let (h00, h01) = (heights[i0], heights[i0 + 1]);
        let (h10, h11) = (heights[i0 + nx], heights[i0 + nx + 1]);
        let bottom = h00 + fx * (h01 - h00);
        let top = h10 + fx * (h11 - h10);
        *o = bottom + fy * (top - bottom);
    }
}

/// [`patch_row`] eight samples at a time with AVX2: the four corners of
/// eight samples in four gathers (the scalar loads were the largest cost of a
/// patch, and the sampler takes a few hundred thousand patches an update).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn patch_row_avx2(
    heights: &[f32],
    nx: usize,
    (x0, y0): (f32, f32),
    (cx, cy): (f32, f32),
    out: &mut [f32],
) {
    use std::arch::x86_64::*;
    let base = heights.as_ptr();
    let last = out.len() as i32 - 1;
    for (b, block) in out.chunks_mut(8).enumerate() {
        // SAFETY (block): lanes past the row's end repeat its last sample, so
        // every gathered index is one of the row's, below heights.len() by
        // the caller's guarantee; the stores stay within `block`.
        unsafe {
            let lane = _mm256_add_epi32(
                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
                _mm256_set1_epi32(8 * b as i32),
            );
            let c = _mm256_cvtepi32_ps(_mm256_min_epi32(lane, _mm256_set1_epi32(last)));
            let x = _mm256_add_ps(_mm256_set1_ps(x0), _mm256_mul_ps(c, _mm256_set1_ps(cx)));
            let y = _mm256_add_ps(_mm256_set1_ps(y0), _mm256_mul_ps(c, _mm256_set1_ps(cy)));
            // Truncation is the floor for the non-negative coordinates.
            let (ix, iy) = (_mm256_cvttps_epi32(x), _mm256_cvttps_epi32(y));
            let fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(ix));
            let fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(iy));
            let i00 = _mm256_add_epi32(_mm256_mullo_epi32(iy, _mm256_set1_epi32(nx as i32)), ix);
            let i10 = _mm256_add_epi32(i00, _mm256_set1_epi32(nx as i32));
            let one = _mm256_set1_epi32(1);
            let h00 = _mm256_i32gather_ps::<4>(base, i00);
            let h01 = _mm256_i32gather_ps::<4>(base, _mm256_add_epi32(i00, one));
            let h10 = _mm256_i32gather_ps::<4>(base, i10);
            let h11 = _mm256_i32gather_ps::<4>(base, _mm256_add_epi32(i10, one));
            let bottom = _mm256_add_ps(h00, _mm256_mul_ps(fx, _mm256_sub_ps(h01, h00)));
            let top = _mm256_add_ps(h10, _mm256_mul_ps(fx, _mm256_sub_ps(h11, h10)));
            let v = _mm256_add_ps(bottom, _mm256_mul_ps(fy, _mm256_sub_ps(top, bottom)));
            if block.len() == 8 {
                _mm256_storeu_ps(block.as_mut_ptr(), v);
            } else {
                let mut tmp = [0.0f32; 8];
                _mm256_storeu_ps(tmp.as_mut_ptr(), v);
                block.copy_from_slice(&tmp[..block.len()]);
            }
        }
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
        Self::along(&t.waypoints_m, i)
    }

    /// Segment `i` of the path through waypoints `w`.
    pub fn along(w: &[[f32; 2]], i: usize) -> Self {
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

/// The turn at `start` of a segment `start -> end` that follows one from
/// `prev`: the descriptor's relative yaw, rad in `[-pi, pi]`.
pub fn relative_yaw_rad(prev: [f32; 2], start: [f32; 2], end: [f32; 2]) -> f32 {
    wrap_rad(heading_rad(start, end) - heading_rad(prev, start))
}

/// The previous-segment half of a trajectory's first segment: no patch
/// (heights and mask zero) and no turn.
pub fn clear_previous(h_p: &mut [f32], m_p: &mut [f32], yaw: &mut f32) {
    h_p.fill(0.0);
    m_p.fill(0.0);
    *yaw = 0.0;
}

/// Describes one segment into one slot of a batch.
fn describe_into(map: &HeightMap, cfg: &DescriptorConfig, s: &SegmentRef, parts: Slot) {
    let (h_c, m_c, h_p, m_p, yaw) = parts;
    patch(map, cfg, s.start, s.end, h_c, m_c);
    match s.prev {
        Some(p) => {
            patch(map, cfg, p, s.start, h_p, m_p);
            *yaw = relative_yaw_rad(p, s.start, s.end);
        }
        None => clear_previous(h_p, m_p, yaw),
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

/// Every segment of every trajectory, in order.
pub fn segments_of(trajectories: &[Trajectory]) -> Vec<SegmentRef> {
    trajectories
        .iter()
        .flat_map(|t| (0..t.num_segments()).map(move |i| SegmentRef::of(t, i)))
        .collect()
}
