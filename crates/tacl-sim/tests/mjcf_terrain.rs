//! MuJoCo's height-field conventions hold in tacl: a PNG's top image row is
//! the +y edge (in tacl's `HeightMap`, in an MJCF scene that uses the same
//! file, and in the model tacl compiles from the map), and a colour PNG is
//! read by its red channel, as MuJoCo reads it.

use std::path::Path;
use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel};
use tacl_sim::mjcf_terrain::heightmap_from_mjcf;
use tacl_terrain::HeightMap;

const W: u32 = 8;
const H: u32 = 6;
const CELL_M: f64 = 0.5;

/// Grey value of image pixel (column c, row r): a bright top row, one
/// mid-grey pixel below it (asymmetric in x too), the rest 0.
fn grey(c: u32, r: u32) -> u8 {
    match (c, r) {
        (_, 0) => 255,
        (2, 1) => 128,
        _ => 0,
    }
}

fn write_sidecar(png: &Path) {
    std::fs::write(
        png.with_extension("json"),
        format!(r#"{{"cell_size_m": {CELL_M}, "vertical_scale_m": 0.01, "offset_m": 0.0}}"#),
    )
    .unwrap();
}

/// A scene with the PNG as its height field, centred so that sample (0, 0)
/// is at the world origin; 255 units are 2.55 m, as in the sidecar.
fn write_scene(dir: &Path, png: &str) -> std::path::PathBuf {
    let (rx, ry) = ((W - 1) as f64 * CELL_M / 2.0, (H - 1) as f64 * CELL_M / 2.0);
    let p = dir.join(format!("{png}.xml"));
    std::fs::write(
        &p,
        format!(
            r#"<mujoco><asset><hfield name="t" file="{png}" size="{rx} {ry} 2.55 0.5"/></asset>
            <worldbody><geom type="hfield" hfield="t" pos="{rx} {ry} 0"/></worldbody></mujoco>"#
        ),
    )
    .unwrap();
    p
}

/// Height where a ray straight down from 10 m at (x, y) hits the model.
fn ray_height(model: MjModel, x: f64, y: f64) -> f64 {
    let mut d = MjData::new(Arc::new(model));
    d.forward();
    let (geom, dist) = d.ray(&[x, y, 10.0], &[0.0, 0.0, -1.0], None, true, None, None);
    assert!(geom.is_some(), "the ray at ({x}, {y}) hits nothing");
    10.0 - dist
}

fn assert_same(a: &HeightMap, b: &HeightMap) {
    assert_eq!((a.nx(), a.ny(), a.cell_m()), (b.nx(), b.ny(), b.cell_m()));
    assert_eq!(a.origin_m(), b.origin_m());
    for (i, (x, y)) in a.heights_m().iter().zip(b.heights_m()).enumerate() {
        assert!((x - y).abs() < 1e-4, "sample {i}: {x} against {y}");
    }
}

#[test]
fn a_png_top_row_is_the_plus_y_edge_in_tacl_and_in_mujoco_alike() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("m.png");
    image::GrayImage::from_fn(W, H, |c, r| image::Luma([grey(c, r)]))
        .save(&png)
        .unwrap();
    write_sidecar(&png);

    // tacl's reading: grid row ny - 1 (the largest y) is the image's top row.
    let map = tacl_terrain::io::load(&png).unwrap();
    let (nx, ny) = (map.nx(), map.ny());
    let h = |ix: usize, iy: usize| map.heights_m()[iy * nx + ix];
    assert!((h(0, ny - 1) - 2.55).abs() < 1e-5 && h(5, ny - 1) > 2.5);
    assert_eq!(h(0, 0), 0.0);
    assert!((h(2, ny - 2) - 1.28).abs() < 1e-5, "{}", h(2, ny - 2));
    assert_eq!(h(3, ny - 2), 0.0);

    // The same file in an MJCF scene, as MuJoCo compiles it.
    let scene = write_scene(dir.path(), "m.png");
    assert_same(&heightmap_from_mjcf(&scene).unwrap(), &map);
    let top_y = (H - 1) as f64 * CELL_M;
    let mj = || MjModel::from_xml(&scene).unwrap();
    assert!((ray_height(mj(), 1.0, top_y) - 2.55).abs() < 1e-3);
    assert!(ray_height(mj(), 1.0, 0.0).abs() < 1e-3);
    assert!((ray_height(mj(), 2.0 * CELL_M, top_y - CELL_M) - 1.28).abs() < 1e-2);

    // The model tacl compiles from the map (the Go2 on it) agrees.
    let model = tacl_sim::robot::TerrainModel::build(
        &tacl_sim::RobotSpec::go2(),
        &map,
        &Default::default(),
        &Default::default(),
        &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
    )
    .unwrap();
    let m = (*model.models[0]).clone();
    assert!((ray_height(m.clone(), 3.0, top_y) - 2.55).abs() < 1e-3);
    assert!(ray_height(m, 3.0, 0.2).abs() < 1e-3);
}

#[test]
fn a_colour_png_is_read_by_its_red_channel_as_mujoco_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("c.png");
    // Red carries the terrain; green and blue differ from it everywhere.
    image::RgbImage::from_fn(W, H, |c, r| {
        let v = grey(c, r);
        image::Rgb([v, 255 - v, 37])
    })
    .save(&png)
    .unwrap();
    write_sidecar(&png);
    let map = tacl_terrain::io::load(&png).unwrap();
    let scene = write_scene(dir.path(), "c.png");
    assert_same(&heightmap_from_mjcf(&scene).unwrap(), &map);
    assert!((map.heights_m()[(map.ny() - 1) * map.nx()] - 2.55).abs() < 1e-5);
}

#[test]
fn scenes_tacl_cannot_take_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("none.xml");
    std::fs::write(
        &p,
        "<mujoco><worldbody><geom type=\"plane\" size=\"1 1 1\"/></worldbody></mujoco>",
    )
    .unwrap();
    let e = heightmap_from_mjcf(&p).unwrap_err().to_string();
    assert!(
        e.contains("none.xml") && e.contains("0 height-field geoms"),
        "{e}"
    );
    let p = dir.path().join("broken.xml");
    std::fs::write(&p, "<mujoco><worldbody>").unwrap();
    let e = heightmap_from_mjcf(&p).unwrap_err().to_string();
    assert!(
        e.contains("broken.xml") && e.contains("does not compile"),
        "{e}"
    );
}
