//! The chains of one sampler run and their phases: the start (greedy
//! construction, every segment's patch and difficulty), each iteration's
//! proposals, the batch of changed segments, its scoring and the MH steps,
//! and the run's statistics.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, clear_previous, relative_yaw_rad};
use tacl_tasks::{HardEnergy, Trajectory};

use super::construct::construct;
use super::patches::{PatchCache, patches, push_segment};
use super::proposal::{Move, propose};
use super::{McmcConfig, Sampled, SamplerStats, SegmentScorer, mh_accept};

/// One iteration's proposal scales and temperature.
pub(super) struct Step {
    pub(super) sigma_m: f32,
    pub(super) rot_std_rad: f32,
    pub(super) temp: f64,
}

/// What the run counts.
#[derive(Default)]
struct Counters {
    evals: u64,
    construct_evals: u64,
    patches: u64,
    construct_s: f64,
    patch_s: f64,
    score_s: f64,
    proposed: u64,
    accepted: u64,
    initial_energy: f64,
}

type Job = ([f32; 2], [f32; 2]);

/// Every chain's state and the buffers its iterations reuse.
pub(super) struct Chains {
    trajs: Vec<Trajectory>,
    /// Each chain's proposal (swapped with its waypoints while scored).
    cands: Vec<Vec<[f32; 2]>>,
    targets: Vec<f32>,
    /// Predicted difficulty of every segment, and the changed ones' old
    /// values for a rejection.
    d: Vec<Vec<f32>>,
    old_d: Vec<Vec<f32>>,
    /// Energies.
    e: Vec<f64>,
    cache: PatchCache,
    rngs: Vec<ChaCha8Rng>,
    moves: Vec<Move>,
    /// Chain `c`'s rows of the batch are `first_row[c]..first_row[c + 1]`,
    /// `owners[r]` the (chain, segment) of row `r`.
    first_row: Vec<usize>,
    owners: Vec<(usize, usize)>,
    jobs: Vec<Job>,
    ph: Vec<f32>,
    pm: Vec<f32>,
    batch: DescriptorBatch,
    count: Counters,
}

fn energy_of(hard: f64, d: &[f32], target: f32) -> f64 {
    hard + d.iter().map(|&x| (x - target).abs() as f64).sum::<f64>()
}

impl Chains {
    /// The chains from `init` (or their greedy construction), every
    /// segment's patch and difficulty, and each chain's random stream.
    pub(super) fn start(
        energy: &HardEnergy,
        desc: &DescriptorConfig,
        scorer: &dyn SegmentScorer,
        init: &[Trajectory],
        cfg: &McmcConfig,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let n = cfg.chains;
        let cells = desc.cells();
        let mut trajs: Vec<Trajectory> = (0..n).map(|c| init[c % init.len()].clone()).collect();
        for (c, t) in trajs.iter_mut().enumerate() {
            t.id = c as u64;
        }
        let targets: Vec<f32> = (0..n).map(|_| cfg.draw_target(rng)).collect();
        let mut count = Counters::default();
        if cfg.init_candidates > 0 {
            let tc = std::time::Instant::now();
            let scored;
            (trajs, scored) = construct(energy, desc, scorer, &trajs, &targets, cfg, rng);
            count.construct_s = tc.elapsed().as_secs_f64();
            count.evals += scored;
            // Every candidate scored is one patch sampled.
            count.patches += scored;
        }
        count.construct_evals = count.evals;
        let (cache, ph, pm) = initial_patches(energy.map(), desc, &trajs, &mut count);
        let mut batch = DescriptorBatch::new(cells);
        let d = score_all(scorer, &trajs, &cache, &mut batch, &mut count);
        let e: Vec<f64> = (0..n)
            .map(|c| energy_of(energy.energy(&trajs[c]), &d[c], targets[c]))
            .collect();
        count.initial_energy = e.iter().sum::<f64>() / n as f64;
        let base: u64 = rng.random();
        let rngs = (0..n)
            .map(|c| {
                let mut r = ChaCha8Rng::seed_from_u64(base);
                r.set_stream(c as u64);
                r
            })
            .collect();
        Self {
            cands: trajs.iter().map(|t| t.waypoints_m.clone()).collect(),
            old_d: d.iter().map(|x| Vec::with_capacity(x.len() + 1)).collect(),
            trajs,
            targets,
            d,
            e,
            cache,
            rngs,
            moves: vec![
                Move {
                    lo: 0,
                    hi: 0,
                    job: 0
                };
                n
            ],
            first_row: vec![0; n + 1],
            owners: Vec::with_capacity(3 * n),
            jobs: Vec::with_capacity(2 * n),
            ph,
            pm,
            batch,
            count,
        }
    }

