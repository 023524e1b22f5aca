//! Helpers of the loop's tests.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::synthetic::CapabilityModel;
use tacl_curriculum::tacl::Tacl;
use tacl_descriptors::SegmentRef;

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
