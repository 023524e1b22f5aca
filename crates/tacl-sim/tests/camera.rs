//! The depth camera against MuJoCo's own `mj_ray` on the same compiled
//! scene, and the image's orientation.

use mujoco_rs::prelude::MjData;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tacl_sim::camera::{CameraPose, DepthCamera, DepthCameraConfig, RobotGeoms};
use tacl_sim::config::{PhysicsConfig, RandomizationConfig};
use tacl_sim::robot::{NUM_JOINTS, TerrainModel};
use tacl_sim::{EnvConfig, RobotSpec};
use tacl_terrain::HeightMap;
use tacl_terrain::raycast::RayGrid;

/// 6 x 6 m: gentle waves, a 0.25 m block ahead-left of the robot and a 0.15 m
/// pit ahead-right, so rays meet slopes, faces and tops.
fn scene() -> HeightMap {
    let (nx, ny, cell) = (121, 121, 0.05f32);
    let h = (0..nx * ny)
        .map(|k| {
            let (x, y) = ((k % nx) as f32 * cell, (k / nx) as f32 * cell);
            let mut z = 0.03 * (2.1 * x).sin() * (1.7 * y).cos();
            if (3.3..4.0).contains(&x) && (3.0..3.8).contains(&y) {
                z += 0.25;
            }
            if (3.6..4.2).contains(&x) && (2.0..2.7).contains(&y) {
                z -= 0.15;
            }
            (z / 0.005).round() * 0.005
        })
        .collect();
    HeightMap::new("scene", nx, ny, cell, [0.0, 0.0], h).unwrap()
}

/// The Go2 standing at (2.6, 3.0) facing +x (yawed by `yaw`), with its front
/// right leg swung forward into the camera's view.
fn posed(
    map: &HeightMap,
    yaw: f64,
) -> (
    TerrainModel,
    MjData<std::sync::Arc<mujoco_rs::prelude::MjModel>>,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let tm = TerrainModel::build(
        &RobotSpec::go2(),
        map,
        &RandomizationConfig::off(),
        &PhysicsConfig::default(),
        &mut rng,
    )
    .unwrap();
    let mut d = MjData::new(tm.models[0].clone());
    let q0 = EnvConfig::default().control.default_joint_rad;
    let q = d.qpos_mut();
    q[0] = 2.6;
    q[1] = 3.0;
    q[2] = 0.36;
    q[3] = (yaw / 2.0).cos();
    q[6] = (yaw / 2.0).sin();
    q[7..7 + NUM_JOINTS].copy_from_slice(&q0);
    q[7 + 1] = -1.2; // FR thigh forward
    q[7 + 2] = -0.9; // FR calf stretched
    d.forward();
    (tm, d)
}

