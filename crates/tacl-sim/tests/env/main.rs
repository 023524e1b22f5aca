//! The environment against what the Extreme Parkour teacher setup requires.

use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel};
use tacl_sim::config::RandomizationConfig;
use tacl_sim::obs::{self, proprio};
use tacl_sim::robot::{GO2_MJCF, NUM_JOINTS};
use tacl_sim::{EnvConfig, FixedTasks, RobotSpec, SegmentEnd, Trajectory, VecEnv};
use tacl_terrain::HeightMap;

// Bad configurations, tasks and robot files.
mod inputs;

fn flat_map() -> Arc<HeightMap> {
    Arc::new(HeightMap::flat(161, 161, 0.05, [0.0, 0.0], 0.0))
}

/// A 161 x 161 map at 0.05 m with a 0.2 m high block for x >= 3 m.
fn block_map() -> Arc<HeightMap> {
    let (nx, ny) = (161, 161);
    let h: Vec<f32> = (0..nx * ny)
        .map(|i| {
            if (i % nx) as f32 * 0.05 >= 3.0 {
                0.2
            } else {
                0.0
            }
        })
        .collect();
    Arc::new(HeightMap::new("block", nx, ny, 0.05, [0.0, 0.0], h).unwrap())
}

/// No randomisation, no reset noise, fixed command.
fn quiet_cfg() -> EnvConfig {
    let mut cfg = EnvConfig {
        randomization: RandomizationConfig::off(),
        ..Default::default()
    };
    cfg.episode.reset_joint_offset_rad = [0.0, 0.0];
    cfg.episode.lin_vel_x_mps = [0.5, 0.5];
    cfg
}

fn task(id: u64, w: &[[f32; 2]]) -> Trajectory {
    Trajectory {
        id,
        waypoints_m: w.to_vec(),
        level: None,
    }
}

/// Runs the PD loop of the built-in Go2 on a MuJoCo plane for `steps` policy
/// steps and returns the final base height.
fn plane_standing_height(steps: usize) -> f64 {
    let xml = GO2_MJCF.replacen(
        "<worldbody>",
        "<worldbody><geom name=\"floor\" type=\"plane\" size=\"10 10 0.1\" contype=\"1\" conaffinity=\"0\" friction=\"1.0 0.005 0.0001\"/>",
        1,
    );
    let model = MjModel::from_xml_string(&xml).unwrap();
    let mut d = MjData::new(&model);
    let cfg = EnvConfig::default();
    let q0 = cfg.control.default_joint_rad;
    d.qpos_mut()[2] = 0.42;
    d.qpos_mut()[7..7 + NUM_JOINTS].copy_from_slice(&q0);
    d.forward();
    let lim = [23.7, 23.7, 45.43];
    for _ in 0..steps * 4 {
        for j in 0..NUM_JOINTS {
            let tau = 40.0 * (q0[j] - d.qpos()[7 + j]) - 1.0 * d.qvel()[6 + j];
            d.ctrl_mut()[j] = tau.clamp(-lim[j % 3], lim[j % 3]);
        }
        d.step();
    }
    d.qpos()[2]
}

#[test]
fn go2_stands_for_10_s_on_a_flat_height_field_as_on_a_plane() {
    let mut env = VecEnv::new(quiet_cfg(), &RobotSpec::go2(), flat_map(), 1, 1, 1).unwrap();
    let mut tasks = FixedTasks::new(vec![task(0, &[[2.0, 4.0], [7.5, 4.0]])]);
    env.reset(&mut tasks).unwrap();
    let zeros = vec![0.0; NUM_JOINTS];
    for _ in 0..500 {
        env.step(&zeros, &mut tasks).unwrap();
        assert!(!env.dones()[0], "episode ended while standing");
    }
    let (pos, quat) = env.base_pose(0);
    let [roll, pitch, _] = tacl_sim::math::rpy(quat);
    assert!((0.24..0.36).contains(&pos[2]), "base height {}", pos[2]);
    assert!(
        roll.abs() < 0.1 && pitch.abs() < 0.1,
        "roll {roll} pitch {pitch}"
    );
    assert!(
        (pos[0] - 2.0).abs() < 0.1 && (pos[1] - 4.0).abs() < 0.1,
        "drifted to {pos:?}"
    );
    let plane = plane_standing_height(500);
    assert!(
        (pos[2] - plane).abs() < 0.01,
        "height field {} vs plane {plane}",
        pos[2]
    );
}

