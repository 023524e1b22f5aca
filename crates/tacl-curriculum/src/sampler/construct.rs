//! The greedy start: each chain's trajectory built waypoint by waypoint from
//! the best of several random feasible candidates for its target.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, clear_previous, relative_yaw_rad};
use tacl_tasks::{HardEnergy, Trajectory};

use super::patches::patches;
use super::{McmcConfig, SegmentScorer};

/// Chains per batch of the greedy start.
const CONSTRUCT_GROUP: usize = 128;

/// The random stream of chain `c` at step `step` of the greedy start: its own
/// generator, so that the candidates are drawn in parallel and the result
/// does not depend on the thread count.
pub(super) fn chain_rng(base: u64, c: usize, step: usize) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(base);
    r.set_stream(((c as u64) << 16) | step as u64);
    r
}

/// Builds one trajectory per chain greedily: every next waypoint is the best
/// of `cfg.init_candidates` random feasible candidates (uniform heading and
/// length within the segment limits) for the chain's target, scored with the
/// previous segment chosen; the first start is drawn uniformly over the map's
/// feasible points. A chain with no feasible candidate keeps its fallback.
/// Candidates, patches and the batch are made in parallel over chains; the
/// scorer sees one batch per step. Returns the trajectories and the number of
/// candidate segments scored.
pub(super) fn construct(
    energy: &HardEnergy,
    desc: &DescriptorConfig,
    scorer: &dyn SegmentScorer,
    fallback: &[Trajectory],
    targets: &[f32],
    cfg: &McmcConfig,
    rng: &mut ChaCha8Rng,
) -> (Vec<Trajectory>, u64) {
    let map = energy.map();
    let lim = energy.config().clone();
    let cells = desc.cells();
    let n = fallback.len();
    let k = cfg.init_candidates;
    let base: u64 = rng.random();
    let ([x0, y0], [ex, ey]) = (map.origin_m(), map.extent_m());
    let (x1, y1) = (x0 + ex, y0 + ey);
    let feasible_point = |rng: &mut ChaCha8Rng| -> Option<[f32; 2]> {
        (0..1000).find_map(|_| {
            let p = [rng.random_range(x0..x1), rng.random_range(y0..y1)];
            (energy.waypoint(p) == 0.0).then_some(p)
        })
    };
    let mut w: Vec<Vec<[f32; 2]>> = vec![Vec::new(); n];
    let mut failed = vec![false; n];
    let mut last_h = vec![0.0f32; n * cells];
    let mut last_m = vec![0.0f32; n * cells];
    let nseg = fallback
        .iter()
        .map(Trajectory::num_segments)
        .max()
        .unwrap_or(0);
    let mut slots: Vec<Option<([f32; 2], [f32; 2])>> = Vec::new();
    let mut best: Vec<Option<(f32, usize)>> = Vec::new();
    let mut jobs: Vec<([f32; 2], [f32; 2])> = Vec::new();
    let mut owner: Vec<usize> = Vec::new();
    let mut batch = DescriptorBatch::new(cells);
    let mut scored = 0u64;
    // Chains go in groups, so that the batch (the group's candidates) stays
    // a few megabytes, reused, rather than one fresh buffer for all chains.
    for (step, group) in
        (0..nseg).flat_map(|s| (0..n).step_by(CONSTRUCT_GROUP).map(move |g| (s, g)))
    {
        let chains = group..(group + CONSTRUCT_GROUP).min(n);
        let active = |c: usize| !failed[c] && step < fallback[c].num_segments();
        slots.resize(chains.len() * k, None);
        slots
            .par_chunks_mut(k.max(1))
            .enumerate()
            .for_each(|(local, slot)| {
                let c = group + local;
                slot.fill(None);
                if !active(c) {
                    return;
                }
                let mut rng = chain_rng(base, c, step);
                for s in slot.iter_mut() {
                    let start = match w[c].last() {
                        Some(&p) => Some(p),
                        None => feasible_point(&mut rng),
                    };
                    let Some(a) = start else { continue };
                    *s = (0..20)
                        .find_map(|_| {
                            let h = rng.random_range(0.0..std::f32::consts::TAU);
                            let l = rng.random_range(lim.min_segment_m..=lim.max_segment_m);
                            let p = [a[0] + l * h.cos(), a[1] + l * h.sin()];
                            (energy.waypoint(p) == 0.0).then_some(p)
                        })
                        .map(|b| (a, b));
                }
            });
        jobs.clear();
        owner.clear();
        for (q, s) in slots.iter().enumerate() {
            if let Some(j) = s {
                jobs.push(*j);
                owner.push(group + q / k);
            }
        }
        // The candidates' patches go straight into the batch; the previous
        // patch (the chain's last choice) and the yaw beside them.
        batch.resize(jobs.len());
        patches(map, desc, &jobs, &mut batch.h_c, &mut batch.m_c);
        batch
            .h_p
            .par_chunks_mut(cells)
            .zip(batch.m_p.par_chunks_mut(cells))
            .zip(batch.yaw.par_iter_mut())
            .zip(owner.par_iter().zip(jobs.par_iter()))
            .with_min_len(64)
            .for_each(|(((hp, mp), yaw), (&c, &(a, b)))| {
                if step == 0 {
                    clear_previous(hp, mp, yaw);
                } else {
                    hp.copy_from_slice(&last_h[c * cells..(c + 1) * cells]);
                    mp.copy_from_slice(&last_m[c * cells..(c + 1) * cells]);
                    *yaw = relative_yaw_rad(w[c][w[c].len() - 2], a, b);
                }
            });
        let d = scorer.score(&batch);
        scored += d.len() as u64;
        // The best candidate of every chain (the first on ties).
        best.clear();
        best.resize(chains.len(), None);
        for (q, &c) in owner.iter().enumerate() {
            let gap = (d[q] - targets[c]).abs();
            if best[c - group].is_none_or(|(g, _)| gap < g) {
                best[c - group] = Some((gap, q));
            }
        }
        for c in chains {
            if failed[c] || step >= fallback[c].num_segments() {
                continue;
            }
            match best[c - group] {
                Some((_, q)) => {
                    let (a, b) = jobs[q];
                    if step == 0 {
                        w[c].push(a);
                    }
                    w[c].push(b);
                    last_h[c * cells..(c + 1) * cells]
                        .copy_from_slice(&batch.h_c[q * cells..(q + 1) * cells]);
                    last_m[c * cells..(c + 1) * cells]
                        .copy_from_slice(&batch.m_c[q * cells..(q + 1) * cells]);
                }
                None => failed[c] = true,
            }
        }
    }
    let trajs = (0..n)
        .map(|c| {
            if failed[c] || w[c].len() != fallback[c].waypoints_m.len() {
                fallback[c].clone()
            } else {
                Trajectory {
                    waypoints_m: std::mem::take(&mut w[c]),
                    ..fallback[c].clone()
                }
            }
        })
        .collect();
    (trajs, scored)
}
