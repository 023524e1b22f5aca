//! Map-A geometry and the determinism of both generators.

use tacl_terrain::generate::hcl::{self, HclConfig};
use tacl_terrain::generate::map_a::{self, MapAConfig};
use tacl_terrain::{TerrainLayers, TraversabilityConfig};

#[test]
fn same_seed_gives_the_same_map_bit_for_bit_and_another_seed_differs() {
    let a1 = map_a::generate(&MapAConfig::default(), 7).unwrap();
    let a2 = map_a::generate(&MapAConfig::default(), 7).unwrap();
    let a3 = map_a::generate(&MapAConfig::default(), 8).unwrap();
    let bits = |m: &tacl_terrain::HeightMap| {
        m.heights_m()
            .iter()
            .map(|h| h.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a1.map), bits(&a2.map));
    assert_eq!(a1.obstacles, a2.obstacles);
    assert_ne!(bits(&a1.map), bits(&a3.map));

    let trav = TraversabilityConfig::default();
    let h1 = hcl::generate(&HclConfig::default(), &trav, 7).unwrap();
    let h2 = hcl::generate(&HclConfig::default(), &trav, 7).unwrap();
    let h3 = hcl::generate(&HclConfig::default(), &trav, 8).unwrap();
    assert_eq!(bits(&h1.map), bits(&h2.map));
    assert_eq!(h1.trajectories, h2.trajectories);
    assert_ne!(bits(&h1.map), bits(&h3.map));
    assert_ne!(h1.trajectories, h3.trajectories);
}

#[test]
fn hcl_map_does_not_depend_on_the_thread_count() {
    let trav = TraversabilityConfig::default();
    let cfg = HclConfig {
        instances: 2,
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let a = one.install(|| hcl::generate(&cfg, &trav, 3).unwrap());
    let b = hcl::generate(&cfg, &trav, 3).unwrap();
    assert_eq!(a.map, b.map);
}

#[test]
fn map_a_heights_rise_along_x_from_005_to_06() {
    let cfg = MapAConfig::default();
    let a = map_a::generate(&cfg, 1).unwrap();
    assert!(
        a.obstacles.len() >= 30,
        "only {} obstacles placed",
        a.obstacles.len()
    );
    let circles = a
        .obstacles
        .iter()
        .filter(|o| matches!(o.footprint, map_a::Footprint::Circle { .. }))
        .count();
    assert!(
        circles > 5 && circles < a.obstacles.len() - 5,
        "{circles} circles"
    );
    for o in &a.obstacles {
        assert!(
            (0.05 - 1e-6..=0.6 + 1e-6).contains(&o.top_height_m),
            "{o:?}"
        );
    }
    // Height is a non-decreasing function of the centre's x.
    let mut by_x = a.obstacles.clone();
    by_x.sort_by(|p, q| p.centre_m[0].total_cmp(&q.centre_m[0]));
    assert!(
        by_x.windows(2)
            .all(|w| w[1].top_height_m >= w[0].top_height_m)
    );
    let lo = by_x.first().unwrap().top_height_m;
    let hi = by_x.last().unwrap().top_height_m;
    assert!(lo < 0.1 && hi > 0.55, "{lo}..{hi}");
    // Every band of 12 holds an obstacle.
    let band_w = (31.95 - 3.0) / 12.0;
    for b in 0..12 {
        let x0 = 1.5 + b as f32 * band_w;
        assert!(
            a.obstacles
                .iter()
                .any(|o| o.centre_m[0] >= x0 && o.centre_m[0] <= x0 + band_w),
            "band {b}"
        );
    }
}

#[test]
fn map_a_obstacles_are_written_where_they_are_listed_and_keep_clearance() {
    let cfg = MapAConfig::default();
    let a = map_a::generate(&cfg, 2).unwrap();
    let layers = TerrainLayers::compute(&a.map, &TraversabilityConfig::default()).unwrap();
    for (i, o) in a.obstacles.iter().enumerate() {
        // The centre is on the top (roughness at most 0.02 m) and traversable.
        let h = a.map.sample_bilinear(o.centre_m[0], o.centre_m[1]);
        assert!(
            (h - o.top_height_m).abs() <= 0.02 + 1e-4,
            "obstacle {i}: {h} vs {}",
            o.top_height_m
        );
        assert!(
            layers
                .traversable
                .at_world(&a.map, o.centre_m[0], o.centre_m[1])
        );
        // Just outside the bounding circle is ground.
        let r = o.bounding_radius_m() + 0.1;
        let g = a.map.sample_bilinear(o.centre_m[0] + r, o.centre_m[1]);
        assert!(g.abs() <= 0.02 + 1e-4, "obstacle {i}: ground {g} beside it");
        for p in &a.obstacles[i + 1..] {
            let d = (o.centre_m[0] - p.centre_m[0]).hypot(o.centre_m[1] - p.centre_m[1]);
            assert!(
                d + 1e-4 >= o.bounding_radius_m() + p.bounding_radius_m() + cfg.clearance_m as f32
            );
        }
    }
    // Platform rims are cliff edges for every height of at least 0.08 m + roughness.
    for o in a.obstacles.iter().filter(|o| o.top_height_m >= 0.15) {
        // Walk from the centre outward past the bounding circle.
        let r = o.bounding_radius_m() + 0.2;
        let mut found = false;
        for k in 0..=(r / 0.025) as usize {
            let x = o.centre_m[0] - k as f32 * 0.025;
            found |= layers.cliff_edges.at_world(&a.map, x, o.centre_m[1]);
        }
        assert!(found, "no cliff edge found across the rim of {o:?}");
    }
}

#[test]
fn bad_generator_configs_are_rejected_with_the_field_named() {
    let e = map_a::generate(
        &MapAConfig {
            length_m: 2.0,
            ..Default::default()
        },
        1,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("length_m") && e.to_string().contains("[8, 500]"),
        "{e}"
    );
    let e = hcl::generate(
        &HclConfig {
            levels: 1,
            ..Default::default()
        },
        &TraversabilityConfig::default(),
        1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("levels"), "{e}");
    let e = hcl::generate(
        &HclConfig {
            roughness_m: [0.05, 0.01],
            ..Default::default()
        },
        &TraversabilityConfig::default(),
        1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("roughness_m"), "{e}");
}
