//! What the environment refuses: robot files, tasks, actions and
//! configurations out of range, each with an error that names it.

use std::sync::Arc;

use tacl_sim::robot::GO2_MJCF;
use tacl_sim::{FixedTasks, RobotSpec, SimError, VecEnv};
use tacl_terrain::HeightMap;

use super::{flat_map, quiet_cfg, task};

#[test]
fn bad_inputs_are_rejected_with_a_clear_error() {
    let cfg = quiet_cfg();
    // MJCF that does not compile.
    let bad = RobotSpec {
        mjcf: "<mujoco><worldbody><body><geom type=\"nosuch\"/></body></worldbody></mujoco>".into(),
        source_name: "bad.xml".into(),
    };
    let e = VecEnv::new(cfg.clone(), &bad, flat_map(), 1, 1, 1)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("bad.xml") && e.contains("does not compile"),
        "{e}"
    );
    // MJCF without the expected joints.
    let renamed = RobotSpec {
        mjcf: GO2_MJCF.replace("FL_calf_joint", "FL_knee"),
        source_name: "renamed.xml".into(),
    };
    let e = VecEnv::new(cfg.clone(), &renamed, flat_map(), 1, 1, 1)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("renamed.xml") && e.contains("FL_calf_joint"),
        "{e}"
    );
    // A height map too small to hold the robot.
    let tiny = Arc::new(HeightMap::flat(10, 10, 0.05, [0.0, 0.0], 0.0));
    let e = VecEnv::new(cfg.clone(), &RobotSpec::go2(), tiny, 1, 1, 1)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("terrain") && e.contains("smaller than 1 m"),
        "{e}"
    );
    // Trajectories: one waypoint, a waypoint off the map, a NaN.
    let mut env = VecEnv::new(cfg.clone(), &RobotSpec::go2(), flat_map(), 1, 1, 1).unwrap();
    for (w, needle) in [
        (vec![[2.0, 2.0]], "at least 2"),
        (vec![[2.0, 2.0], [20.0, 2.0]], "off the map"),
        (vec![[2.0, 2.0], [f32::NAN, 2.0]], "not finite"),
    ] {
        let e = env
            .reset(&mut FixedTasks::new(vec![task(42, &w)]))
            .unwrap_err();
        assert!(matches!(e, SimError::Task { id: 42, .. }), "{e}");
        assert!(e.to_string().contains(needle), "{e}");
    }
    // Wrong action count.
    env.reset(&mut FixedTasks::new(vec![task(
        1,
        &[[2.0, 2.0], [3.0, 2.0]],
    )]))
    .unwrap();
    let e = env
        .step(
            &[0.0; 5],
            &mut FixedTasks::new(vec![task(1, &[[2.0, 2.0], [3.0, 2.0]])]),
        )
        .unwrap_err();
    assert!(e.to_string().contains("5 actions"), "{e}");
    // Configuration out of range.
    let mut c = quiet_cfg();
    c.control.decimation = 0;
    let e = VecEnv::new(c, &RobotSpec::go2(), flat_map(), 1, 1, 1)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("control.decimation") && e.contains("[1, 50]"),
        "{e}"
    );
}

#[test]
fn a_users_mjcf_file_is_loaded_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("my_go2.xml");
    std::fs::write(&good, GO2_MJCF).unwrap();
    let spec = RobotSpec::from_file(&good).unwrap();
    assert!(VecEnv::new(quiet_cfg(), &spec, flat_map(), 1, 1, 1).is_ok());
    let no_foot = dir.path().join("no_foot.xml");
    std::fs::write(
        &no_foot,
        GO2_MJCF.replace("name=\"RL_foot\"", "name=\"RL_toe\""),
    )
    .unwrap();
    let e = VecEnv::new(
        quiet_cfg(),
        &RobotSpec::from_file(&no_foot).unwrap(),
        flat_map(),
        1,
        1,
        1,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("no_foot.xml") && e.contains("RL_foot"), "{e}");
    let e = RobotSpec::from_file(&dir.path().join("missing.xml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.xml"), "{e}");
}
