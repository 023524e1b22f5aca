//! The Metropolis-Hastings trajectory sampler: many chains in parallel, one
//! target difficulty each, energy `E(T) = E_hard(T) + sum_i |d_i - d_tar|`,
//! symmetric Gaussian waypoint moves with a decaying scale, a decaying
//! temperature. A move of waypoint `k` changes segments `k - 1` and `k`, and
//! segment `k + 1`'s previous patch and yaw; only those segments are scored,
//! for all chains in one batch per iteration, and only the two patches that
//! end or start at `k` are sampled from the map (the others are cached).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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
}

impl Default for McmcConfig {
    fn default() -> Self {
        Self {
            chains: 1024,
            iterations: 60,
            proposal_std_m: 0.6,
            proposal_std_final_m: 0.05,
            temperature: 0.5,
            temperature_final: 0.005,
            alpha: 0.2,
            beta: 0.8,
            target_mean: 0.5,
            target_std: 0.2,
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
    /// Seconds spent.
    pub seconds: f64,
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
    use rayon::prelude::*;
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

/// One chain's proposal: the moved waypoint, its new position, and where its
/// new patches (segment `k - 1`, segment `k`) sit among the iteration's jobs.
#[derive(Clone, Copy)]
struct Move {
    k: usize,
    p: [f32; 2],
    before: Option<usize>,
    after: Option<usize>,
}

/// Runs the chains from `init` (one per chain; cycled if fewer).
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
    // Initial patches and difficulties: every segment of every chain.
    let jobs: Vec<([f32; 2], [f32; 2])> = trajs
        .iter()
        .flat_map(|t| t.waypoints_m.windows(2).map(|w| (w[0], w[1])))
        .collect();
    let (mut ph, mut pm) = (Vec::new(), Vec::new());
    patches(map, desc, &jobs, &mut ph, &mut pm);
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
    let mut evals = batch.len as u64;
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
    let j_max = cfg.iterations.max(2) - 1;
    let mut moves: Vec<Move> = Vec::with_capacity(n);
    let mut jobs: Vec<([f32; 2], [f32; 2])> = Vec::with_capacity(2 * n);
    let mut owners: Vec<(usize, usize)> = Vec::with_capacity(3 * n);
    let mut moved: Vec<[f32; 2]> = Vec::new();
    let mut new_d: Vec<f32> = Vec::new();
    for j in 0..cfg.iterations {
        let f = j as f64 / j_max as f64;
        let sigma =
            cfg.proposal_std_m * (cfg.proposal_std_final_m / cfg.proposal_std_m).powf(f as f32);
        let temp = cfg.temperature * (cfg.temperature_final / cfg.temperature).powf(f);
        moves.clear();
        jobs.clear();
        for t in &trajs {
            let w = &t.waypoints_m;
            let k = rng.random_range(0..w.len());
            let (u1, u2, u3): (f32, f32, f32) =
                (rng.random::<f32>().max(1e-12), rng.random(), rng.random());
            let r = sigma * (-2.0 * u1.ln()).sqrt();
            let _ = u3;
            let p = [
                w[k][0] + r * (std::f32::consts::TAU * u2).cos(),
                w[k][1] + r * (std::f32::consts::TAU * u2).sin(),
            ];
            let before = (k > 0).then(|| {
                jobs.push((w[k - 1], p));
                jobs.len() - 1
            });
            let after = (k + 1 < w.len()).then(|| {
                jobs.push((p, w[k + 1]));
                jobs.len() - 1
            });
            moves.push(Move {
                k,
                p,
                before,
                after,
            });
        }
        patches(map, desc, &jobs, &mut ph, &mut pm);
        let new_patch = |q: usize| {
            (
                &ph[q * cells..(q + 1) * cells],
                &pm[q * cells..(q + 1) * cells],
            )
        };
        // The changed segments of every chain, in one batch.
        batch.len = 0;
        for v in [
            &mut batch.h_c,
            &mut batch.m_c,
            &mut batch.h_p,
            &mut batch.m_p,
        ] {
            v.clear();
        }
        batch.yaw.clear();
        owners.clear();
        for (c, t) in trajs.iter().enumerate() {
            let Move {
                k,
                p,
                before,
                after,
            } = moves[c];
            moved.clear();
            moved.extend_from_slice(&t.waypoints_m);
            moved[k] = p;
            let last = t.num_segments() - 1;
            if let Some(q) = before {
                // Segment k - 1: new patch, cached previous.
                let i = k - 1;
                let prev = (i > 0).then(|| (cache.h(c, i - 1), cache.m(c, i - 1)));
                push_segment(&mut batch, &moved, i, new_patch(q), prev);
                owners.push((c, i));
            }
            if let Some(q) = after {
                // Segment k: new patch, previous new as well.
                push_segment(&mut batch, &moved, k, new_patch(q), before.map(new_patch));
                owners.push((c, k));
                if k < last {
                    // Segment k + 1: cached patch, new previous.
                    let i = k + 1;
                    push_segment(
                        &mut batch,
                        &moved,
                        i,
                        (cache.h(c, i), cache.m(c, i)),
                        Some(new_patch(q)),
                    );
                    owners.push((c, i));
                }
            }
        }
        let s = scorer.score(&batch);
        evals += batch.len as u64;
        let mut at = 0;
        for c in 0..n {
            let Move {
                k,
                p,
                before,
                after,
            } = moves[c];
            new_d.clear();
            new_d.extend_from_slice(&d[c]);
            while at < owners.len() && owners[at].0 == c {
                new_d[owners[at].1] = s[at];
                at += 1;
            }
            let t = &mut trajs[c];
            let old = t.waypoints_m[k];
            t.waypoints_m[k] = p;
            let new_e = energy_of(energy.energy(t), &new_d, targets[c]);
            proposed += 1;
            if mh_accept(new_e - e[c], temp, rng.random()) {
                accepted += 1;
                d[c].copy_from_slice(&new_d);
                e[c] = new_e;
                for (q, i) in [(before, k.wrapping_sub(1)), (after, k)] {
                    if let Some(q) = q {
                        let (h, m) = new_patch(q);
                        cache.h[c][i * cells..(i + 1) * cells].copy_from_slice(h);
                        cache.m[c][i * cells..(i + 1) * cells].copy_from_slice(m);
                    }
                }
            } else {
                t.waypoints_m[k] = old;
            }
        }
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
            seconds: t0.elapsed().as_secs_f64(),
        },
    })
}
