//! `[env.physics]`: solver iterations and terrain contacts reach the compiled
//! model, the defaults are the MJCF's own settings, and bad values are refused
//! by name and range.

use std::sync::Arc;

use mujoco_rs::prelude::{MjModel, MjtObjBase};
use tacl_sim::config::{PhysicsConfig, RandomizationConfig, TerrainContacts};
use tacl_sim::robot::{GO2_MJCF, foot_name};
use tacl_sim::{EnvConfig, RobotSpec, VecEnv};
use tacl_terrain::HeightMap;

fn model_with(physics: PhysicsConfig) -> Arc<MjModel> {
    let cfg = EnvConfig {
        randomization: RandomizationConfig::off(),
        physics,
        ..Default::default()
    };
    let map = Arc::new(HeightMap::flat(41, 41, 0.05, [0.0, 0.0], 0.0));
    let env = VecEnv::new(cfg, &RobotSpec::go2(), map, 1, 1, 1).unwrap();
    env.terrain_model().models[0].clone()
}

fn geom_name(m: &MjModel, g: usize) -> String {
    m.id_to_name(MjtObjBase::mjOBJ_GEOM, g)
        .unwrap_or_default()
        .to_string()
}

fn body_name(m: &MjModel, g: usize) -> String {
    let b = m.geom_bodyid()[g] as usize;
    m.id_to_name(MjtObjBase::mjOBJ_BODY, b)
        .unwrap_or_default()
        .to_string()
}

/// Robot geoms (everything but the injected terrain) with their affinity.
fn robot_affinity(m: &MjModel) -> Vec<(usize, i32)> {
    (0..m.ffi().ngeom as usize)
        .filter(|&g| geom_name(m, g) != tacl_sim::robot::TERRAIN_GEOM)
        .map(|g| (g, m.geom_conaffinity()[g]))
        .collect()
}

#[test]
fn the_defaults_are_the_mjcf_s_own_settings() {
    let m = model_with(PhysicsConfig::default());
    let plain = MjModel::from_xml_string(GO2_MJCF).unwrap();
    assert_eq!(m.opt().iterations, plain.opt().iterations);
    assert_eq!(m.opt().ls_iterations, plain.opt().ls_iterations);
    assert_eq!((m.opt().iterations, m.opt().ls_iterations), (4, 10));
    let aff = robot_affinity(&m);
    assert!(aff.len() >= 20, "{} robot geoms", aff.len());
    assert!(aff.iter().all(|&(_, a)| a == 1), "{aff:?}");
}

#[test]
fn a_users_mjcf_keeps_its_own_solver_settings_unless_the_config_sets_them() {
    let mjcf = GO2_MJCF.replace(
        "iterations=\"4\" ls_iterations=\"10\"",
        "iterations=\"20\" ls_iterations=\"7\"",
    );
    assert_ne!(mjcf, GO2_MJCF);
    let robot = RobotSpec {
        mjcf,
        source_name: "user.xml".into(),
    };
    let build = |physics: PhysicsConfig| {
        let cfg = EnvConfig {
            randomization: RandomizationConfig::off(),
            physics,
            ..Default::default()
        };
        let map = Arc::new(HeightMap::flat(41, 41, 0.05, [0.0, 0.0], 0.0));
        let env = VecEnv::new(cfg, &robot, map, 1, 1, 1).unwrap();
        let m = env.terrain_model().models[0].clone();
        (m.opt().iterations, m.opt().ls_iterations)
    };
    assert_eq!(build(PhysicsConfig::default()), (20, 7));
    let set = PhysicsConfig {
        solver_iterations: Some(2),
        ..Default::default()
    };
    assert_eq!(build(set), (2, 7));
}

#[test]
fn solver_iterations_reach_the_model() {
    let m = model_with(PhysicsConfig {
        solver_iterations: Some(1),
        ls_iterations: Some(5),
        ..Default::default()
    });
    assert_eq!((m.opt().iterations, m.opt().ls_iterations), (1, 5));
}

#[test]
fn terrain_contact_sets_switch_off_the_right_geoms() {
    let no_hips = model_with(PhysicsConfig {
        terrain_contacts: TerrainContacts::NoHips,
        ..Default::default()
    });
    let mut off = 0;
    for (g, a) in robot_affinity(&no_hips) {
        let hip = body_name(&no_hips, g).contains("hip");
        assert_eq!(
            a,
            i32::from(!hip),
            "{} on {}",
            geom_name(&no_hips, g),
            body_name(&no_hips, g)
        );
        off += usize::from(hip);
    }
    assert_eq!(off, 4, "one cylinder per hip");
    let feet = model_with(PhysicsConfig {
        terrain_contacts: TerrainContacts::Feet,
        ..Default::default()
    });
    let on: Vec<String> = robot_affinity(&feet)
        .into_iter()
        .filter(|&(_, a)| a == 1)
        .map(|(g, _)| geom_name(&feet, g))
        .collect();
    let want: Vec<String> = (0..4).map(foot_name).collect();
    assert_eq!(on, want);
}

#[test]
fn out_of_range_physics_is_refused_by_name() {
    for (field, p) in [
        (
            "physics.solver_iterations",
            PhysicsConfig {
                solver_iterations: Some(0),
                ..Default::default()
            },
        ),
        (
            "physics.solver_iterations",
            PhysicsConfig {
                solver_iterations: Some(1001),
                ..Default::default()
            },
        ),
        (
            "physics.ls_iterations",
            PhysicsConfig {
                ls_iterations: Some(0),
                ..Default::default()
            },
        ),
    ] {
        let cfg = EnvConfig {
            physics: p,
            ..Default::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains(field) && e.contains("[1, 1000]"), "{e}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("env.toml");
    std::fs::write(&path, "[physics]\nterrain_contacts = \"knees\"\n").unwrap();
    let e = EnvConfig::load(&path).unwrap_err().to_string();
    assert!(e.contains("env.toml") && e.contains("knees"), "{e}");
}