    /// One MH iteration of every chain: proposals, the new patches, the
    /// changed segments scored in one batch, then each chain's step.
    pub(super) fn step(
        &mut self,
        energy: &HardEnergy,
        desc: &DescriptorConfig,
        scorer: &dyn SegmentScorer,
        cfg: &McmcConfig,
        step: &Step,
    ) {
        self.propose(cfg, step);
        let tp = std::time::Instant::now();
        patches(energy.map(), desc, &self.jobs, &mut self.ph, &mut self.pm);
        self.count.patch_s += tp.elapsed().as_secs_f64();
        self.count.patches += self.jobs.len() as u64;
        self.fill_changed_segments();
        let ts = std::time::Instant::now();
        let s = scorer.score(&self.batch);
        self.count.score_s += ts.elapsed().as_secs_f64();
        self.count.evals += self.batch.len as u64;
        self.count.accepted += self.mh_steps(energy, &s, step.temp);
        self.count.proposed += self.trajs.len() as u64;
    }

    /// Proposals in parallel, each chain on its own random stream, and the
    /// patches they need.
    fn propose(&mut self, cfg: &McmcConfig, step: &Step) {
        self.trajs
            .par_iter()
            .zip(self.cands.par_iter_mut())
            .zip(self.rngs.par_iter_mut())
            .zip(self.moves.par_iter_mut())
            .for_each(|(((t, cand), rng), mv)| {
                let (sigma, rot) = (step.sigma_m, step.rot_std_rad);
                let (lo, hi) = propose(&t.waypoints_m, cand, cfg, sigma, rot, rng);
                *mv = Move { lo, hi, job: 0 };
            });
        self.jobs.clear();
        for (mv, cand) in self.moves.iter_mut().zip(&self.cands) {
            mv.job = self.jobs.len();
            self.jobs
                .extend((mv.lo..mv.hi).map(|i| (cand[i], cand[i + 1])));
        }
    }