#[test]
fn depth_equals_mj_ray_on_terrain_and_robot() {
    let map = scene();
    let (tm, mut d) = posed(&map, 0.15);
    let base = tm.layout.base_body;
    let cam = DepthCamera::new(DepthCameraConfig::default()).unwrap();
    let pitch = 4f64.to_radians();
    let pose = CameraPose::of_base(cam.config(), d.xpos()[base], d.xmat()[base], pitch);
    let mut robot = RobotGeoms::new(&tm.models[0], base);
    robot.update(&d);
    let far = cam.config().far_m as f64;
    let grid = RayGrid::new(std::sync::Arc::new(map.clone()));
    let (mut both, mut on_robot, mut worst) = (0usize, 0usize, 0.0f64);
    let mut disagree = 0usize;
    let terrain_geom = tm.layout.terrain_geom;
    for k in 0..cam.raw_len() {
        let dir = cam.ray_world(&pose, k).map(|x| x as f64);
        let pnt = pose.pos.map(|x| x as f64);
        let (geom, t_mj) = d.ray(&pnt, &dir, None, true, Some(base), None);
        let mine = cam
            .ray_length(&grid, Some(&robot), &pose, k)
            .map(|t| t as f64);
        let cos = dir[0] * pose.forward[0] as f64
            + dir[1] * pose.forward[1] as f64
            + dir[2] * pose.forward[2] as f64;
        let mj = (geom.is_some() && t_mj * cos <= far).then_some(t_mj);
        match (mine, mj) {
            (Some(a), Some(b)) => {
                both += 1;
                worst = worst.max((a - b).abs());
                if geom != Some(terrain_geom) {
                    on_robot += 1;
                }
            }
            (None, None) => {}
            // A ray grazing the far plane can land on either side of it.
            (Some(a), None) | (None, Some(a)) if (a * cos - far).abs() < 0.01 => {}
            _ => disagree += 1,
        }
    }
    eprintln!(
        "{both} pixels hit in both, {on_robot} on the robot, {disagree} differ, worst {worst} m"
    );
    // Below the horizon the ground lies within the 2 m far plane.
    assert!(
        both > cam.raw_len() / 3,
        "{both} of {} pixels hit",
        cam.raw_len()
    );
    assert!(on_robot > 20, "the raised leg shows in {on_robot} pixels");
    // The frame (which tests only the legs in view) reads the same depths.
    let mut img = vec![0.0; cam.raw_len()];
    cam.render(&grid, Some(&robot), &pose, &mut img);
    for (k, &px) in img.iter().enumerate() {
        let dir = cam.ray_world(&pose, k);
        let cos: f32 = (0..3).map(|i| dir[i] * pose.forward[i]).sum();
        let want = cam
            .ray_length(&grid, Some(&robot), &pose, k)
            .map_or(far as f32, |t| (t * cos).min(far as f32));
        assert!((px - want).abs() < 1e-6, "pixel {k}: {px} against {want}");
    }
    assert!(worst < 0.01, "largest difference from mj_ray {worst} m");
    assert!(
        disagree <= cam.raw_len() / 500,
        "{disagree} pixels hit in one and not the other"
    );
}

#[test]
fn a_block_ahead_left_appears_in_the_upper_left_and_near() {
    let map = scene();
    let (tm, d) = posed(&map, 0.0);
    let base = tm.layout.base_body;
    let cfg = DepthCameraConfig::default();
    let cam = DepthCamera::new(cfg.clone()).unwrap();
    let pose = CameraPose::of_base(&cfg, d.xpos()[base], d.xmat()[base], 0.0);
    let mut img = vec![0.0; cam.raw_len()];
    cam.render(
        &RayGrid::new(std::sync::Arc::new(map.clone())),
        None,
        &pose,
        &mut img,
    );
    let (w, h) = (cfg.width_px, cfg.height_px);
    let mean = |rows: std::ops::Range<usize>, cols: std::ops::Range<usize>| {
        let n = (rows.len() * cols.len()) as f32;
        rows.flat_map(|r| cols.clone().map(move |c| (r, c)))
            .map(|(r, c)| img[r * w + c])
            .sum::<f32>()
            / n
    };
    // The block (0.25 m high, 0.4-1.1 m ahead of the camera, 0-0.8 m to the
    // left) fills the rows 9-23 below the horizon on the left: nearer than
    // the ground (or the pit) on the right at the same rows.
    let rows = h / 2 + 10..h / 2 + 20;
    let left = mean(rows.clone(), w / 8..w / 2 - 4);
    let right = mean(rows, w / 2 + 4..7 * w / 8);
    assert!(left < right - 0.3, "left {left} m, right {right} m");
    // The bottom rows see the ground just ahead; the top rows, sky (far).
    assert!(mean(h - 4..h, 0..w) < 1.0);
    assert!(mean(0..2, w / 2..w) >= cfg.far_m - 1e-3);
}

