//! A replay (what `tacl render` and `tacl view` play) acts with the action
//! delay the checkpoint trained with, unless told otherwise.

use std::path::Path;

use tacl_eval::{Protocol, ProtocolConfig};
use tacl_render::replay::Replay;

/// Study 3a's final TACL policy: 9 766 iterations, the last 1 766 with a
/// one-step delay (`runner.action_delay_from_iteration = 8000`).
const STUDY_3A_RUN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../docs/results/study-3a-map-hcl/in-progress/runs/tacl-seed1"
);

#[test]
fn a_replay_uses_the_checkpoints_delay_and_takes_an_override_in_range() {
    let mut r = Replay::open(
        Path::new(STUDY_3A_RUN),
        None,
        Protocol::Approach,
        &ProtocolConfig::default(),
        None,
        1,
    )
    .unwrap();
    assert_eq!(r.action_delay_steps(), 1);
    r.set_action_delay(0).unwrap();
    assert_eq!(r.action_delay_steps(), 0);
    let e = r.set_action_delay(8).unwrap_err().to_string();
    assert!(e.contains("--action-delay") && e.contains("[0, 7]"), "{e}");
    assert_eq!(r.action_delay_steps(), 0, "a refused delay changes nothing");
}