#[test]
fn a_robot_pushed_over_is_a_fall() {
    let mut env = VecEnv::new(quiet_cfg(), &RobotSpec::go2(), flat_map(), 1, 1, 1).unwrap();
    let mut tasks = FixedTasks::new(vec![task(9, &[[2.0, 4.0], [7.5, 4.0]])]);
    env.reset(&mut tasks).unwrap();
    let zeros = vec![0.0; NUM_JOINTS];
    for _ in 0..50 {
        env.step(&zeros, &mut tasks).unwrap();
    }
    // A hard sideways shove with a roll spin.
    let (pos, quat) = env.base_pose(0);
    env.set_base_state(0, pos, quat, [0.0, 3.0, 0.0], [25.0, 0.0, 0.0]);
    let mut fell = None;
    for _ in 0..100 {
        env.step(&zeros, &mut tasks).unwrap();
        if let Some(info) = env.finished_episodes().first() {
            fell = Some((
                info.clone(),
                env.segment_outcomes().to_vec(),
                env.time_outs()[0],
            ));
            break;
        }
    }
    let (info, segs, time_out) = fell.expect("the push did not end the episode");
    assert!(info.fell && !info.success && !time_out);
    assert_eq!(segs.len(), 1);
    assert_eq!(
        (
            segs[0].trajectory_id,
            segs[0].segment,
            segs[0].success,
            segs[0].end
        ),
        (9, 0, false, SegmentEnd::Fall)
    );
}

#[test]
fn goals_and_segment_labels_follow_a_scripted_motion() {
    // Three segments of 1 m, 1 m and 1.5 m; command 0.5 m/s, so limits are 3, 3 and 4 s.
    let w = [[2.0, 4.0], [3.0, 4.0], [3.0, 5.0], [4.5, 5.0]];
    let mut env = VecEnv::new(quiet_cfg(), &RobotSpec::go2(), flat_map(), 2, 2, 1).unwrap();
    let mut tasks = FixedTasks::new(vec![task(5, &w)]);
    env.reset(&mut tasks).unwrap();
    assert_eq!(env.command(0), 0.5);
    let zeros = vec![0.0; 2 * NUM_JOINTS];
    let path_len = [1.0f64, 1.0, 1.5];
    let speed = 1.0; // m/s along the path
    let dt = 0.02;
    let mut labels = vec![];
    let mut done_at = None;
    for step in 1..600 {
        // Env 0 is carried along the path; env 1 stands still at the start.
        let s = (step as f64 * dt * speed).min(path_len.iter().sum::<f64>());
        let (mut k, mut rest) = (0, s);
        while k < 2 && rest > path_len[k] {
            rest -= path_len[k];
            k += 1;
        }
        let (a, b) = (w[k], w[k + 1]);
        let f = (rest / path_len[k]).min(1.0);
        let p = [
            a[0] as f64 + f * (b[0] - a[0]) as f64,
            a[1] as f64 + f * (b[1] - a[1]) as f64,
            0.3,
        ];
        let (_, quat) = env.base_pose(0);
        env.set_base_state(0, p, quat, [0.0; 3], [0.0; 3]);
        env.step(&zeros, &mut tasks).unwrap();
        labels.extend(env.segment_outcomes().iter().copied());
        if env.dones()[0] && done_at.is_none() {
            done_at = Some(step);
            let info = env.finished_episodes().iter().find(|i| i.env == 0).unwrap();
            assert!(info.success && info.goals_reached == 3, "{info:?}");
            assert!(env.time_outs()[0], "completion counts as a time-out");
        }
        if step > 260 {
            break;
        }
    }
    let done_at = done_at.expect("the carried robot never completed its trajectory");
    // The 0.2 m radius of the last goal is entered after 3.3 m (165 steps at
    // 1 m/s); the goal counts after more than 5 steps there, one step later.
    assert_eq!(done_at, 165 + 6 + 1, "completed at step {done_at}");
    let carried: Vec<_> = labels.iter().filter(|l| l.env == 0).collect();
    assert_eq!(carried.len(), 3, "{carried:?}");
    for (i, l) in carried.iter().enumerate() {
        assert_eq!(
            (l.segment, l.success, l.end),
            (i as u32, true, SegmentEnd::Reached)
        );
        assert!(l.duration_s <= l.limit_s);
    }
    assert!((carried[2].limit_s - 4.0).abs() < 1e-4);
    // The robot standing still fails segment 0 by timeout at 3 s, and nothing after.
    let still: Vec<_> = labels.iter().filter(|l| l.env == 1).collect();
    assert_eq!(still.len(), 1, "{still:?}");
    assert_eq!(
        (still[0].segment, still[0].success, still[0].end),
        (0, false, SegmentEnd::Timeout)
    );
    assert!(
        (still[0].duration_s - 3.02).abs() < 0.03,
        "{}",
        still[0].duration_s
    );
}

