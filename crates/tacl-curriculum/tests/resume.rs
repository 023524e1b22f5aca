//! Resuming the loop: a restored state holds the same label queues (the
//! failure queue keeps labels older than the state's window of recent
//! labels) and makes the same update from the same draws.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::synthetic::CapabilityModel;
use tacl_curriculum::tacl::{Tacl, TaclConfig};
use tacl_descriptors::SegmentRef;

mod common;
use common::{fill_labels, map_a, new_loop, quick_config, torch_turn};

#[test]
fn a_restored_loop_holds_the_same_queues_and_makes_the_same_update() {
    let _turn = torch_turn(1);
    let (map, energy) = map_a();
    // Small queues, so that the failure queue keeps labels older than the
    // window of recent labels (2 x queue_size) that the state also holds.
    let cfg = TaclConfig {
        queue_size: 64,
        ..quick_config(32, 32, 10, 5)
    };
    let new = || new_loop(cfg.clone(), energy.clone());
    let mut t = new().unwrap();
    fill_labels(&mut t, &map, 64);
    // ... and then as many labels again as the window.
    let (s0, f0) = t.label_counts();
    fill_labels_more(&mut t, &map, 2 * 64);
    assert_eq!(t.label_counts(), (s0.max(64), f0.max(64)));
    let state = t.state();
    assert_eq!(state.labels.len(), 128);
    let state: tacl_curriculum::tacl::TaclState =
        serde_json::from_str(&serde_json::to_string(&state).unwrap()).unwrap();

    let mut u = new().unwrap();
    u.restore(state.clone());
    assert_eq!(u.label_counts(), t.label_counts());
    assert_eq!(u.state().failure_queue, t.state().failure_queue);
    assert_eq!(u.state().next_id, t.state().next_id);
    // A state without the queues (the old format) rebuilds them from the
    // window alone, and loses failures: what the saved queues are for.
    let mut old = new().unwrap();
    old.restore(tacl_curriculum::tacl::TaclState {
        success_queue: vec![],
        failure_queue: vec![],
        ..state
    });
    assert!(
        old.label_counts().1 < t.label_counts().1,
        "the window held every failure: {:?} vs {:?}",
        old.label_counts(),
        t.label_counts()
    );

    // From the same draws the two make the same update.
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("cvae.safetensors");
    t.save_model(&w).unwrap();
    u.load_model(&w).unwrap();
    t.reseed(9);
    u.reseed(9);
    tch::manual_seed(5);
    let a = t.maybe_update(10).unwrap().expect("update");
    tch::manual_seed(5);
    let b = u.maybe_update(10).unwrap().expect("update");
    let (fa, fb) = (a.refit().unwrap(), b.refit().unwrap());
    assert_eq!(fa.train_labels, fb.train_labels);
    assert_eq!(fa.accuracy, fb.accuracy);
    assert_eq!(a.trajectories, b.trajectories);
}

/// [`fill_labels`] past full queues: `n` more labels.
fn fill_labels_more(t: &mut Tacl, map: &tacl_terrain::HeightMap, n: usize) {
    let truth = CapabilityModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut added = 0;
    let mut episodes = 0;
    while added < n {
        let tr = t.next_task(episodes % 2).unwrap();
        for i in 0..tr.num_segments() {
            if added == n {
                break;
            }
            let p = truth.failure_probability(map, &SegmentRef::of(&tr, i));
            let ok = rng.random::<f32>() >= p;
            t.record_segment(tr.id, i, ok);
            added += 1;
            if !ok {
                break;
            }
        }
        t.record_episode(tr.id, 0.0);
        episodes += 1;
    }
}
