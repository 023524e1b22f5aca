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
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, heading_rad, wrap_rad};
use tacl_tasks::{HardEnergy, Trajectory};

use crate::{Result, config_err};

/// Sampler settings (open in the paper; named here).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McmcConfig {
    /// Chains = trajectories produced per update. Range [1, 10^6].
    pub chains: usize,
    /// MH iterations J. Range [1, 10^5].
    pub iterations: usize,
    /// Proposal standard deviation at the first iteration, m. Range (0, 10].
    pub proposal_std_m: f32,
    /// Proposal standard deviation at the last iteration, m. Range (0, proposal_std_m].
    pub proposal_std_final_m: f32,
    /// Temperature at the first iteration. Range (0, 10^3].
    pub temperature: f64,
    /// Temperature at the last iteration. Range (0, temperature].
    pub temperature_final: f64,
    /// Lower end alpha of the target interval. Range [0, beta).
    pub alpha: f32,
    /// Upper end beta of the target interval. Range (alpha, 1].
    pub beta: f32,
    /// Centre of the truncated Gaussian of targets ("moderate difficulty").
    pub target_mean: f32,
    /// Its standard deviation. Range (0, 10].
    pub target_std: f32,
    /// Probability that a proposal translates the whole trajectory by one
    /// Gaussian offset (the proposal scale) instead of moving one waypoint:
    /// lets a chain carry its shape to terrain of the right height without
    /// breaking its segment lengths. Range [0, 1 - rotate_prob].
    pub translate_prob: f32,
    /// Probability that a proposal rotates the whole trajectory about one of
    /// its waypoints by a Gaussian angle. Range [0, 1 - translate_prob].
    pub rotate_prob: f32,
    /// Standard deviation of that angle at the first iteration, rad; it decays
    /// by the same factor as the proposal scale. Range (0, pi].
    pub rotation_std_rad: f32,
    /// Chains start from a greedy construction when above 0: each waypoint is
    /// the best of this many random feasible candidates for the chain's target
    /// (the first segment's start drawn uniformly over the feasible cells).
    /// 0 starts them from the given trajectories (the current task set).
    /// Range [0, 4096].
    pub init_candidates: usize,
}

impl Default for McmcConfig {
    fn default() -> Self {
        Self {
            chains: 1024,
            iterations: 60,
            proposal_std_m: 0.6,
            proposal_std_final_m: 0.05,
            temperature: 0.1,
            temperature_final: 0.005,
            alpha: 0.2,
            beta: 0.8,
            target_mean: 0.5,
            target_std: 0.2,
            translate_prob: 0.25,
            rotate_prob: 0.15,
            rotation_std_rad: 0.6,
            init_candidates: 32,
        }
    }
}

