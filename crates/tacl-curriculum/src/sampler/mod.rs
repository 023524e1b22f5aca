//! The Metropolis-Hastings trajectory sampler: many chains in parallel, one
//! target difficulty each, energy `E(T) = E_hard(T) + sum_i |d_i - d_tar|`,
//! symmetric Gaussian waypoint moves with a decaying scale, a decaying
//! temperature. A move of waypoint `k` changes segments `k - 1` and `k`, and
//! segment `k + 1`'s previous patch and yaw; only those segments are scored,
//! for all chains in one batch per iteration, and only the two patches that
//! end or start at `k` are sampled from the map (the others are cached).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, clear_previous, relative_yaw_rad};
use tacl_tasks::{HardEnergy, Trajectory};

use crate::Result;

mod config;
mod construct;
mod patches;
mod proposal;

pub use config::McmcConfig;
use construct::construct;
use patches::{PatchCache, patches, push_segment};
use proposal::{Move, propose};

/// The Metropolis-Hastings rule: accept a change of energy `delta_e` at
/// temperature `temp` when `u < exp(-delta_e / temp)`, `u` uniform in [0, 1).
/// A lower (or equal) energy is always accepted.
pub fn mh_accept(delta_e: f64, temp: f64, u: f64) -> bool {
    delta_e <= 0.0 || u < (-delta_e / temp).exp()
}

/// Scores segments: failure probabilities of a descriptor batch.
pub trait SegmentScorer {
    /// `d_i` for every segment of `batch`.
    fn score(&self, batch: &DescriptorBatch) -> Vec<f32>;
}

/// What a sampler run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SamplerStats {
    /// Fraction of proposals accepted.
    pub acceptance: f64,
    /// Mean energy of the chains at the start.
    pub initial_energy: f64,
    /// Mean energy at the end.
    pub final_energy: f64,
    /// Mean difficulty-matching part `sum_i |d_i - d_tar| / N` at the end.
    pub final_mismatch: f64,
    /// Chains that end infeasible (`E_hard > 0`).
    pub infeasible: usize,
    /// Segment evaluations (descriptor + score).
    pub segment_evals: u64,
    /// Of which the greedy start's.
    pub construct_evals: u64,
    /// Patches sampled from the map (by the greedy start and the MH moves).
    pub patches: u64,
    /// Seconds spent.
    pub seconds: f64,
    /// Of which the greedy start.
    pub construct_seconds: f64,
    /// Of which the MH iterations' sampling of patches from the map.
    pub patch_seconds: f64,
    /// Of which the MH iterations' scoring (the evaluator).
    pub score_seconds: f64,
}

/// The output of a run: trajectories with their targets and predicted
/// difficulties.
#[derive(Clone, Debug, Default)]
pub struct Sampled {
    /// Final states of the chains.
    pub trajectories: Vec<Trajectory>,
    /// Each chain's target.
    pub targets: Vec<f32>,
    /// Predicted difficulty of every segment of each trajectory.
    pub difficulties: Vec<Vec<f32>>,
    /// Statistics.
    pub stats: SamplerStats,
}

fn energy_of(hard: f64, d: &[f32], target: f32) -> f64 {
    hard + d.iter().map(|&x| (x - target).abs() as f64).sum::<f64>()
}

