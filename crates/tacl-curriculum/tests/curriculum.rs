//! The curriculum's parts on known cases: the MH rule, balanced queues,
//! HCL-E promotion and demotion, the sampler reaching low energy under a
//! synthetic scorer, model weights of the wrong shape, and bad settings.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::hcl::HclRule;
use tacl_curriculum::models::{CvaeEvaluator, DifficultyModel, ModelConfig, NoCvaeEvaluator};
use tacl_curriculum::queues::BalancedQueues;
use tacl_curriculum::sampler::{self, McmcConfig, SegmentScorer, mh_accept};
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, SegmentRef, describe};
use tacl_tasks::{FeasibilityConfig, HardEnergy, RandomFeasibleSampler, SamplerConfig};
use tacl_terrain::{HeightMap, TerrainLayers, TraversabilityConfig};
use tch::Device;

#[test]
fn the_prior_correction_maps_balanced_odds_to_the_label_rate() {
    use tacl_curriculum::models::{prior_logit_shift, shift_probabilities};
    // A balanced-prior 1/2 becomes the label failure rate itself; a rate of
    // 1/2 changes nothing.
    assert_eq!(prior_logit_shift(0.5), 0.0);
    for rate in [0.05, 0.2, 0.8] {
        let mut p = [0.5f32];
        shift_probabilities(&mut p, prior_logit_shift(rate));
        assert!((p[0] as f64 - rate).abs() < 1e-5, "{rate}: {}", p[0]);
    }
    // Odds scale by rate / (1 - rate): p = 0.9 (odds 9) at rate 0.1 (odds
    // 1/9) gives odds 1, p = 0.5; order is kept.
    let mut p = [0.2f32, 0.9, 0.99];
    shift_probabilities(&mut p, prior_logit_shift(0.1));
    assert!((p[1] - 0.5).abs() < 1e-5, "{p:?}");
    assert!(p[0] < p[1] && p[1] < p[2]);
    // Extreme rates are clamped to [0.01, 0.99], not infinite.
    assert!(prior_logit_shift(0.0).is_finite() && prior_logit_shift(1.0).is_finite());
}

#[test]
fn the_mh_rule() {
    // Lower or equal energy: always, whatever u.
    for u in [0.0, 0.5, 0.999_999] {
        assert!(mh_accept(-1.0, 1e-9, u));
        assert!(mh_accept(0.0, 1e-9, u));
    }
    // Higher energy at a temperature near 0: never.
    for u in [0.0, 1e-12, 0.5] {
        assert!(!mh_accept(1e-3, 1e-9, u));
    }
    // In between: exp(-1) = 0.3679.
    assert!(mh_accept(1.0, 1.0, 0.36));
    assert!(!mh_accept(1.0, 1.0, 0.37));
}

fn seg(x: f32) -> SegmentRef {
    SegmentRef {
        prev: None,
        start: [x, 0.0],
        end: [x + 1.0, 0.0],
    }
}

#[test]
fn queues_stay_balanced_and_first_in_first_out() {
    let mut q = BalancedQueues::new(3).unwrap();
    for i in 0..10 {
        q.push(seg(i as f32), false);
    }
    q.push(seg(100.0), true);
    assert_eq!(q.lens(), (3, 1));
    let b = q.balanced();
    assert_eq!(b.len(), 2);
    assert_eq!(b.iter().filter(|x| x.1).count(), 1);
    // The success kept is the newest one.
    assert_eq!(b.iter().find(|x| !x.1).unwrap().0.start[0], 9.0);
    for i in 0..5 {
        q.push(seg(200.0 + i as f32), true);
    }
    let b = q.balanced();
    assert_eq!(b.len(), 6);
    assert_eq!(b.iter().filter(|x| x.1).count(), 3);
    // Oldest failures left first: 100, 200, 201 are gone.
    let mut kept: Vec<f32> = b.iter().filter(|x| x.1).map(|x| x.0.start[0]).collect();
    kept.sort_by(f32::total_cmp);
    assert_eq!(kept, vec![202.0, 203.0, 204.0]);
    assert!(
        BalancedQueues::new(0)
            .unwrap_err()
            .to_string()
            .contains("queue_size")
    );
}