impl McmcConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, r: String| Err(config_err(&format!("sampler.{f}"), r));
        if !(0.0..=1.0).contains(&self.alpha) || !(0.0..=1.0).contains(&self.beta) {
            return bad(
                "alpha",
                format!(
                    "target interval [{}, {}] must lie within [0, 1]",
                    self.alpha, self.beta
                ),
            );
        }
        if self.alpha >= self.beta {
            return bad(
                "alpha",
                format!("alpha = {} must be below beta = {}", self.alpha, self.beta),
            );
        }
        if !(1..=1_000_000).contains(&self.chains) {
            return bad(
                "chains",
                format!("{} is outside the range [1, 10^6]", self.chains),
            );
        }
        if !(1..=100_000).contains(&self.iterations) {
            return bad(
                "iterations",
                format!("{} is outside the range [1, 10^5]", self.iterations),
            );
        }
        let std_ok = self.proposal_std_m > 0.0
            && self.proposal_std_m <= 10.0
            && self.proposal_std_final_m > 0.0
            && self.proposal_std_final_m <= self.proposal_std_m;
        if !std_ok {
            return bad(
                "proposal_std_m",
                "need 0 < proposal_std_final_m <= proposal_std_m <= 10".into(),
            );
        }
        let temp_ok = self.temperature > 0.0
            && self.temperature <= 1e3
            && self.temperature_final > 0.0
            && self.temperature_final <= self.temperature;
        if !temp_ok {
            return bad(
                "temperature",
                "need 0 < temperature_final <= temperature <= 1000".into(),
            );
        }
        let probs_ok = (0.0..=1.0).contains(&self.translate_prob)
            && (0.0..=1.0).contains(&self.rotate_prob)
            && self.translate_prob + self.rotate_prob <= 1.0;
        if !probs_ok {
            return bad(
                "translate_prob",
                format!(
                    "translate_prob = {} and rotate_prob = {} must lie in [0, 1] and sum to at most 1",
                    self.translate_prob, self.rotate_prob
                ),
            );
        }
        if !(self.rotation_std_rad > 0.0 && self.rotation_std_rad <= std::f32::consts::PI) {
            return bad(
                "rotation_std_rad",
                format!("{} is outside the range (0, pi]", self.rotation_std_rad),
            );
        }
        if self.init_candidates > 4096 {
            return bad(
                "init_candidates",
                format!("{} is outside the range [0, 4096]", self.init_candidates),
            );
        }
        if !(self.target_std > 0.0 && self.target_std <= 10.0) {
            return bad(
                "target_std",
                format!("{} is outside the range (0, 10]", self.target_std),
            );
        }
        Ok(())
    }

    /// Draws a target from the truncated Gaussian on `[alpha, beta]`.
    pub fn draw_target(&self, rng: &mut impl Rng) -> f32 {
        loop {
            // Box-Muller; rejection keeps the truncation exact.
            let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-12), rng.random());
            let g = (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos();
            let t = self.target_mean + self.target_std * g;
            if (self.alpha..=self.beta).contains(&t) {
                return t;
            }
        }
    }
}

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
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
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

/// The height patch and mask of every segment of every chain, `cells` each:
/// a segment's patch is also the next segment's previous patch, so a move of
/// waypoint `k` needs only the two patches that end or start at it.
struct PatchCache {
    cells: usize,
    /// Per chain, segments x cells.
    h: Vec<Vec<f32>>,
    m: Vec<Vec<f32>>,
}

impl PatchCache {
    fn h(&self, c: usize, i: usize) -> &[f32] {
        &self.h[c][i * self.cells..(i + 1) * self.cells]
    }
    fn m(&self, c: usize, i: usize) -> &[f32] {
        &self.m[c][i * self.cells..(i + 1) * self.cells]
    }
}

/// Computes the patches of `jobs` ((start, end) pairs) in parallel into
/// `h`, `m` (resized to `jobs.len() x cells`).
fn patches(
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
fn push_segment(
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
            batch.yaw.push(wrap_rad(
                heading_rad(w[i], w[i + 1]) - heading_rad(w[i - 1], w[i]),
            ));
        }
        None => {
            batch.h_p.resize(batch.h_p.len() + hc.len(), 0.0);
            batch.m_p.resize(batch.m_p.len() + hc.len(), 0.0);
            batch.yaw.push(0.0);
        }
    }
    batch.len += 1;
}

/// One chain's proposal: the segments whose patches change (`lo..hi`) and
/// where their new patches start among the iteration's jobs. The segments to
/// score are `lo..hi` and, when it exists, `hi` (its previous patch and yaw
/// change).
#[derive(Clone, Copy)]
struct Move {
    lo: usize,
    hi: usize,
    job: usize,
}

/// A standard normal draw (Box-Muller, one of the pair).
fn gauss(rng: &mut impl Rng) -> f32 {
    let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-12), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Writes the proposal for `w` into `out` and returns the range of segments