/// Runs the chains, one per `cfg.chains`, from `init` (cycled if fewer), or
/// from a greedy construction when `cfg.init_candidates > 0` (`init` then
/// gives each chain's waypoint count and its fallback).
pub fn run(
    energy: &HardEnergy,
    desc: &DescriptorConfig,
    scorer: &dyn SegmentScorer,
    init: &[Trajectory],
    cfg: &McmcConfig,
    seed: u64,
) -> Result<Sampled> {
    cfg.validate()?;
    let t0 = std::time::Instant::now();
    let map = energy.map();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = cfg.chains;
    let cells = desc.cells();
    let mut trajs: Vec<Trajectory> = (0..n).map(|c| init[c % init.len()].clone()).collect();
    for (c, t) in trajs.iter_mut().enumerate() {
        t.id = c as u64;
    }
    let targets: Vec<f32> = (0..n).map(|_| cfg.draw_target(&mut rng)).collect();
    let mut evals = 0u64;
    let mut n_patches = 0u64;
    let mut construct_s = 0.0;
    if cfg.init_candidates > 0 {
        let tc = std::time::Instant::now();
        let scored;
        (trajs, scored) = construct(energy, desc, scorer, &trajs, &targets, cfg, &mut rng);
        construct_s = tc.elapsed().as_secs_f64();
        evals += scored;
        // Every candidate scored is one patch sampled.
        n_patches += scored;
    }
    // Initial patches and difficulties: every segment of every chain.
    let jobs: Vec<([f32; 2], [f32; 2])> = trajs
        .iter()
        .flat_map(|t| t.waypoints_m.windows(2).map(|w| (w[0], w[1])))
        .collect();
    let (mut ph, mut pm) = (Vec::new(), Vec::new());
    let construct_evals = evals;
    patches(map, desc, &jobs, &mut ph, &mut pm);
    n_patches += jobs.len() as u64;
    let mut cache = PatchCache {
        cells,
        h: Vec::with_capacity(n),
        m: Vec::with_capacity(n),
    };
    let mut at = 0;
    for t in &trajs {
        let k = t.num_segments() * cells;
        cache.h.push(ph[at..at + k].to_vec());
        cache.m.push(pm[at..at + k].to_vec());
        at += k;
    }
    let mut batch = DescriptorBatch::new(cells);
    for (c, t) in trajs.iter().enumerate() {
        for i in 0..t.num_segments() {
            let prev = (i > 0).then(|| (cache.h(c, i - 1), cache.m(c, i - 1)));
            push_segment(
                &mut batch,
                &t.waypoints_m,
                i,
                (cache.h(c, i), cache.m(c, i)),
                prev,
            );
        }
    }
    let scores = scorer.score(&batch);
    evals += batch.len as u64;
    let mut d: Vec<Vec<f32>> = Vec::with_capacity(n);
    let mut at = 0;
    for t in &trajs {
        d.push(scores[at..at + t.num_segments()].to_vec());
        at += t.num_segments();
    }
    let mut e: Vec<f64> = (0..n)
        .map(|c| energy_of(energy.energy(&trajs[c]), &d[c], targets[c]))
        .collect();
    let initial_energy = e.iter().sum::<f64>() / n as f64;
    let (mut proposed, mut accepted) = (0u64, 0u64);
    let (mut patch_s, mut score_s) = (0.0f64, 0.0f64);
    let j_max = cfg.iterations.max(2) - 1;
    let mut moves: Vec<Move> = vec![
        Move {
            lo: 0,
            hi: 0,
            job: 0
        };
        n
    ];
    let mut first_row = vec![0usize; n + 1];
    let mut old_d: Vec<Vec<f32>> = d.iter().map(|x| Vec::with_capacity(x.len() + 1)).collect();
    let base: u64 = rng.random();
    let mut rngs: Vec<ChaCha8Rng> = (0..n)
        .map(|c| {
            let mut r = ChaCha8Rng::seed_from_u64(base);
            r.set_stream(c as u64);
            r
        })
        .collect();
    let mut jobs: Vec<([f32; 2], [f32; 2])> = Vec::with_capacity(2 * n);
    let mut owners: Vec<(usize, usize)> = Vec::with_capacity(3 * n);
    let mut cands: Vec<Vec<[f32; 2]>> = trajs.iter().map(|t| t.waypoints_m.clone()).collect();
    for j in 0..cfg.iterations {
        let f = j as f64 / j_max as f64;
        let decay = (cfg.proposal_std_final_m / cfg.proposal_std_m).powf(f as f32);
        let sigma = cfg.proposal_std_m * decay;
        let rot_std = cfg.rotation_std_rad * decay;
        let temp = cfg.temperature * (cfg.temperature_final / cfg.temperature).powf(f);
        // Proposals in parallel, each chain on its own random stream.
        trajs
            .par_iter()
            .zip(cands.par_iter_mut())
            .zip(rngs.par_iter_mut())
            .zip(moves.par_iter_mut())
            .for_each(|(((t, cand), rng), mv)| {
                let (lo, hi) = propose(&t.waypoints_m, cand, cfg, sigma, rot_std, rng);
                *mv = Move { lo, hi, job: 0 };
            });
        jobs.clear();
        for (mv, cand) in moves.iter_mut().zip(&cands) {
            mv.job = jobs.len();
            jobs.extend((mv.lo..mv.hi).map(|i| (cand[i], cand[i + 1])));
        }
        let tp = std::time::Instant::now();
        patches(map, desc, &jobs, &mut ph, &mut pm);
        patch_s += tp.elapsed().as_secs_f64();
        n_patches += jobs.len() as u64;
        let new_patch = |q: usize| {
            (
                &ph[q * cells..(q + 1) * cells],
                &pm[q * cells..(q + 1) * cells],
            )
        };
        // The changed segments of every chain, in one batch, filled in
        // parallel.
        owners.clear();
        for (c, t) in trajs.iter().enumerate() {
            let Move { lo, hi, .. } = moves[c];
            first_row[c] = owners.len();
            owners.extend((lo..(hi + 1).min(t.num_segments())).map(|i| (c, i)));
        }
        first_row[n] = owners.len();
        batch.resize(owners.len());
        {
            let (cache, cands, moves) = (&cache, &cands, &moves);
            batch
                .h_c
                .par_chunks_mut(cells)
                .zip(batch.m_c.par_chunks_mut(cells))
                .zip(batch.h_p.par_chunks_mut(cells))
                .zip(batch.m_p.par_chunks_mut(cells))
                .zip(batch.yaw.par_iter_mut())
                .zip(owners.par_iter())
                .with_min_len(64)
                .for_each(|(((((hc, mc), hp), mp), yaw), &(c, i))| {
                    let Move { lo, hi, job } = moves[c];
                    let patch_of = |i: usize| {
                        if (lo..hi).contains(&i) {
                            new_patch(job + i - lo)
                        } else {
                            (cache.h(c, i), cache.m(c, i))
                        }
                    };
                    let (h, m) = patch_of(i);
                    hc.copy_from_slice(h);
                    mc.copy_from_slice(m);
                    if i > 0 {
                        let (h, m) = patch_of(i - 1);
                        hp.copy_from_slice(h);
                        mp.copy_from_slice(m);
                        let w = &cands[c];
                        *yaw = relative_yaw_rad(w[i - 1], w[i], w[i + 1]);
                    } else {
                        clear_previous(hp, mp, yaw);
                    }
                });
        }
        let ts = std::time::Instant::now();
        let s = scorer.score(&batch);
        score_s += ts.elapsed().as_secs_f64();
        evals += batch.len as u64;
        // Every chain's MH step in parallel: its scores are the batch rows
        // first_row[c]..first_row[c + 1], written into its difficulties and
        // taken back on a rejection.
        let (owners, first_row, moves) = (&owners, &first_row, &moves);
        accepted += trajs
            .par_iter_mut()
            .zip(cands.par_iter_mut())
            .zip(rngs.par_iter_mut())
            .zip(d.par_iter_mut().zip(old_d.par_iter_mut()))
            .zip(e.par_iter_mut())
            .zip(cache.h.par_iter_mut().zip(cache.m.par_iter_mut()))
            .enumerate()
            .map(|(c, (((((t, cand), rng), (dc, old)), ec), (ch, cm)))| {
                let Move { lo, hi, job } = moves[c];
                let rows = first_row[c]..first_row[c + 1];
                old.clear();
                for r in rows.clone() {
                    old.push(dc[owners[r].1]);
                    dc[owners[r].1] = s[r];
                }
                std::mem::swap(&mut t.waypoints_m, cand);
                let new_e = energy_of(energy.energy(t), dc, targets[c]);
                if mh_accept(new_e - *ec, temp, rng.random()) {
                    *ec = new_e;
                    for i in lo..hi {
                        let (h, m) = new_patch(job + i - lo);
                        ch[i * cells..(i + 1) * cells].copy_from_slice(h);
                        cm[i * cells..(i + 1) * cells].copy_from_slice(m);
                    }
                    1u64
                } else {
                    std::mem::swap(&mut t.waypoints_m, cand);
                    for (r, &v) in rows.zip(old.iter()) {
                        dc[owners[r].1] = v;
                    }
                    0
                }
            })
            .sum::<u64>();
        proposed += n as u64;
    }
    let final_energy = e.iter().sum::<f64>() / n as f64;
    let final_mismatch = (0..n)
        .map(|c| {
            d[c].iter()
                .map(|&x| (x - targets[c]).abs() as f64)
                .sum::<f64>()
                / d[c].len().max(1) as f64
        })
        .sum::<f64>()
        / n as f64;
    let infeasible = trajs.iter().filter(|t| !energy.is_feasible(t)).count();
    Ok(Sampled {
        trajectories: trajs,
        targets,
        difficulties: d,
        stats: SamplerStats {
            acceptance: accepted as f64 / proposed.max(1) as f64,
            initial_energy,
            final_energy,
            final_mismatch,
            infeasible,
            segment_evals: evals,
            construct_evals,
            patches: n_patches,
            seconds: t0.elapsed().as_secs_f64(),
            construct_seconds: construct_s,
            patch_seconds: patch_s,
            score_seconds: score_s,
        },
    })
}