#[test]
fn observation_layout_on_a_known_state() {
    // A 0.2 m high block ahead of the robot, from x = 3 m.
    let map = block_map();
    let mut env = VecEnv::new(quiet_cfg(), &RobotSpec::go2(), map, 1, 1, 3).unwrap();
    // Goal straight ahead (+x), next goal to the left (+y).
    let mut tasks = FixedTasks::new(vec![task(0, &[[2.0, 4.0], [5.0, 4.0], [5.0, 7.0]])]);
    env.reset(&mut tasks).unwrap();
    let yaw = 0.3f64; // base yawed left of the goal direction
    let quat = tacl_sim::math::yaw_quat(yaw);
    env.set_base_state(
        0,
        [2.0, 4.0, 0.35],
        quat,
        [0.4 * yaw.cos(), 0.4 * yaw.sin(), 0.1],
        [0.4, -0.8, 1.2],
    );
    env.refresh_observations();
    let o = env.observations();
    assert_eq!(o.len(), obs::N_OBS);
    let p = &o[..obs::N_PROPRIO];
    assert!(
        (p[proprio::ANG_VEL] - 0.1).abs() < 1e-6 && (p[proprio::ANG_VEL + 1] + 0.2).abs() < 1e-6
    );
    assert!((p[proprio::ANG_VEL + 2] - 0.3).abs() < 1e-6);
    assert!(
        (p[proprio::DELTA_YAW] + 0.3).abs() < 1e-5,
        "delta yaw {}",
        p[proprio::DELTA_YAW]
    );
    let next = (3.0f64).atan2(3.0) - yaw;
    assert!((p[proprio::DELTA_NEXT_YAW] as f64 - next).abs() < 1e-5);
    assert_eq!((p[5], p[8], p[9]), (0.0, 0.0, 0.0));
    assert_eq!(p[proprio::COMMAND], 0.5);
    assert_eq!((p[proprio::NOT_FLAT], p[proprio::FLAT]), (1.0, 0.0));
    // At reset the joints are at the default pose: zero errors.
    assert!(
        p[proprio::DOF_POS..proprio::DOF_POS + 12]
            .iter()
            .all(|v| v.abs() < 1e-6)
    );
    assert!(
        p[proprio::CONTACT..proprio::CONTACT + 4]
            .iter()
            .all(|&v| v == -0.5)
    );
    // Privileged explicit: body-frame velocity x 2 (0.4 forward, 0.1 up).
    let pe = &o[obs::PRIV_EXPLICIT_START..obs::PRIV_LATENT_START];
    assert!(
        (pe[0] - 0.8).abs() < 1e-5 && pe[1].abs() < 1e-5 && (pe[2] - 0.2).abs() < 1e-5,
        "{pe:?}"
    );
    assert!(pe[3..].iter().all(|&v| v == 0.0));
    // Latent: no randomisation -> zero mass, COM, strength offsets; friction of the feet.
    let pl = &o[obs::PRIV_LATENT_START..obs::HISTORY_START];
    assert_eq!(pl[0], 0.0);
    assert!((pl[4] - 0.8).abs() < 1e-6);
    assert!(pl[5..].iter().all(|&v| v == 0.0));
    // Scan: point (ix, iy) -> k = ix * 11 + iy; base z 0.35 -> 0.05 on flat ground.
    let scan = &o[obs::SCAN_START..obs::SCAN_START + obs::N_SCAN];
    assert!(
        (scan[3 * 11 + 5] - 0.05).abs() < 1e-5,
        "under the base {}",
        scan[3 * 11 + 5]
    );
    // The point 1.2 m ahead along the yawed axis: x = 2 + 1.2 cos 0.3 = 3.15 m, on the block.
    assert!(
        (scan[11 * 11 + 5] - (0.05 - 0.2)).abs() < 1e-5,
        "ahead {}",
        scan[11 * 11 + 5]
    );
    // History: filled with copies of the first frame at reset, delta yaws zeroed.
    let hist = &o[obs::HISTORY_START..];
    for f in 0..obs::HISTORY_LEN {
        let frame = &hist[f * obs::N_PROPRIO..(f + 1) * obs::N_PROPRIO];
        assert_eq!(frame[proprio::DELTA_YAW], 0.0);
        assert_eq!(frame[proprio::COMMAND], 0.5);
    }
}