/// whose patches change. Every kind is symmetric (the reverse move has the
/// same density), so the MH ratio is the energy ratio alone.
fn propose(
    w: &[[f32; 2]],
    out: &mut Vec<[f32; 2]>,
    cfg: &McmcConfig,
    sigma: f32,
    rot_std: f32,
    rng: &mut impl Rng,
) -> (usize, usize) {
    out.clear();
    out.extend_from_slice(w);
    let nseg = w.len() - 1;
    let u: f32 = rng.random();
    if u < cfg.translate_prob {
        let (dx, dy) = (sigma * gauss(rng), sigma * gauss(rng));
        for p in out.iter_mut() {
            p[0] += dx;
            p[1] += dy;
        }
        (0, nseg)
    } else if u < cfg.translate_prob + cfg.rotate_prob {
        let pivot = w[rng.random_range(0..w.len())];
        let a = rot_std * gauss(rng);
        let (sn, cs) = a.sin_cos();
        for p in out.iter_mut() {
            let (x, y) = (p[0] - pivot[0], p[1] - pivot[1]);
            *p = [pivot[0] + cs * x - sn * y, pivot[1] + sn * x + cs * y];
        }
        (0, nseg)
    } else {
        let k = rng.random_range(0..w.len());
        let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-12), rng.random());
        let r = sigma * (-2.0 * u1.ln()).sqrt();
        out[k][0] += r * (std::f32::consts::TAU * u2).cos();
        out[k][1] += r * (std::f32::consts::TAU * u2).sin();
        (k.saturating_sub(1), k.min(nseg - 1) + 1)
    }
}

/// Chains per batch of the greedy start.
const CONSTRUCT_GROUP: usize = 128;

/// The random stream of chain `c` at step `step` of the greedy start: its own
/// generator, so that the candidates are drawn in parallel and the result
/// does not depend on the thread count.
fn chain_rng(base: u64, c: usize, step: usize) -> ChaCha8Rng {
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
fn construct(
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
                    hp.fill(0.0);
                    mp.fill(0.0);
                    *yaw = 0.0;
                } else {
                    hp.copy_from_slice(&last_h[c * cells..(c + 1) * cells]);
                    mp.copy_from_slice(&last_m[c * cells..(c + 1) * cells]);
                    let prev = w[c][w[c].len() - 2];
                    *yaw = wrap_rad(heading_rad(a, b) - heading_rad(prev, a));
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
                        *yaw = wrap_rad(heading_rad(w[i], w[i + 1]) - heading_rad(w[i - 1], w[i]));
                    } else {
                        hp.fill(0.0);
                        mp.fill(0.0);
                        *yaw = 0.0;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn lengths(w: &[[f32; 2]]) -> Vec<f32> {
        w.windows(2)
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .collect()
    }

    #[test]
    fn whole_trajectory_moves_keep_the_shape_and_waypoint_moves_change_one_point() {
        let w = vec![[1.0, 1.0], [2.0, 1.5], [2.5, 2.7], [4.0, 3.0], [4.2, 4.5]];
        let mut out = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for (t, r, whole) in [(1.0, 0.0, true), (0.0, 1.0, true), (0.0, 0.0, false)] {
            let cfg = McmcConfig {
                translate_prob: t,
                rotate_prob: r,
                ..Default::default()
            };
            for _ in 0..50 {
                let (lo, hi) = propose(&w, &mut out, &cfg, 0.5, 0.5, &mut rng);
                let moved: Vec<usize> = (0..w.len()).filter(|&i| out[i] != w[i]).collect();
                if whole {
                    assert_eq!((lo, hi), (0, w.len() - 1));
                    for (a, b) in lengths(&w).iter().zip(lengths(&out)) {
                        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
                    }
                    assert!(moved.len() >= w.len() - 1, "{moved:?}");
                } else {
                    assert_eq!(moved.len(), 1, "{moved:?}");
                    let k = moved[0];
                    // The changed patches: the segments that end or start at k.
                    assert_eq!(lo, k.saturating_sub(1));
                    assert_eq!(hi, (k + 1).min(w.len() - 1));
                }
            }
        }
    }
}
