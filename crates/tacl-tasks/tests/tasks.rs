//! Feasibility on hand-made cases, the random feasible sampler, trajectory files.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tacl_tasks::sampler::SamplerConfig;
use tacl_tasks::{FeasibilityConfig, HardEnergy, RandomFeasibleSampler, Trajectory};
use tacl_terrain::{HeightMap, TerrainLayers, TraversabilityConfig};

/// 10 m x 10 m at 0.05 m with a 0.5 m deep pit covering x in [4, 6).
fn pit_map() -> HeightMap {
    let n = 201;
    let h = (0..n * n)
        .map(|i| {
            let x = (i % n) as f32 * 0.05;
            if (4.0..6.0).contains(&x) { -0.5 } else { 0.0 }
        })
        .collect();
    HeightMap::new("pit", n, n, 0.05, [0.0, 0.0], h).unwrap()
}

fn traj(w: &[[f32; 2]]) -> Trajectory {
    Trajectory {
        id: 0,
        waypoints_m: w.to_vec(),
        level: None,
    }
}

#[test]
fn hard_energy_on_hand_made_cases() {
    let map = pit_map();
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default()).unwrap();
    let e = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )
    .unwrap();
    // Feasible: two 1.5 m segments on flat ground.
    let ok = traj(&[[1.0, 1.0], [2.5, 1.0], [2.5, 2.5]]);
    assert_eq!(e.energy(&ok), 0.0);
    assert!(e.is_feasible(&ok));
    // Off the map, and inside the 0.5 m border band.
    assert_eq!(e.energy(&traj(&[[1.0, 1.0], [1.0, -1.0]])), 100.0 + 0.0);
    assert_eq!(e.waypoint([0.3, 5.0]), 100.0);
    // A waypoint in the pit (and the segment into it is 2 m: allowed).
    assert_eq!(e.energy(&traj(&[[3.0, 5.0], [5.0, 5.0]])), 50.0);
    // A waypoint on the cliff edge at x = 4 m (within 0.1 m of it).
    assert_eq!(e.waypoint([3.95, 5.0]), 50.0);
    assert_eq!(e.waypoint([3.8, 5.0]), 0.0);
    // Too long (2.5 m: 10 + 10 * 0.5) and too short (0.3 m: 10 + 10 * 0.5).
    assert!((e.energy(&traj(&[[1.0, 1.0], [3.5, 1.0]])) - 15.0).abs() < 1e-4);
    assert!((e.energy(&traj(&[[1.0, 1.0], [1.3, 1.0]])) - 15.0).abs() < 1e-4);
    // One waypoint is not a trajectory.
    assert!(!e.is_feasible(&traj(&[[1.0, 1.0]])));
    // Configuration out of range.
    let bad = FeasibilityConfig {
        max_segment_m: 0.1,
        ..Default::default()
    };
    let err = HardEnergy::new(map.clone(), layers.traversable.clone(), bad)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("max_segment_m") && err.contains("[min_segment_m"),
        "{err}"
    );
}

#[test]
fn random_trajectories_are_feasible_spread_and_reproducible() {
    let map = pit_map();
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default()).unwrap();
    let e = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )
    .unwrap();
    let check = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )
    .unwrap();
    let mut s = RandomFeasibleSampler::new(e, SamplerConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut sides = [0usize; 2];
    let mut all = vec![];
    for _ in 0..300 {
        let t = s.sample(&mut rng).unwrap();
        assert_eq!(t.waypoints_m.len(), 5);
        assert_eq!(check.energy(&t), 0.0, "{t:?}");
        sides[(t.waypoints_m[0][0] > 5.0) as usize] += 1;
        all.push(t);
    }
    // Starts on both sides of the pit, in proportion to their areas (equal).
    assert!(sides[0] > 100 && sides[1] > 100, "{sides:?}");
    // Same seed, same trajectories.
    let e2 = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )
    .unwrap();
    let mut s2 = RandomFeasibleSampler::new(e2, SamplerConfig::default()).unwrap();
    let mut rng2 = ChaCha8Rng::seed_from_u64(5);
    for t in &all[..20] {
        assert_eq!(&s2.sample(&mut rng2).unwrap(), t);
    }
}