fn rollout(threads: usize, seed: u64) -> Vec<f32> {
    let cfg = EnvConfig::default(); // full randomisation
    let map = Arc::new(
        tacl_terrain::generate::map_a::generate(
            &tacl_terrain::generate::map_a::MapAConfig::default(),
            1,
        )
        .unwrap()
        .map,
    );
    let mut env = VecEnv::new(cfg, &RobotSpec::go2(), map, 4, threads, seed).unwrap();
    let mut tasks = FixedTasks::new(vec![
        task(0, &[[2.0, 2.0], [4.0, 2.5], [6.0, 2.0]]),
        task(1, &[[5.0, 8.0], [7.0, 9.0]]),
    ]);
    env.reset(&mut tasks).unwrap();
    let mut out = vec![];
    let mut x = 0.1f32;
    for _ in 0..120 {
        let actions: Vec<f32> = (0..4 * NUM_JOINTS)
            .map(|_| {
                x = (x * 3.7 + 0.13).fract();
                2.0 * x - 1.0
            })
            .collect();
        env.step(&actions, &mut tasks).unwrap();
        out.extend_from_slice(env.rewards());
    }
    out.extend_from_slice(env.observations());
    out
}

#[test]
fn same_seed_same_rollout_whatever_the_thread_count() {
    let a = rollout(1, 7);
    let b = rollout(2, 7);
    let c = rollout(1, 8);
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_ne!(a, c);
}

#[test]
fn the_height_field_has_rows_along_y_like_the_height_map() {
    // A 0.2 m block for x >= 3 m only. Standing on it at (4, 2) must put the base
    // 0.2 m higher than at (2, 4); a transposed field would swap the two.
    let map = block_map();
    let mut env = VecEnv::new(quiet_cfg(), &RobotSpec::go2(), map, 2, 1, 1).unwrap();
    let mut tasks = FixedTasks::new(vec![
        task(0, &[[4.0, 2.0], [6.0, 2.0]]),
        task(1, &[[1.5, 4.0], [1.5, 6.0]]),
    ]);
    env.reset(&mut tasks).unwrap();
    let zeros = vec![0.0; 2 * NUM_JOINTS];
    for _ in 0..150 {
        env.step(&zeros, &mut tasks).unwrap();
    }
    let (on_block, _) = env.base_pose(0);
    let (on_ground, _) = env.base_pose(1);
    assert!(
        (on_block[2] - on_ground[2] - 0.2).abs() < 0.02,
        "block {} ground {}",
        on_block[2],
        on_ground[2]
    );
}

#[test]
fn randomisation_draws_land_in_their_ranges_and_in_the_privileged_observation() {
    let cfg = EnvConfig::default();
    let map = flat_map();
    let mut env = VecEnv::new(cfg.clone(), &RobotSpec::go2(), map, 8, 1, 11).unwrap();
    let tm = env.terrain_model();
    assert_eq!(tm.models.len(), 8);
    let mut frictions = vec![];
    for (b, m) in tm.buckets.iter().zip(&tm.models) {
        assert!((0.6..=2.0).contains(&b.friction) && (0.0..=3.0).contains(&b.added_mass_kg));
        assert!(b.com_offset_m.iter().all(|c| (-0.2..=0.2).contains(c)));
        let base = tm.layout.base_body;
        assert!((m.body_mass()[base] - (6.921 + b.added_mass_kg)).abs() < 1e-9);
        assert!((m.geom_friction()[tm.layout.foot_geom[2]][0] - b.friction).abs() < 1e-12);
        frictions.push(b.friction);
    }
    frictions.dedup();
    assert!(frictions.len() > 1, "buckets share one draw");
    let buckets = tm.buckets.clone();
    let mut tasks = FixedTasks::new(vec![task(0, &[[2.0, 4.0], [7.0, 4.0]])]);
    env.reset(&mut tasks).unwrap();
    for i in 0..8 {
        let pl = &env.observations()
            [i * obs::N_OBS + obs::PRIV_LATENT_START..i * obs::N_OBS + obs::HISTORY_START];
        let b = &buckets[i % 8];
        assert!(
            (pl[0] - b.added_mass_kg as f32).abs() < 1e-6
                && (pl[4] - b.friction as f32).abs() < 1e-6
        );
        assert!(
            pl[5..].iter().all(|v| (-0.2..=0.2).contains(v)) && pl[5..].iter().any(|&v| v != 0.0)
        );
    }
}
