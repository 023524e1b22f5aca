//! The closed loop without a simulator: evaluation environments get random
//! feasible trajectories, their segments are labelled by the known-answer
//! capability model, and an update refits the evaluator and replaces the task
//! set with feasible sampled trajectories of moderate predicted difficulty.

use tacl_curriculum::tacl::{TaclConfig, Trigger};
use tacl_descriptors::SegmentRef;

mod common;
use common::{fill_labels, map_a, new_loop, quick_config, torch_turn};

#[test]
fn an_update_refits_and_samples_feasible_tasks_and_the_state_round_trips() {
    let _turn = torch_turn(1);
    let (map, energy) = map_a();
    let cfg = quick_config(128, 64, 30, 40);
    let mut t = new_loop(cfg.clone(), energy.clone()).unwrap();
    assert_eq!(t.eval_envs(), 2);
    // Too early, and too few labels: nothing happens.
    assert!(t.maybe_update(3).unwrap().is_none());
    fill_labels(&mut t, &map, 128);
    assert!(t.maybe_update(4).unwrap().is_none(), "not before the gap");
    let rec = t.maybe_update(10).unwrap().expect("scheduled update");
    assert_eq!(rec.log.update, 1);
    assert_eq!(rec.log.trigger, Trigger::Schedule);
    assert!(rec.log.adopted);
    let log = rec.refit().expect("an update refits").clone();
    assert!(log.accuracy.unwrap() > 0.6, "{log:?}");
    assert_eq!(rec.trajectories.len(), 64);
    assert!(rec.trajectories.iter().all(|tr| energy.is_feasible(tr)));
    assert!(
        (0.05..0.95).contains(&log.mean_predicted_difficulty),
        "{log:?}"
    );
    assert_eq!(t.tasks(), &rec.trajectories[..]);
    // The sampler read the evaluator corrected to the labels' failure rate.
    assert!((0.0..0.5).contains(&log.label_failure_rate), "{log:?}");
    let expected = tacl_curriculum::models::prior_logit_shift(log.label_failure_rate);
    assert!((log.prior_logit_shift - expected).abs() < 1e-6, "{log:?}");
    assert!(log.prior_logit_shift < 0.0);
    // Curriculum environments now draw from the new set.
    let tr = t.next_task(7).unwrap();
    assert!(
        rec.trajectories
            .iter()
            .any(|x| x.waypoints_m == tr.waypoints_m)
    );

    // The state and the model round-trip into a fresh loop.
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("cvae.safetensors");
    t.save_model(&w).unwrap();
    let state = t.state();
    let mut u = new_loop(cfg, energy).unwrap();
    u.restore(serde_json::from_str(&serde_json::to_string(&state).unwrap()).unwrap());
    u.load_model(&w).unwrap();
    assert_eq!(u.tasks(), t.tasks());
    assert_eq!(u.label_counts(), t.label_counts());
    assert_eq!(u.state().prior_logit_shift, state.prior_logit_shift);
    let probe: Vec<SegmentRef> = (0..t.tasks()[0].num_segments())
        .map(|i| SegmentRef::of(&t.tasks()[0], i))
        .collect();
    assert_eq!(u.predict_segments(&probe), t.predict_segments(&probe));
}

#[test]
fn an_easy_start_and_an_untrusted_evaluator_keep_the_task_set_on_flat_ground() {
    let _turn = torch_turn(1);
    let (map, energy) = map_a();
    let crossed = |t: &tacl_tasks::Trajectory| {
        t.waypoints_m
            .windows(2)
            .map(|w| map.range_along_m(w[0], w[1]))
            .fold(0.0f32, f32::max)
    };
    let cfg = TaclConfig {
        initial_max_crossed_m: 0.05,
        // No evaluator reaches this on noisy labels: every update is kept.
        min_adopt_accuracy: 0.999,
        ..quick_config(64, 64, 10, 5)
    };
    let mut t = new_loop(cfg.clone(), energy.clone()).unwrap();
    let start = t.tasks().to_vec();
    assert_eq!(start.len(), 64);
    assert!(start.iter().all(|tr| crossed(tr) <= 0.05));
    // The paper's random start crosses platforms.
    let any = new_loop(
        TaclConfig {
            initial_max_crossed_m: 0.0,
            ..cfg.clone()
        },
        energy.clone(),
    )
    .unwrap();
    assert!(any.tasks().iter().any(|tr| crossed(tr) > 0.05));

    fill_labels(&mut t, &map, 64);
    let rec = t.maybe_update(10).unwrap().expect("scheduled update");
    assert!(!rec.log.adopted, "{rec:?}");
    assert!(rec.refit().unwrap().accuracy.unwrap() < 0.999);
    assert_eq!(t.tasks(), &start[..], "the set stays");
    assert_eq!(rec.trajectories, start);
    assert_eq!(rec.difficulties.len(), 64);
    assert!(
        rec.difficulties
            .iter()
            .flatten()
            .all(|d| (0.0..=1.0).contains(d))
    );
    assert_eq!(t.updates(), 1);
    assert!(t.is_fitted());
    // Within the gap nothing happens; at the next schedule it is asked again.
    assert!(t.maybe_update(12).unwrap().is_none());
    assert!(t.maybe_update(20).unwrap().is_some());

    // A gate without held-out labels is refused, naming the field.
    let e = new_loop(
        TaclConfig {
            holdout_fraction: 0.0,
            ..cfg
        },
        energy,
    )
    .err()
    .expect("refused")
    .to_string();
    assert!(e.contains("min_adopt_accuracy"), "{e}");
}