#[test]
fn an_impossible_request_fails_with_a_reason() {
    let map = HeightMap::flat(41, 41, 0.05, [0.0, 0.0], 0.0); // 2 m x 2 m
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default()).unwrap();
    let cfg = FeasibilityConfig {
        min_segment_m: 1.9,
        max_segment_m: 2.0,
        ..Default::default()
    };
    let e = HardEnergy::new(map.clone(), layers.traversable.clone(), cfg).unwrap();
    let mut s = RandomFeasibleSampler::new(
        e,
        SamplerConfig {
            max_restarts: 20,
            ..Default::default()
        },
    )
    .unwrap();
    let err = s
        .sample(&mut ChaCha8Rng::seed_from_u64(1))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no feasible trajectory") && err.contains("1.9-2 m"),
        "{err}"
    );
}

#[test]
fn trajectory_files_round_trip_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.json");
    let ts = vec![
        traj(&[[1.0, 1.0], [2.0, 1.5]]),
        traj(&[[3.0, 3.0], [4.0, 3.0], [4.0, 4.0]]),
    ];
    tacl_tasks::io::save(&p, &ts).unwrap();
    assert_eq!(tacl_tasks::io::load(&p).unwrap(), ts);

    // Unknown fields, in an item or at the top, and zero-length segments.
    for (body, needle) in [
        (
            r#"{"trajectories": [{"waypoints_m": [[1, 1], [2, 2]], "speed": 1}]}"#,
            "unknown field `speed`",
        ),
        (
            r#"{"trajectories": [{"waypoints_m": [[1, 1], [2, 2]]}], "note": 1}"#,
            "unknown field `note`",
        ),
        (
            r#"{"trajectories": [{"waypoints_m": [[1, 1], [2, 2], [2, 2]]}]}"#,
            "segment 1",
        ),
    ] {
        std::fs::write(&p, body).unwrap();
        let e = tacl_tasks::io::load(&p).unwrap_err().to_string();
        assert!(e.contains("t.json") && e.contains(needle), "{e}");
    }
    // Two ids alike are found for the commands that name files by id.
    let twins = tacl_tasks::io::load(&{
        std::fs::write(&p, r#"{"trajectories": [{"id": 3, "waypoints_m": [[1, 1], [2, 2]]}, {"id": 3, "waypoints_m": [[1, 1], [2, 3]]}]}"#).unwrap();
        p.clone()
    })
    .unwrap();
    assert_eq!(tacl_tasks::io::duplicate_id(&twins), Some((0, 1, 3)));

    std::fs::write(&p, r#"{"trajectories": [{"waypoints_m": [[1, 1]]}]}"#).unwrap();
    let e = tacl_tasks::io::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("t.json") && e.contains("trajectory 0") && e.contains("at least 2"),
        "{e}"
    );
    std::fs::write(
        &p,
        r#"{"trajectories": [{"waypoints_m": [[1, 1], [1e999, 2]]}]}"#,
    )
    .unwrap();
    let e = tacl_tasks::io::load(&p).unwrap_err().to_string();
    assert!(e.contains("t.json"), "{e}");
    std::fs::write(&p, r#"{"trajectories": []}"#).unwrap();
    assert!(
        tacl_tasks::io::load(&p)
            .unwrap_err()
            .to_string()
            .contains("no trajectories")
    );
    std::fs::write(&p, "not json").unwrap();
    assert!(
        tacl_tasks::io::load(&p)
            .unwrap_err()
            .to_string()
            .contains("invalid trajectory file")
    );

    // A map-hcl trajectory list loads with its spawn as p0 and its level.
    let cfg = tacl_terrain::generate::hcl::HclConfig {
        levels: 2,
        instances: 1,
        ..Default::default()
    };
    let hcl =
        tacl_terrain::generate::hcl::generate(&cfg, &TraversabilityConfig::default(), 1).unwrap();
    let json = serde_json::json!({ "preset": "map-hcl", "trajectories": hcl.trajectories });
    std::fs::write(&p, json.to_string()).unwrap();
    let loaded = tacl_tasks::io::load(&p).unwrap();
    assert_eq!(loaded.len(), 8);
    assert_eq!(loaded[5].waypoints_m.len(), 9);
    assert_eq!(loaded[5].waypoints_m[0], hcl.trajectories[5].spawn_m);
    assert_eq!(loaded[5].level, Some(hcl.trajectories[5].level as u32));
}