/// Two quiet Go2s on the scene, and their rig.
fn rig_setup(
    latency: usize,
) -> (
    tacl_sim::VecEnv,
    tacl_sim::FixedTasks,
    tacl_sim::camera::DepthRig,
) {
    use tacl_sim::{FixedTasks, Trajectory, VecEnv};
    let mut cfg = EnvConfig {
        randomization: RandomizationConfig::off(),
        ..Default::default()
    };
    cfg.episode.reset_joint_offset_rad = [0.0, 0.0];
    let map = std::sync::Arc::new(scene());
    let mut env = VecEnv::new(cfg, &RobotSpec::go2(), map, 2, 1, 1).unwrap();
    let t = |id, y: f32| Trajectory {
        id,
        waypoints_m: vec![[2.6, y], [4.6, y]],
        level: None,
    };
    let mut tasks = FixedTasks::new(vec![t(0, 3.2), t(1, 2.3)]);
    env.reset(&mut tasks).unwrap();
    let cam = DepthCameraConfig {
        latency_frames: latency,
        ..Default::default()
    };
    let rig = tacl_sim::camera::DepthRig::new(cam, &env, 1, 7).unwrap();
    (env, tasks, rig)
}

fn frame_of(rig: &tacl_sim::camera::DepthRig, i: usize) -> Vec<f32> {
    let len = rig.camera().output_len();
    rig.frames()[i * len..(i + 1) * len].to_vec()
}

#[test]
fn frames_come_every_five_steps_one_frame_late() {
    let (mut env, mut tasks, mut rig) = rig_setup(1);
    let zeros = vec![0.0; 2 * NUM_JOINTS];
    let none = [false, false];
    assert!(rig.observe(&env, &none), "the first call renders");
    let first = frame_of(&rig, 0);
    let mut renders = vec![];
    let mut seen = vec![first.clone()];
    for k in 1..=10 {
        if k == 3 || k == 8 {
            // Carry robot 0 forward (towards the block), so that frames differ.
            let (mut pos, quat) = env.base_pose(0);
            pos[0] += 0.3;
            env.set_base_state(0, pos, quat, [0.0; 3], [0.0; 3]);
        }
        env.step(&zeros, &mut tasks).unwrap();
        if rig.observe(&env, env.dones()) {
            renders.push(k);
            seen.push(frame_of(&rig, 0));
        }
    }
    assert_eq!(renders, [5, 10]);
    // One frame of latency: the render at step 5 shows the frame of step 0;
    // the one at step 10, the frame of step 5 (which differs: the robot moved).
    assert_eq!(seen[1], first);
    assert_ne!(seen[2], seen[1]);
    let (_, _, mut now) = rig_setup(0);
    assert!(now.observe(&env, &none));
    assert_eq!(frame_of(&now, 0), {
        // With no latency the rig shows the current view; rendering again at
        // once gives the same frame.
        let mut again = now;
        again.restart();
        again.observe(&env, &none);
        frame_of(&again, 0)
    });
}

#[test]
fn a_new_episode_starts_with_its_own_frame_and_pitches_are_drawn_per_environment() {
    let (mut env, mut tasks, mut rig) = rig_setup(1);
    let zeros = vec![0.0; 2 * NUM_JOINTS];
    rig.observe(&env, &[false, false]);
    let old = frame_of(&rig, 0);
    for _ in 1..5 {
        env.step(&zeros, &mut tasks).unwrap();
        rig.observe(&env, &[false, false]);
    }
    let (mut pos, quat) = env.base_pose(0);
    pos[0] += 0.4;
    env.set_base_state(0, pos, quat, [0.0; 3], [0.0; 3]);
    // Environment 0 "restarted" in this step: at the render its history is
    // its new frame only; environment 1 still sees its old frame.
    let before1 = frame_of(&rig, 1);
    env.step(&zeros, &mut tasks).unwrap();
    assert!(rig.observe(&env, &[true, false]));
    let mut fresh = rig_setup(0).2;
    fresh.observe(&env, &[false, false]);
    assert_ne!(frame_of(&rig, 0), old);
    assert_eq!(frame_of(&rig, 0), frame_of(&fresh, 0));
    assert_eq!(frame_of(&rig, 1), before1);
    let p = rig.pitch_rad();
    assert!(p.iter().all(|x| x.abs() <= 5f64.to_radians() + 1e-12));
    assert_ne!(p[0], p[1]);
    assert_eq!(p, rig_setup(1).2.pitch_rad());
    // Frames are normalised to [-0.5, 0.5]; bicubic overshoots edges a
    // little and, as in the reference, is not clipped again.
    assert!(rig.frames().iter().all(|v| (-0.65..=0.65).contains(v)));
}