#[test]
fn hcl_promotes_demotes_and_wraps() {
    let r = HclRule::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // vx 0.5 m/s x 20 s = 10 m: promotion beyond 8 m, demotion below 4 m.
    assert_eq!(r.next_level(3, 8.5, 0.5, &mut rng), 4);
    assert_eq!(r.next_level(3, 7.9, 0.5, &mut rng), 3);
    assert_eq!(r.next_level(3, 4.1, 0.5, &mut rng), 3);
    assert_eq!(r.next_level(3, 3.9, 0.5, &mut rng), 2);
    assert_eq!(r.next_level(0, 0.0, 0.5, &mut rng), 0);
    // A faster command needs a longer walk.
    assert_eq!(r.next_level(3, 8.5, 0.8, &mut rng), 3);
    // Solving the top level sends the robot to a random level.
    let levels: std::collections::HashSet<u32> = (0..200)
        .map(|_| r.next_level(9, 20.0, 0.3, &mut rng))
        .collect();
    assert!(
        levels.len() > 5 && levels.iter().all(|&l| l < 10),
        "{levels:?}"
    );
}

/// A synthetic evaluator that reads the segment length from the mask: the
/// difficulty grows linearly from 0.06 at 0.8 m to 0.89 at 2.0 m, so every
/// target in [0.2, 0.8] has its segment length.
struct ByLength;

impl SegmentScorer for ByLength {
    fn score(&self, b: &DescriptorBatch) -> Vec<f32> {
        (0..b.len)
            .map(|i| {
                let c = b.cells;
                let covered: f32 = b.m_c[i * c..(i + 1) * c].iter().sum::<f32>() / c as f32;
                ((covered - 0.3) / 0.6).clamp(0.0, 1.0)
            })
            .collect()
    }
}

/// Reads every part of a descriptor (both patches, both masks, the yaw).
struct ByEverything;

impl SegmentScorer for ByEverything {
    fn score(&self, b: &DescriptorBatch) -> Vec<f32> {
        let c = b.cells;
        (0..b.len)
            .map(|i| {
                let r = i * c..(i + 1) * c;
                let dot = |v: &[f32], w: f32| {
                    v.iter()
                        .enumerate()
                        .map(|(k, x)| x * (1.0 + (k as f32 * w).sin()))
                        .sum::<f32>()
                };
                let x = dot(&b.h_c[r.clone()], 0.7) - 0.5 * dot(&b.h_p[r.clone()], 1.3)
                    + 0.01 * dot(&b.m_c[r.clone()], 0.3)
                    + 0.02 * dot(&b.m_p[r], 0.9)
                    + b.yaw[i];
                1.0 / (1.0 + (-x).exp())
            })
            .collect()
    }
}