    /// The changed segments of every chain, in one batch, filled in
    /// parallel: new patches where a move made them, cached ones elsewhere.
    fn fill_changed_segments(&mut self) {
        let cells = self.cache.cells;
        self.owners.clear();
        for (c, t) in self.trajs.iter().enumerate() {
            let Move { lo, hi, .. } = self.moves[c];
            self.first_row[c] = self.owners.len();
            self.owners
                .extend((lo..(hi + 1).min(t.num_segments())).map(|i| (c, i)));
        }
        self.first_row[self.trajs.len()] = self.owners.len();
        self.batch.resize(self.owners.len());
        let (cache, cands, moves) = (&self.cache, &self.cands, &self.moves);
        let (ph, pm) = (&self.ph, &self.pm);
        let b = &mut self.batch;
        b.h_c
            .par_chunks_mut(cells)
            .zip(b.m_c.par_chunks_mut(cells))
            .zip(b.h_p.par_chunks_mut(cells))
            .zip(b.m_p.par_chunks_mut(cells))
            .zip(b.yaw.par_iter_mut())
            .zip(self.owners.par_iter())
            .with_min_len(64)
            .for_each(|(((((hc, mc), hp), mp), yaw), &(c, i))| {
                let Move { lo, hi, job } = moves[c];
                let patch_of = |i: usize| {
                    if (lo..hi).contains(&i) {
                        let q = job + i - lo;
                        (
                            &ph[q * cells..(q + 1) * cells],
                            &pm[q * cells..(q + 1) * cells],
                        )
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

    /// Every chain's MH step in parallel: its scores are the batch rows
    /// `first_row[c]..first_row[c + 1]` of `s`, written into its
    /// difficulties and taken back on a rejection. Returns the acceptances.
    fn mh_steps(&mut self, energy: &HardEnergy, s: &[f32], temp: f64) -> u64 {
        let cells = self.cache.cells;
        let (owners, first_row, moves) = (&self.owners, &self.first_row, &self.moves);
        let (ph, pm, targets) = (&self.ph, &self.pm, &self.targets);
        self.trajs
            .par_iter_mut()
            .zip(self.cands.par_iter_mut())
            .zip(self.rngs.par_iter_mut())
            .zip(self.d.par_iter_mut().zip(self.old_d.par_iter_mut()))
            .zip(self.e.par_iter_mut())
            .zip(self.cache.h.par_iter_mut().zip(self.cache.m.par_iter_mut()))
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
                        let q = job + i - lo;
                        let cell = i * cells..(i + 1) * cells;
                        ch[cell.clone()].copy_from_slice(&ph[q * cells..(q + 1) * cells]);
                        cm[cell].copy_from_slice(&pm[q * cells..(q + 1) * cells]);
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
            .sum::<u64>()
    }

    /// The chains' final states and the run's statistics (`seconds` in all).
    pub(super) fn finish(self, energy: &HardEnergy, seconds: f64) -> Sampled {
        let (n, c) = (self.trajs.len(), &self.count);
        let final_energy = self.e.iter().sum::<f64>() / n as f64;
        let final_mismatch = (0..n)
            .map(|k| {
                let d = &self.d[k];
                d.iter()
                    .map(|&x| (x - self.targets[k]).abs() as f64)
                    .sum::<f64>()
                    / d.len().max(1) as f64
            })
            .sum::<f64>()
            / n as f64;
        let infeasible = self.trajs.iter().filter(|t| !energy.is_feasible(t)).count();
        let stats = SamplerStats {
            acceptance: c.accepted as f64 / c.proposed.max(1) as f64,
            initial_energy: c.initial_energy,
            final_energy,
            final_mismatch,
            infeasible,
            segment_evals: c.evals,
            construct_evals: c.construct_evals,
            patches: c.patches,
            seconds,
            construct_seconds: c.construct_s,
            patch_seconds: c.patch_s,
            score_seconds: c.score_s,
        };
        Sampled {
            trajectories: self.trajs,
            targets: self.targets,
            difficulties: self.d,
            stats,
        }
    }
}

/// Every segment's patch of every chain, in the cache; also returns the
/// patch buffers for reuse.
fn initial_patches(
    map: &tacl_terrain::HeightMap,
    desc: &DescriptorConfig,
    trajs: &[Trajectory],
    count: &mut Counters,
) -> (PatchCache, Vec<f32>, Vec<f32>) {
    let cells = desc.cells();
    let jobs: Vec<Job> = trajs
        .iter()
        .flat_map(|t| t.waypoints_m.windows(2).map(|w| (w[0], w[1])))
        .collect();
    let (mut ph, mut pm) = (Vec::new(), Vec::new());
    patches(map, desc, &jobs, &mut ph, &mut pm);
    count.patches += jobs.len() as u64;
    let mut cache = PatchCache {
        cells,
        h: Vec::with_capacity(trajs.len()),
        m: Vec::with_capacity(trajs.len()),
    };
    let mut at = 0;
    for t in trajs {
        let k = t.num_segments() * cells;
        cache.h.push(ph[at..at + k].to_vec());
        cache.m.push(pm[at..at + k].to_vec());
        at += k;
    }
    (cache, ph, pm)
}

/// Every segment's difficulty, chain by chain.
fn score_all(
    scorer: &dyn SegmentScorer,
    trajs: &[Trajectory],
    cache: &PatchCache,
    batch: &mut DescriptorBatch,
    count: &mut Counters,
) -> Vec<Vec<f32>> {
    for (c, t) in trajs.iter().enumerate() {
        for i in 0..t.num_segments() {
            let prev = (i > 0).then(|| (cache.h(c, i - 1), cache.m(c, i - 1)));
            push_segment(
                batch,
                &t.waypoints_m,
                i,
                (cache.h(c, i), cache.m(c, i)),
                prev,
            );
        }
    }
    let scores = scorer.score(batch);
    count.evals += batch.len as u64;
    let mut d = Vec::with_capacity(trajs.len());
    let mut at = 0;
    for t in trajs {
        d.push(scores[at..at + t.num_segments()].to_vec());
        at += t.num_segments();
    }
    d
}
