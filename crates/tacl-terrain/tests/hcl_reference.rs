//! The curriculum map against the per-level tables of
//! Extreme Parkour's `legged_gym/utils/terrain.py` (commit d2ffe27), and the geometry
//! the generators write.

use tacl_terrain::generate::hcl::gap::GapParams;
use tacl_terrain::generate::hcl::hurdle::HurdleParams;
use tacl_terrain::generate::hcl::parkour::ParkourParams;
use tacl_terrain::generate::hcl::step::StepParams;
use tacl_terrain::generate::hcl::{self, Family, HclConfig, MID_Y, PLATFORM_LEN, SUB_NX, SUB_NY};
use tacl_terrain::generate::part_rng;
use tacl_terrain::{TerrainLayers, TraversabilityConfig};

fn d(level: usize) -> f64 {
    level as f64 / 9.0
}

#[test]
fn stone_parameters_match_the_reference_table() {
    // level: x-gap [lo,hi), lateral [lo,hi), snapped lengths, incline, last incline
    type Row = ((i32, i32), (i32, i32), &'static [i32], i32, i32);
    let table: [Row; 10] = [
        ((-2, 2), (4, 6), &[20], 0, 20),
        ((-2, 3), (4, 6), &[16, 20], 6, 23),
        ((-2, 3), (4, 6), &[16, 20], 11, 27),
        ((-2, 4), (4, 7), &[16, 20], 17, 30),
        ((-2, 5), (4, 7), &[16, 20], 22, 33),
        ((-2, 5), (4, 7), &[16], 28, 37),
        ((-2, 6), (4, 7), &[16], 33, 40),
        ((-2, 7), (4, 8), &[12, 16], 39, 43),
        ((-2, 7), (4, 8), &[12, 16], 44, 47),
        ((-2, 8), (4, 8), &[12, 16], 50, 50),
    ];
    for (level, (xg, lat, lens, inc, last)) in table.iter().enumerate() {
        let p = ParkourParams::for_difficulty(d(level));
        assert_eq!(p.x_gap_cells, *xg, "level {level} x gap");
        assert_eq!(p.lateral_cells, *lat, "level {level} lateral");
        assert_eq!(p.incline_units, *inc, "level {level} incline");
        assert_eq!(p.last_incline_units, *last, "level {level} last incline");
        // Every length the range can snap to is in the table's set.
        let (lo, hi) = p.stone_len_range_m;
        for k in 0..=100 {
            let len = ParkourParams::snap_stone_len(lo + (hi - lo) * k as f64 / 100.0);
            assert!(
                lens.contains(&len),
                "level {level}: snapped length {len} not in {lens:?}"
            );
        }
    }
}

#[test]
fn hurdle_parameters_match_the_reference_table() {
    // T cells, written cells, height units [lo, hi)
    let table = [
        (2, 2, (20, 30)),
        (3, 2, (22, 36)),
        (3, 2, (24, 41)),
        (4, 4, (27, 47)),
        (5, 4, (29, 52)),
        (5, 4, (31, 58)),
        (6, 6, (33, 63)),
        (7, 6, (36, 69)),
        (7, 6, (38, 74)),
        (8, 8, (40, 80)),
    ];
    for (level, (t, written, h)) in table.iter().enumerate() {
        let p = HurdleParams::for_difficulty(d(level));
        assert_eq!(p.thickness_cells, *t, "level {level}");
        assert_eq!(p.written_thickness_cells(), *written, "level {level}");
        assert_eq!(p.height_units, *h, "level {level}");
        assert_eq!(p.spacing_cells, (24, 44));
    }
}

#[test]
fn step_parameters_match_the_reference_table() {
    let table = [
        (20, (8, 32)),
        (28, (9, 33)),
        (36, (10, 34)),
        (43, (10, 34)),
        (51, (11, 35)),
        (59, (12, 36)),
        (67, (13, 37)),
        (74, (13, 37)),
        (82, (14, 38)),
        (90, (15, 39)),
    ];
    for (level, (units, depth)) in table.iter().enumerate() {
        let p = StepParams::for_difficulty(d(level));
        assert_eq!(p.step_units, *units, "level {level}");
        assert_eq!(p.depth_cells, *depth, "level {level}");
    }
}

#[test]
fn gap_parameters_match_the_reference_table() {
    let table = [
        (2, 2, (18, 32)),
        (4, 4, (20, 34)),
        (5, 4, (21, 35)),
        (7, 6, (23, 37)),
        (8, 8, (24, 38)),
        (10, 10, (26, 40)),
        (11, 10, (27, 41)),
        (13, 12, (29, 43)),
        (14, 14, (30, 44)),
        (16, 16, (32, 46)),
    ];
    for (level, (g, written, seg)) in table.iter().enumerate() {
        let p = GapParams::for_difficulty(d(level));
        assert_eq!(p.gap_cells, *g, "level {level}");
        assert_eq!(p.written_gap_cells(), *written, "level {level}");
        assert_eq!(p.segment_cells, *seg, "level {level}");
    }
}

/// Without roughness, the written geometry follows the parameters exactly.
#[test]
fn generated_obstacles_follow_their_level_parameters() {
    for level in 0..10 {
        for instance in 0..6u64 {
            let seed = [level as u64, instance];
            for family in Family::ALL {
                let mut rng = part_rng(77, &seed);
                let sub = hcl::generate_sub_terrain(family, d(level), [0.0, 0.0], &mut rng);
                let g = &sub.grid;
                assert_eq!((g.nx, g.ny), (SUB_NX, SUB_NY));
                assert_eq!(sub.obstacles.len(), 6, "{family:?}");
                // Start platform and pads at 0.
                // (Stones may reach 9 cells into the platform, as in the reference.)
                for x in 2..PLATFORM_LEN as usize - 10 {
                    assert_eq!(g.get(x, MID_Y as usize), 0, "{family:?} platform");
                }
                let at = |x: i32, y: i32| g.get(x as usize, y as usize);
                match family {
                    Family::Step => {
                        let p = StepParams::for_difficulty(d(level));
                        let pattern = [1, 2, 3, 3, 2, 1];
                        for (k, o) in sub.obstacles.iter().enumerate() {
                            let depth = o.x_cells[1] - o.x_cells[0];
                            assert!((p.depth_cells.0..p.depth_cells.1).contains(&depth));
                            assert_eq!(o.units, [pattern[k] * p.step_units; 2], "step height");
                            let ymid = (o.y_cells[0] + o.y_cells[1]) / 2;
                            assert_eq!(at(o.x_cells[0], ymid), o.units[0]);
                            assert_eq!(at(o.x_cells[1] - 1, ymid), o.units[0]);
                            assert_eq!(
                                at(o.x_cells[0], o.y_cells[0] - 1),
                                0,
                                "outside the corridor"
                            );
                        }
                    }
                    Family::Gap => {
                        let p = GapParams::for_difficulty(d(level));
                        for o in &sub.obstacles {
                            assert_eq!(
                                o.x_cells[1] - o.x_cells[0],
                                p.written_gap_cells(),
                                "gap width"
                            );
                            assert!(
                                o.units[0] <= -40 && o.units[0] >= -200,
                                "pit depth 0.2-1.0 m"
                            );
                            for y in 2..SUB_NY as i32 - 2 {
                                assert_eq!(at(o.x_cells[0], y), o.units[0], "gap spans the width");
                                assert_eq!(at(o.x_cells[1] - 1, y), o.units[0]);
                            }
                            assert_ne!(
                                at(o.x_cells[1], MID_Y),
                                o.units[0],
                                "platform after the gap"
                            );
                        }
                    }
                    Family::Hurdle => {
                        let p = HurdleParams::for_difficulty(d(level));
                        for o in &sub.obstacles {
                            assert_eq!(o.x_cells[1] - o.x_cells[0], p.written_thickness_cells());
                            assert!(
                                (p.height_units.0..p.height_units.1).contains(&o.units[0]),
                                "hurdle height"
                            );
                            let ymid = (o.y_cells[0] + o.y_cells[1]) / 2;
                            assert_eq!(at(o.x_cells[0], ymid), o.units[0]);
                            assert_eq!(at(o.x_cells[0] - 1, ymid), 0);
                            assert_eq!(
                                at(o.x_cells[0], o.y_cells[1]),
                                0,
                                "outside the hurdle window"
                            );
                            let hvw = (o.y_cells[1] - o.y_cells[0]) / 2;
                            assert!((8..=16).contains(&hvw));
                        }
                    }
                    Family::Parkour => {
                        let p = ParkourParams::for_difficulty(d(level));
                        for (k, o) in sub.obstacles.iter().enumerate() {
                            let len = o.x_cells[1] - o.x_cells[0];
                            let inc = if k == 5 {
                                p.last_incline_units
                            } else {
                                p.incline_units
                            };
                            if k == 5 {
                                assert_eq!(len, 32);
                            } else {
                                let (lo, hi) = p.stone_len_range_m;
                                assert!(
                                    len == ParkourParams::snap_stone_len(lo)
                                        || len == ParkourParams::snap_stone_len(hi)
                                );
                            }
                            assert_eq!(o.units, [-inc, inc], "stone incline");
                            assert_eq!(o.y_cells[1] - o.y_cells[0], 20);
                            let xmid = (o.x_cells[0] + o.x_cells[1]) / 2;
                            let tilt = (at(xmid, o.y_cells[0]) - at(xmid, o.y_cells[1] - 1)).abs();
                            assert_eq!(tilt, 2 * inc, "stone tilt across its width");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn roughness_amplitude_is_drawn_in_the_reference_range() {
    for family in Family::ALL {
        let mut rng = part_rng(5, &[1]);
        let rough = hcl::generate_sub_terrain(family, 0.5, [0.02, 0.06], &mut rng);
        let mut rng = part_rng(5, &[1]);
        let smooth = hcl::generate_sub_terrain(family, 0.5, [0.0, 0.0], &mut rng);
        assert_eq!(
            rough.obstacles, smooth.obstacles,
            "roughness must not move obstacles"
        );
        assert!((0.02..=0.06).contains(&rough.roughness_m));
        let lim = (rough.roughness_m / 0.005) as i32;
        let diff: Vec<i32> = rough
            .grid
            .units
            .iter()
            .zip(&smooth.grid.units)
            .map(|(a, b)| a - b)
            .collect();
        assert!(diff.iter().all(|v| v.abs() <= lim));
        assert!(diff.iter().any(|&v| v != 0));
    }
}

#[test]
fn every_predefined_waypoint_and_spawn_is_traversable() {
    for seed in [1, 2] {
        let m = hcl::generate(
            &HclConfig::default(),
            &TraversabilityConfig::default(),
            seed,
        )
        .unwrap();
        assert_eq!(m.trajectories.len(), 320);
        let layers = TerrainLayers::compute(&m.map, &TraversabilityConfig::default()).unwrap();
        let shifts: Vec<f32> = m
            .trajectories
            .iter()
            .flat_map(|t| t.goal_shift_m.iter().copied())
            .collect();
        let moved = shifts.iter().filter(|&&s| s > 0.0).count();
        assert!(
            moved * 100 < shifts.len(),
            "seed {seed}: {moved} of {} goals moved",
            shifts.len()
        );
        assert!(shifts.iter().all(|&s| s <= 0.3 + 1e-6));
        for t in &m.trajectories {
            if t.family != Family::Parkour {
                assert!(
                    t.goal_shift_m.iter().all(|&s| s == 0.0),
                    "{:?} goals stay where the reference puts them",
                    t.family
                );
            }
            assert_eq!(t.waypoints_m.len(), 8);
            for (k, p) in std::iter::once(&t.spawn_m)
                .chain(&t.waypoints_m)
                .enumerate()
            {
                assert!(
                    layers.traversable.at_world(&m.map, p[0], p[1]),
                    "seed {seed}: {:?} level {} instance {} point {k} at {p:?} is not traversable",
                    t.family,
                    t.level,
                    t.instance
                );
            }
        }
    }
}

#[test]
fn layout_is_4_families_x_8_instances_x_10_levels() {
    let m = hcl::generate(&HclConfig::default(), &TraversabilityConfig::default(), 1).unwrap();
    assert_eq!((m.map.nx(), m.map.ny()), (3800, 2760));
    assert_eq!(m.map.origin_m(), [-5.0, -5.0]);
    for t in &m.trajectories {
        assert_eq!(t.family, Family::ALL[t.column / 8]);
        assert_eq!(t.instance, t.column % 8);
        assert_eq!(
            t.sub_terrain_origin_m,
            [18.0 * t.level as f32, 4.0 * t.column as f32]
        );
        // Goals progress along x inside (or just past) their sub-terrain.
        let x0 = t.sub_terrain_origin_m[0];
        assert!(t.waypoints_m.windows(2).all(|w| w[1][0] >= w[0][0] - 0.2));
        assert!(t.waypoints_m.iter().all(|p| p[0] > x0 && p[0] < x0 + 18.0));
        assert!(
            t.waypoints_m
                .iter()
                .all(|p| (p[1] - t.sub_terrain_origin_m[1] - 2.0).abs() <= 0.45)
        );
    }
    let mut count = std::collections::HashMap::new();
    for t in &m.trajectories {
        *count.entry((t.family, t.level)).or_insert(0) += 1;
    }
    assert_eq!(count.len(), 40);
    assert!(count.values().all(|&c| c == 8));
}