#[test]
fn the_sampler_reaches_low_energy_on_a_synthetic_evaluator() {
    // A ramp along x (any map will do: the scorer reads segment lengths).
    let (nx, ny) = (401, 201);
    let h: Vec<f32> = (0..nx * ny).map(|k| (k % nx) as f32 * 0.05 * 0.2).collect();
    let map = HeightMap::new("ramp", nx, ny, 0.05, [0.0, 0.0], h).unwrap();
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default()).unwrap();
    let energy = HardEnergy::new(
        map,
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )
    .unwrap();
    let mut rs = RandomFeasibleSampler::new(energy.clone(), SamplerConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let init: Vec<_> = (0..64).map(|_| rs.sample(&mut rng).unwrap()).collect();
    // The MH chain alone, from random feasible trajectories.
    let cfg = McmcConfig {
        chains: 64,
        iterations: 300,
        init_candidates: 0,
        ..Default::default()
    };
    let scorer = ByLength;
    let out = sampler::run(
        &energy,
        &DescriptorConfig::default(),
        &scorer,
        &init,
        &cfg,
        5,
    )
    .unwrap();
    let s = &out.stats;
    assert!(s.final_energy < 0.5 * s.initial_energy, "{s:?}");
    assert!(s.final_mismatch < 0.05, "{s:?}");
    assert_eq!(s.infeasible, 0, "{s:?}");
    assert!(s.acceptance > 0.0 && s.acceptance < 1.0, "{s:?}");
    // Same seed, same chains.
    let again = sampler::run(
        &energy,
        &DescriptorConfig::default(),
        &scorer,
        &init,
        &cfg,
        5,
    )
    .unwrap();
    assert_eq!(again.trajectories, out.trajectories);

    // The greedy start: feasible chains of the same shape that start closer
    // to their targets than random ones.
    let greedy = McmcConfig {
        init_candidates: 32,
        ..cfg.clone()
    };
    let g = sampler::run(
        &energy,
        &DescriptorConfig::default(),
        &scorer,
        &init,
        &greedy,
        5,
    )
    .unwrap();
    assert!(
        g.stats.initial_energy < 0.5 * s.initial_energy,
        "{:?} vs {s:?}",
        g.stats
    );
    assert!(g.stats.final_mismatch < 0.05, "{:?}", g.stats);
    assert_eq!(g.stats.infeasible, 0);
    assert!(
        g.trajectories
            .iter()
            .all(|t| t.waypoints_m.len() == init[0].waypoints_m.len())
    );
    // Each chain draws from its own stream: one thread gives the same chains
    // as several.
    for threads in [1, 3] {
        let other = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                sampler::run(
                    &energy,
                    &DescriptorConfig::default(),
                    &scorer,
                    &init,
                    &greedy,
                    5,
                )
            })
            .unwrap();
        assert_eq!(other.trajectories, g.trajectories, "{threads} threads");
    }

    // The sampler reuses the patches a move leaves alone; what it scored must
    // be what a full description of its final chains scores.
    let out = sampler::run(
        &energy,
        &DescriptorConfig::default(),
        &ByEverything,
        &init,
        &McmcConfig {
            chains: 64,
            iterations: 100,
            ..Default::default()
        },
        6,
    )
    .unwrap();
    let segs = tacl_descriptors::segments_of(&out.trajectories);
    let mut b = DescriptorBatch::new(DescriptorConfig::default().cells());
    describe(energy.map(), &DescriptorConfig::default(), &segs, &mut b);
    let fresh = ByEverything.score(&b);
    let logged: Vec<f32> = out.difficulties.iter().flatten().copied().collect();
    assert_eq!(fresh.len(), logged.len());
    for (a, b) in fresh.iter().zip(&logged) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    assert!(out.stats.acceptance > 0.0);

    // Bad target intervals and move probabilities are named.
    let intervals = [
        (0.5, 0.5, "sampler.alpha"),
        (0.8, 0.2, "sampler.alpha"),
        (-0.1, 0.5, "sampler.alpha"),
        (0.2, 1.5, "sampler.beta"),
    ]
    .map(|(a, b, field)| {
        let bad = McmcConfig {
            alpha: a,
            beta: b,
            ..Default::default()
        };
        (bad, field)
    });
    let moves = McmcConfig {
        translate_prob: 0.9,
        rotate_prob: 0.5,
        ..Default::default()
    };
    for (bad, field) in intervals
        .into_iter()
        .chain([(moves, "sampler.translate_prob")])
    {
        let e = sampler::run(
            &energy,
            &DescriptorConfig::default(),
            &scorer,
            &init,
            &bad,
            5,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(field), "{e}");
    }
}

