//! Height patches of the chains' segments: cached per segment (a segment's
//! patch is also the next one's previous patch), computed in parallel, and
//! appended to a descriptor batch with the previous-segment half.

use rayon::prelude::*;
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, relative_yaw_rad};

/// The height patch and mask of every segment of every chain, `cells` each:
/// a segment's patch is also the next segment's previous patch, so a move of
/// waypoint `k` needs only the two patches that end or start at it.
pub(super) struct PatchCache {
    pub(super) cells: usize,
    /// Per chain, segments x cells.
    pub(super) h: Vec<Vec<f32>>,
    pub(super) m: Vec<Vec<f32>>,
}

impl PatchCache {
    pub(super) fn h(&self, c: usize, i: usize) -> &[f32] {
        &self.h[c][i * self.cells..(i + 1) * self.cells]
    }
    pub(super) fn m(&self, c: usize, i: usize) -> &[f32] {
        &self.m[c][i * self.cells..(i + 1) * self.cells]
    }
}

/// Computes the patches of `jobs` ((start, end) pairs) in parallel into
/// `h`, `m` (resized to `jobs.len() x cells`).
pub(super) fn patches(
    map: &tacl_terrain::HeightMap,
    desc: &DescriptorConfig,
    jobs: &[([f32; 2], [f32; 2])],
    h: &mut Vec<f32>,
    m: &mut Vec<f32>,
) {
    let c = desc.cells();
    h.resize(jobs.len() * c, 0.0);
    m.resize(jobs.len() * c, 0.0);
    h.par_chunks_mut(c)
        .zip(m.par_chunks_mut(c))
        .zip(jobs.par_iter())
        .with_min_len(64)
        .for_each(|((h, m), (a, b))| tacl_descriptors::patch(map, desc, *a, *b, h, m));
}

/// Appends segment `i` of waypoints `w` to `batch` from its current patch
/// (`hc`, `mc`) and its previous one (`prev`, none for segment 0).
pub(super) fn push_segment(
    batch: &mut DescriptorBatch,
    w: &[[f32; 2]],
    i: usize,
    (hc, mc): (&[f32], &[f32]),
    prev: Option<(&[f32], &[f32])>,
) {
    batch.h_c.extend_from_slice(hc);
    batch.m_c.extend_from_slice(mc);
    match prev {
        Some((hp, mp)) => {
            batch.h_p.extend_from_slice(hp);
            batch.m_p.extend_from_slice(mp);
            batch.yaw.push(relative_yaw_rad(w[i - 1], w[i], w[i + 1]));
        }
        None => {
            batch.h_p.resize(batch.h_p.len() + hc.len(), 0.0);
            batch.m_p.resize(batch.m_p.len() + hc.len(), 0.0);
            batch.yaw.push(0.0);
        }
    }
    batch.len += 1;
}
