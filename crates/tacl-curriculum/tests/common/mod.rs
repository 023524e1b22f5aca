//! Helpers of the loop's tests.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::synthetic::CapabilityModel;
use tacl_curriculum::tacl::{Tacl, TaclConfig};
use tacl_descriptors::SegmentRef;
use tacl_tasks::{FeasibilityConfig, HardEnergy, SamplerConfig};
use tacl_terrain::generate::map_a::{MapAConfig, generate};
use tacl_terrain::{HeightMap, TerrainLayers, TraversabilityConfig};

/// The default map-a (seed 1) and its feasibility energy.
pub fn map_a() -> (HeightMap, HardEnergy) {
    let map = generate(&MapAConfig::default(), 1).unwrap().map;
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default()).unwrap();
    let energy = HardEnergy::new(
        map.clone(),
        layers.traversable,
        FeasibilityConfig::default(),
    )
    .unwrap();
    (map, energy)
}

/// A TACL loop (CVAE evaluator) for 8 environments, seed 3.
pub fn new_loop(cfg: TaclConfig, energy: HardEnergy) -> tacl_curriculum::Result<Tacl> {
    Tacl::new(cfg, energy, SamplerConfig::default(), 8, true, 3)
}

/// A loop configuration small enough for a test: updates every 10
/// iterations (5 apart at the least), a quarter of the labels held out,
/// `chains` chains of `iterations` MH steps, `epochs` passes of the fit.
pub fn quick_config(
    min_labels_per_class: usize,
    chains: usize,
    iterations: usize,
    epochs: usize,
) -> TaclConfig {
    let mut cfg = TaclConfig {
        update_every_iterations: 10,
        min_update_gap_iterations: 5,
        min_labels_per_class,
        holdout_fraction: 0.25,
        ..Default::default()
    };
    cfg.sampler.chains = chains;
    cfg.sampler.iterations = iterations;
    cfg.model.epochs = epochs;
    cfg
}

/// libtorch's generator is global to the process (the CVAE's fit draws from
/// it): the tests of one binary take turns, each seeding it first.
pub static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Takes the turn and seeds libtorch's generator.
pub fn torch_turn(seed: i64) -> std::sync::MutexGuard<'static, ()> {
    let g = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::manual_seed(seed);
    g
}

/// Runs episodes of 8 environments, labelled by the known-answer capability
/// model, until both queues hold `n` labels.
pub fn fill_labels(t: &mut Tacl, map: &tacl_terrain::HeightMap, n: usize) {
    let truth = CapabilityModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut episodes = 0;
    while t.label_counts().0.min(t.label_counts().1) < n {
        let tr = t.next_task(episodes % 8).unwrap();
        let mut reached = 0;
        for i in 0..tr.num_segments() {
            let p = truth.failure_probability(map, &SegmentRef::of(&tr, i));
            let ok = rng.random::<f32>() >= p;
            t.record_segment(tr.id, i, ok);
            if !ok {
                break;
            }
            reached += 1;
        }
        t.record_episode(tr.id, reached as f32 / tr.num_segments() as f32);
        episodes += 1;
        assert!(episodes < 200_000, "labels never balanced");
    }
}
