//! The curriculum's files: a start record carries no refit, an update record
//! and the loop's state read back as written, through the same types.

use tacl_curriculum::records::{Refit, TaclState, Trigger, UpdateLog, UpdateRecord};
use tacl_tasks::Trajectory;

fn task(id: u64) -> Trajectory {
    Trajectory {
        id,
        waypoints_m: vec![[1.0, 1.0], [2.5, 1.25], [3.0, 2.0]],
        level: None,
    }
}

#[test]
fn records_round_trip_and_the_start_set_has_no_refit() {
    let dir = tempfile::tempdir().unwrap();
    let start = UpdateRecord::start(&[task(0)]);
    let p = start.write(dir.path()).unwrap();
    assert!(p.ends_with("curriculum/update_0000.json"));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    let keys: Vec<&str> = v["log"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    assert_eq!(keys, ["adopted", "iteration", "trigger", "update"]);
    assert_eq!(v["log"]["trigger"], "start");

    let update = UpdateRecord {
        log: UpdateLog {
            update: 1,
            iteration: 100,
            trigger: Trigger::Schedule,
            adopted: false,
            refit: Some(Refit {
                completion: 0.5,
                train_labels: 128,
                accuracy: Some(0.75),
                label_failure_rate: 0.25,
                prior_logit_shift: -1.0986123,
                ..Default::default()
            }),
        },
        trajectories: vec![task(1), task(2)],
        difficulties: vec![vec![0.25, 0.5], vec![0.125, 1.0]],
    };
    update.write(dir.path()).unwrap();
    // Not a record: skipped.
    std::fs::write(dir.path().join("curriculum/notes.json"), "[1, 2]").unwrap();
    let back = UpdateRecord::read_all(dir.path());
    assert_eq!(back, vec![start, update]);
    assert!(back[0].refit().is_none());

    let state = TaclState {
        tasks: vec![task(3)],
        updates: 1,
        fitted: true,
        next_id: 9,
        ..Default::default()
    };
    state.write(dir.path()).unwrap();
    assert_eq!(TaclState::read(dir.path()).unwrap(), state);
    std::fs::write(dir.path().join("tacl_state.json"), "{").unwrap();
    let e = TaclState::read(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("tacl_state.json") && e.contains("corrupt"),
        "{e}"
    );
}
