//! Helpers of the loop's tests.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::synthetic::CapabilityModel;
use tacl_curriculum::tacl::Tacl;
use tacl_descriptors::SegmentRef;

/// libtorch's generator is global to the process (the CVAE's fit draws from
/// it): the tests of one binary take turns, each seeding it first.
pub static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Takes the turn and seeds libtorch's generator.
pub fn torch_turn(seed: i64) -> std::sync::MutexGuard<'static, ()> {
    let g = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tacl_learn::tch::manual_seed(seed);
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
