//! Trial construction of every protocol, Wilson intervals, and grouping.

use tacl_eval::eval::summarise;
use tacl_eval::protocol::{self, Protocol, ProtocolConfig, approach_directions_rad};
use tacl_eval::rollout::TrialOutcome;
use tacl_eval::wilson::{Rate, wilson};
use tacl_terrain::generate::{hcl, map_a};
use tacl_terrain::{TerrainLayers, TraversabilityConfig};

#[test]
fn wilson_intervals_match_known_counts() {
    // Reference values of the Wilson score interval at z = 1.96.
    let r = Rate::new(5, 10);
    assert!((r.ci_low - 0.2366).abs() < 1e-4, "{r:?}");
    assert!((r.ci_high - 0.7634).abs() < 1e-4, "{r:?}");
    let r = Rate::new(0, 10);
    assert_eq!(r.ci_low, 0.0);
    assert!((r.ci_high - 0.2775).abs() < 1e-4, "{r:?}");
    let r = Rate::new(10, 10);
    assert!((r.ci_low - 0.7225).abs() < 1e-4, "{r:?}");
    assert!((r.ci_high - 1.0).abs() < 1e-12);
    let r = Rate::new(94, 100);
    assert!(
        (r.ci_low - 0.8752).abs() < 1e-4 && (r.ci_high - 0.9722).abs() < 1e-4,
        "{r:?}"
    );
    assert_eq!(wilson(0, 0, 1.96), (0.0, 1.0));
    assert!(Rate::new(90, 100).separated_from(&Rate::new(40, 100)));
    assert!(!Rate::new(5, 10).separated_from(&Rate::new(6, 10)));
}

#[test]
fn unknown_protocol_names_the_valid_ones() {
    let e = Protocol::parse("hcl-min").unwrap_err().to_string();
    assert!(
        e.contains("hcl-min") && e.contains("map-a-climb") && e.contains("random-feasible"),
        "{e}"
    );
    for p in Protocol::ALL {
        assert_eq!(Protocol::parse(p.name()).unwrap(), p);
    }
}

#[test]
fn climb_trials_cross_their_platform() {
    let a = map_a::generate(&map_a::MapAConfig::default(), 3).unwrap();
    let layers = TerrainLayers::compute(&a.map, &TraversabilityConfig::default()).unwrap();
    let cfg = ProtocolConfig {
        climb_trials_per_platform: 12,
        ..Default::default()
    };
    let trials = protocol::map_a_climb(&a.map, &layers.traversable, &a.obstacles, &cfg, 7);
    let platforms: std::collections::BTreeSet<usize> =
        trials.iter().filter_map(|t| t.labels.platform).collect();
    assert!(
        platforms.len() * 10 >= a.obstacles.len() * 9,
        "{} of {} platforms",
        platforms.len(),
        a.obstacles.len()
    );
    for id in &platforms {
        assert_eq!(
            trials
                .iter()
                .filter(|t| t.labels.platform == Some(*id))
                .count(),
            12
        );
    }
    for t in &trials {
        let ob = &a.obstacles[t.labels.platform.unwrap()];
        let [s, m, e] = [t.waypoints_m[0], t.waypoints_m[1], t.waypoints_m[2]];
        assert!(
            a.obstacles
                .iter()
                .all(|o| !o.contains(s[0], s[1]) && !o.contains(e[0], e[1]))
        );
        assert!(ob.contains(m[0], m[1]));
        // Ground at the ends, the platform's top in the middle.
        let h = |p: [f32; 2]| a.map.sample_bilinear(p[0], p[1]);
        assert!(h(s).abs() < 0.08 && h(e).abs() < 0.08, "{} {}", h(s), h(e));
        assert!(
            (h(m) - ob.top_height_m).abs() < 0.08,
            "{} vs {}",
            h(m),
            ob.top_height_m
        );
        // Start, top and end in a line through the platform, start and end on opposite sides.
        let (u, v) = ([m[0] - s[0], m[1] - s[1]], [e[0] - m[0], e[1] - m[1]]);
        let cross = u[0] * v[1] - u[1] * v[0];
        let dot = u[0] * v[0] + u[1] * v[1];
        assert!(dot > 0.0 && cross.abs() < 1e-3 * (u[0].hypot(u[1]) * v[0].hypot(v[1])));
        assert_eq!(t.labels.height_m, Some(ob.top_height_m));
    }
    // Seeded: the same seed gives the same trials, another seed others.
    assert_eq!(
        trials,
        protocol::map_a_climb(&a.map, &layers.traversable, &a.obstacles, &cfg, 7)
    );
    assert_ne!(
        trials,
        protocol::map_a_climb(&a.map, &layers.traversable, &a.obstacles, &cfg, 8)
    );
}

#[test]
fn approach_directions_are_evenly_spread() {
    let cfg = ProtocolConfig {
        approach_directions: 6,
        approach_trials: 2,
        ..Default::default()
    };
    let m = protocol::approach_map(&cfg, 0.05).unwrap();
    let trials = protocol::approach(&m, &cfg);
    assert_eq!(trials.len(), cfg.approach_heights_m.len() * 6 * 2);
    let dirs = approach_directions_rad(&cfg);
    for k in 0..6 {
        let gap = dirs[(k + 1) % 6] - dirs[k];
        assert!((gap.rem_euclid(std::f32::consts::TAU) - std::f32::consts::TAU / 6.0).abs() < 1e-5);
    }
    for t in &trials {
        let [s, c, e] = [t.waypoints_m[0], t.waypoints_m[1], t.waypoints_m[2]];
        let heading = (c[1] - s[1])
            .atan2(c[0] - s[0])
            .to_degrees()
            .rem_euclid(360.0);
        let want = t.labels.direction_deg.unwrap();
        assert!(
            ((heading - want + 180.0).rem_euclid(360.0) - 180.0).abs() < 1e-2,
            "{heading} vs {want}"
        );
        let h = t.labels.height_m.unwrap();
        assert!((m.map.sample_bilinear(c[0], c[1]) - h).abs() < 1e-6);
        assert_eq!(m.map.sample_bilinear(s[0], s[1]), 0.0);
        assert_eq!(m.map.sample_bilinear(e[0], e[1]), 0.0);
    }
    let mut bad = cfg.clone();
    bad.approach_distance_m = 1.0;
    let err = bad.validate().unwrap_err().to_string();
    assert!(
        err.contains("approach_distance_m") && err.contains("range"),
        "{err}"
    );
}

