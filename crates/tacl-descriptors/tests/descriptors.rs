//! Descriptors on a synthetic map with a known step: where the edge lands,
//! start referencing, the mask length, the yaw's sign and wrap, the first
//! segment's convention, and partial recomputation.

use tacl_descriptors::{DescriptorBatch, DescriptorConfig, SegmentRef, describe, patch, wrap_rad};
use tacl_terrain::HeightMap;

/// 10 x 10 m at 0.05 m, ground at 0.1 m, a 0.3 m step up (to 0.4 m) for x >= 5 m.
fn step_map() -> HeightMap {
    let mut m = HeightMap::flat(201, 201, 0.05, [0.0, 0.0], 0.1);
    let (nx, ny) = (m.nx(), m.ny());
    let mut h = m.heights_m().to_vec();
    for iy in 0..ny {
        for ix in 0..nx {
            if ix as f32 * 0.05 >= 5.0 - 1e-4 {
                h[iy * nx + ix] = 0.4;
            }
        }
    }
    m = HeightMap::new("step", nx, ny, 0.05, [0.0, 0.0], h).unwrap();
    m
}

fn cfg() -> DescriptorConfig {
    DescriptorConfig {
        rows: 20,
        cols: 5,
        row_step_m: 0.1,
        col_step_m: 0.1,
        ref_rows: 2,
        ref_cols: 1,
    }
}

#[test]
fn the_step_edge_lands_on_the_right_row_start_referenced() {
    let map = step_map();
    let c = cfg();
    let (mut h, mut m) = (vec![0.0; c.cells()], vec![0.0; c.cells()]);
    // Along +x from x = 4.0: row r samples x = 4.0 + (r + 0.5) * 0.1; the
    // edge (between samples 4.95 and 5.0) falls between rows 9 (x 4.95) and 10
    // (x 5.05).
    patch(&map, &c, [4.0, 5.0], [5.5, 5.0], &mut h, &mut m);
    for col in 0..c.cols {
        for r in 0..c.rows {
            let v = h[r * c.cols + col];
            let want = if r <= 9 { 0.0 } else { 0.3 };
            assert!((v - want).abs() < 1e-5, "row {r} col {col}: {v}");
        }
    }
    // Mask: 1.5 m of segment covers rows with (r + 0.5) * 0.1 <= 1.5, i.e. 0..=14.
    for r in 0..c.rows {
        assert_eq!(
            m[r * c.cols],
            if r <= 14 { 1.0 } else { 0.0 },
            "mask row {r}"
        );
    }
    // Start referencing: starting on the top, the ground reads -0.3.
    patch(&map, &c, [6.0, 5.0], [4.0, 5.0], &mut h, &mut m);
    assert!(h[0].abs() < 1e-5 && (h[(c.rows - 1) * c.cols] + 0.3).abs() < 1e-5);
    // Heading -x: row 10 samples x = 6.0 - 1.05 = 4.95 (ground), row 9 x 5.05 (top).
    assert!(h[9 * c.cols].abs() < 1e-5);
    assert!((h[10 * c.cols] + 0.3).abs() < 1e-5);
}

#[test]
fn columns_run_to_the_left_of_the_direction() {
    let map = step_map();
    let c = cfg();
    let (mut h, mut m) = (vec![0.0; c.cells()], vec![0.0; c.cells()]);
    // Heading +y along x = 5.0: the left side (-x) is ground, the right top.
    // Column c sits (c - 2) * 0.1 m to the left: the centre column (2) at
    // x = 5.0 (top), columns 3 and 4 at x = 4.9 and 4.8 (ground).
    patch(&map, &c, [5.0, 2.0], [5.0, 3.5], &mut h, &mut m);
    // Reference = centre column = top (0.4), so the left columns read -0.3.
    assert!(
        (h[3] + 0.3).abs() < 1e-5 && (h[4] + 0.3).abs() < 1e-5,
        "{:?}",
        &h[..5]
    );
    assert!(h[0].abs() < 1e-5 && h[1].abs() < 1e-5);
    // Heading -y: the sides swap.
    patch(&map, &c, [5.0, 3.5], [5.0, 2.0], &mut h, &mut m);
    assert!(
        (h[0] + 0.3).abs() < 1e-5 && h[4].abs() < 1e-5,
        "{:?}",
        &h[..5]
    );
}

#[test]
fn relative_yaw_sign_wrap_and_the_first_segment() {
    let map = step_map();
    let c = cfg();
    let segs = [
        // First segment: flat previous patch, zero mask, zero yaw.
        SegmentRef {
            prev: None,
            start: [2.0, 2.0],
            end: [3.0, 2.0],
        },
        // +x then +y: a left turn of +pi/2.
        SegmentRef {
            prev: Some([1.0, 2.0]),
            start: [2.0, 2.0],
            end: [2.0, 3.0],
        },
        // Heading 170 deg, then -170 deg: +20 deg across the wrap.
        SegmentRef {
            prev: Some([
                3.0 - 170f32.to_radians().cos(),
                3.0 - 170f32.to_radians().sin(),
            ]),
            start: [3.0, 3.0],
            end: [
                3.0 + (-170f32).to_radians().cos(),
                3.0 + (-170f32).to_radians().sin(),
            ],
        },
    ];
    let mut b = DescriptorBatch::new(c.cells());
    describe(&map, &c, &segs, &mut b);
    assert_eq!(b.len, 3);
    let cells = c.cells();
    assert!(b.h_p[..cells].iter().all(|&v| v == 0.0));
    assert!(b.m_p[..cells].iter().all(|&v| v == 0.0));
    assert_eq!(b.yaw[0], 0.0);
    assert!(
        (b.yaw[1] - std::f32::consts::FRAC_PI_2).abs() < 1e-5,
        "{}",
        b.yaw[1]
    );
    assert!((b.yaw[2] - 20f32.to_radians()).abs() < 1e-4, "{}", b.yaw[2]);
    assert!(b.m_p[cells..2 * cells].contains(&1.0));
    assert!((wrap_rad(3.5) - (3.5 - std::f32::consts::TAU)).abs() < 1e-6);
    assert!((wrap_rad(-3.5) - (std::f32::consts::TAU - 3.5)).abs() < 1e-6);
}

#[test]
fn bad_geometry_is_named() {
    let c = DescriptorConfig {
        ref_rows: 0,
        ..Default::default()
    };
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("ref_rows") && e.contains("[1, rows"), "{e}");
    let c = DescriptorConfig {
        row_step_m: 0.0,
        ..Default::default()
    };
    assert!(c.validate().unwrap_err().to_string().contains("row_step_m"));
}