#[test]
fn model_weights_round_trip_and_the_wrong_shape_is_refused() {
    let d = DescriptorConfig::default();
    let map = HeightMap::flat(100, 100, 0.05, [0.0, 0.0], 0.0);
    let segs: Vec<SegmentRef> = (0..8).map(|i| seg(0.3 * i as f32)).collect();
    let mut b = DescriptorBatch::new(d.cells());
    describe(&map, &d, &segs, &mut b);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cvae.safetensors");
    tch::manual_seed(1);
    let a = CvaeEvaluator::new(d.cells(), ModelConfig::default(), Device::Cpu).unwrap();
    a.save(&p).unwrap();
    tch::manual_seed(2);
    let mut c = CvaeEvaluator::new(d.cells(), ModelConfig::default(), Device::Cpu).unwrap();
    assert_ne!(a.predict(&b), c.predict(&b));
    c.load(&p).unwrap();
    assert_eq!(a.predict(&b), c.predict(&b));
    let mut wrong = CvaeEvaluator::new(
        d.cells(),
        ModelConfig {
            latent: 4,
            ..Default::default()
        },
        Device::Cpu,
    )
    .unwrap();
    let e = wrong.load(&p).unwrap_err().to_string();
    assert!(e.contains("cvae.safetensors"), "{e}");
    let mut other =
        NoCvaeEvaluator::new(d.rows, d.cols, ModelConfig::default(), Device::Cpu).unwrap();
    assert!(other.load(&p).is_err());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let y = vec![0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0];
    let st = other.fit(&b, &y, &mut rng);
    assert_eq!(st.samples, 8);
    assert_eq!(other.predict(&b).len(), 8);
}

/// The CPU prediction path (factorised first layer, mask tables, previous
/// patches projected once per run) against the libtorch forward pass, on
/// descriptors of a rough map (prefix masks, first segments with flat
/// previous patches), runs of repeated previous patches, and masks that are
/// not prefixes (the exact per-cell path).
#[test]
fn the_cpu_prediction_matches_libtorch() {
    use rand::Rng;
    let d = DescriptorConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (nx, ny) = (160, 120);
    let heights: Vec<f32> = (0..nx * ny).map(|_| rng.random_range(-0.3..0.3)).collect();
    let map = HeightMap::new("rough", nx, ny, 0.05, [0.0, 0.0], heights).unwrap();
    let mut segs = Vec::new();
    for _ in 0..700 {
        let p = |rng: &mut ChaCha8Rng| [rng.random_range(0.5..7.5), rng.random_range(0.5..5.5)];
        let (a, b) = (p(&mut rng), p(&mut rng));
        let prev = rng.random_bool(0.7).then(|| p(&mut rng));
        segs.push(SegmentRef {
            prev,
            start: a,
            end: b,
        });
    }
    segs[256].prev = Some([4.0, 3.0]);
    let mut b = DescriptorBatch::new(d.cells());
    describe(&map, &d, &segs, &mut b);
    let c = d.cells();
    // Runs of one previous patch (the greedy start's candidates), enough of
    // them in one 256-row chunk for it to project each distinct patch once;
    // the other chunks project theirs in place.
    let src = b.h_p[256 * c..257 * c].to_vec();
    assert!(src.iter().any(|&v| v != 0.0));
    for i in 256..450 {
        b.h_p[i * c..(i + 1) * c].copy_from_slice(&src);
        b.m_p[i * c..(i + 1) * c].fill(1.0);
    }
    // Masks of any shape.
    for i in 500..560 {
        for v in &mut b.m_c[i * c..(i + 1) * c] {
            *v = rng.random_range(0.0..1.0);
        }
        b.m_p[i * c + 7] = 0.5;
    }
    tch::manual_seed(4);
    let mut m = CvaeEvaluator::new(
        c,
        ModelConfig {
            epochs: 2,
            ..Default::default()
        },
        Device::Cpu,
    )
    .unwrap();
    let y: Vec<f32> = (0..b.len).map(|i| (i % 3 == 0) as u8 as f32).collect();
    m.fit(&b, &y, &mut rng);
    let (fast, reference) = (m.predict(&b), m.predict_libtorch(&b));
    assert_eq!(fast.len(), b.len);
    let worst = fast
        .iter()
        .zip(&reference)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "largest difference {worst}");
    // The predictions are not all alike (the comparison means something).
    let spread = reference.iter().fold(0.0f32, |a, &x| a.max(x))
        - reference.iter().fold(1.0f32, |a, &x| a.min(x));
    assert!(spread > 0.01, "spread {spread}");
}