#[test]
fn hcl_max_runs_the_top_level_of_every_family() {
    let cfg = ProtocolConfig {
        hcl_rollouts: 3,
        ..Default::default()
    };
    let hc = hcl::HclConfig::default();
    let h = hcl::generate(&hc, &TraversabilityConfig::default(), 1001).unwrap();
    let trials = protocol::hcl_max(&h.trajectories, &cfg);
    assert_eq!(trials.len(), hc.families.len() * hc.instances * 3);
    for f in &hc.families {
        let n = trials
            .iter()
            .filter(|t| t.labels.family.as_deref() == Some(f.name()))
            .count();
        assert_eq!(n, hc.instances * 3);
    }
    let top: Vec<_> = h
        .trajectories
        .iter()
        .filter(|t| t.level == hc.levels - 1)
        .collect();
    for t in &trials {
        assert_eq!(t.waypoints_m.len(), 9);
        assert!(
            top.iter()
                .any(|x| x.spawn_m == t.waypoints_m[0] && x.waypoints_m == t.waypoints_m[1..])
        );
    }
}

#[test]
fn hcl_levels_runs_every_level_of_every_family_and_groups_by_level() {
    let cfg = ProtocolConfig {
        hcl_level_rollouts: 2,
        ..Default::default()
    };
    let hc = hcl::HclConfig::default();
    let h = hcl::generate(&hc, &TraversabilityConfig::default(), 1001).unwrap();
    let trials = protocol::hcl_levels(&h.trajectories, &cfg);
    assert_eq!(
        trials.len(),
        hc.families.len() * hc.levels * hc.instances * 2
    );
    for (t, x) in trials.chunks(2).zip(&h.trajectories) {
        assert_eq!(t[0], t[1]);
        assert_eq!(t[0].labels.level, Some(x.level));
        assert_eq!(t[0].labels.family.as_deref(), Some(x.family.name()));
        assert_eq!(t[0].waypoints_m[0], x.spawn_m);
        assert_eq!(t[0].waypoints_m[1..], x.waypoints_m[..]);
    }
    // Success on every trial of level 0, on none above: the groups and the
    // per-level rates must say exactly that.
    let outcomes: Vec<TrialOutcome> = trials
        .iter()
        .map(|t| {
            let s = t.labels.level == Some(0);
            TrialOutcome {
                success: s,
                goals_reached: if s { 8 } else { 3 },
                num_goals: 8,
                fell: !s,
            }
        })
        .collect();
    let (groups, levels) = summarise(Protocol::HclLevels, &trials, &outcomes, &cfg);
    assert_eq!(groups.len(), hc.families.len() * hc.levels);
    assert_eq!(levels.len(), hc.levels);
    let per_level = (hc.families.len() * hc.instances * 2) as u64;
    for (l, g) in levels.iter().enumerate() {
        assert_eq!(g.level, Some(l));
        let s = if l == 0 { per_level } else { 0 };
        assert_eq!(g.success, Rate::new(s, per_level), "level {l}");
    }
    for g in &groups {
        let want = if g.level == Some(0) { 1.0 } else { 0.0 };
        assert_eq!(g.success.rate, want, "{}", g.key);
    }
    // hcl-max is the top level of the same trials.
    let top = protocol::hcl_max(
        &h.trajectories,
        &ProtocolConfig {
            hcl_rollouts: 2,
            ..cfg
        },
    );
    let top_levels: Vec<_> = trials
        .iter()
        .filter(|t| t.labels.level == Some(hc.levels - 1))
        .cloned()
        .collect();
    assert_eq!(top, top_levels);
}

#[test]
fn outcomes_group_by_height_bin() {
    let cfg = ProtocolConfig::default();
    let mk = |p: usize, h: f32| tacl_eval::Trial {
        waypoints_m: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        labels: tacl_eval::protocol::TrialLabels {
            platform: Some(p),
            height_m: Some(h),
            ..Default::default()
        },
    };
    let trials = vec![mk(0, 0.12), mk(0, 0.12), mk(1, 0.18), mk(2, 0.45)];
    let ok = |s: bool| TrialOutcome {
        success: s,
        goals_reached: if s { 2 } else { 1 },
        num_goals: 2,
        fell: !s,
    };
    let outcomes = vec![ok(true), ok(false), ok(true), ok(false)];
    let (groups, bins) = summarise(Protocol::MapAClimb, &trials, &outcomes, &cfg);
    assert_eq!(groups.len(), 3);
    assert_eq!(groups[0].success, Rate::new(1, 2));
    assert_eq!(bins.len(), 2);
    assert_eq!(bins[0].success, Rate::new(2, 3));
    assert_eq!(bins[0].key, "0.10-0.20 m");
    assert_eq!(bins[1].success, Rate::new(0, 1));
    assert!((bins[0].mean_completion - (1.0 + 0.5 + 1.0) / 3.0).abs() < 1e-12);
}
