//! Headless frames of the Go2 on a flat map: not blank, the robot's
//! silhouette moves in the image when its base moves, a marker is drawn
//! where it is placed; an MP4 of them is written (where ffmpeg is).

use mujoco_rs::prelude::MjData;
use tacl_render::{FrameRenderer, Marker, Mp4Writer, View};
use tacl_sim::robot::TerrainModel;
use tacl_terrain::HeightMap;

const W: usize = 160;
const H: usize = 120;

fn model() -> TerrainModel {
    let map = HeightMap::flat(81, 81, 0.05, [-2.0, -2.0], 0.0);
    TerrainModel::build(
        &tacl_sim::RobotSpec::go2(),
        &map,
        &Default::default(),
        &Default::default(),
        &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
    )
    .unwrap()
}

/// A camera fixed on the origin, looking from the side and above.
fn fixed() -> View {
    View {
        track: false,
        lookat_m: [0.0, 0.0, 0.2],
        distance_m: 3.0,
        azimuth_deg: 90.0,
        elevation_deg: -20.0,
    }
}

/// Mean column of the pixels that differ from the empty scene's.
fn centroid_x(frame: &[u8], empty: &[u8]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, (a, b)) in frame.chunks(3).zip(empty.chunks(3)).enumerate() {
        let d: i32 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (*x as i32 - *y as i32).abs())
            .sum();
        if d > 30 {
            sum += (i % W) as f64;
            n += 1;
        }
    }
    assert!(n > 50, "the robot covers only {n} pixels");
    sum / n as f64
}

#[test]
fn frames_show_the_robot_where_it_is_and_the_markers_where_they_are() {
    let tm = model();
    let m = tm.models[0].clone();
    let base = tm.layout.base_body;
    let root = tm.layout.root_qpos;
    let mut d = MjData::new(m.clone());
    let mut r = match FrameRenderer::new(&m, W, H, base, fixed()) {
        Ok(r) => r,
        Err(e) => panic!("headless rendering is set up by `make setup`: {e}"),
    };

    // Ten frames of a known state: not blank.
    d.qpos_mut()[root + 2] = 0.35;
    d.forward();
    for _ in 0..10 {
        let f = r.render(&mut d, &[]).unwrap();
        let mean = f.iter().map(|&v| v as f64).sum::<f64>() / f.len() as f64;
        let var = f.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / f.len() as f64;
        assert!(var > 100.0, "a blank frame (variance {var})");
    }

    // The robot out of view gives the empty scene; at x = -0.5 and x = +0.5
    // its silhouette sits on either side of the image.
    let mut at = |x: f64, r: &mut FrameRenderer| {
        d.qpos_mut()[root] = x;
        d.forward();
        r.render(&mut d, &[]).unwrap().to_vec()
    };
    let empty = at(50.0, &mut r);
    let left = centroid_x(&at(-0.5, &mut r), &empty);
    let right = centroid_x(&at(0.5, &mut r), &empty);
    // Azimuth 90: the camera looks along +y, so +x is to the right.
    assert!(
        right - left > 0.1 * W as f64,
        "silhouette at {left} and {right}"
    );

    // A marker at the point looked at fills the image centre with its colour.
    let red = [1.0, 0.0, 0.0, 1.0];
    let marker = Marker {
        pos_m: [0.0, 0.0, 0.2],
        radius_m: 0.1,
        rgba: red,
    };
    d.qpos_mut()[root] = 50.0;
    d.forward();
    let f = r.render(&mut d, &[marker]).unwrap().to_vec();
    let c = ((H / 2) * W + W / 2) * 3;
    let (pr, pg, pb) = (f[c], f[c + 1], f[c + 2]);
    assert!(
        pr > 120 && pg < 60 && pb < 60,
        "centre pixel {pr} {pg} {pb}"
    );
    let e = &empty[c..c + 3];
    assert!(
        !(e[0] > 120 && e[1] < 60 && e[2] < 60),
        "the centre is red without it"
    );

    // An MP4 of a few frames, where ffmpeg is installed.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.mp4");
    match Mp4Writer::create(&out, W, H, 25.0) {
        Ok(mut v) => {
            for _ in 0..5 {
                v.write_frame(&f).unwrap();
            }
            assert_eq!(v.finish().unwrap(), 5);
            let bytes = std::fs::read(&out).unwrap();
            assert_eq!(&bytes[4..8], b"ftyp", "not an MP4");
            // Its animated thumbnail.
            let gif = dir.path().join("v.gif");
            tacl_render::video::gif_thumbnail(&out, &gif, 80, 10.0, 1.0).unwrap();
            assert_eq!(&std::fs::read(&gif).unwrap()[..6], b"GIF89a");
        }
        Err(e) => panic!("ffmpeg is installed by `make setup`: {e}"),
    }
}

#[test]
fn a_missing_encoder_says_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let e = Mp4Writer::create_with(
        std::path::Path::new("/nonexistent/ffmpeg"),
        &dir.path().join("v.mp4"),
        16,
        16,
        25.0,
    )
    .err()
    .map(|e| e.to_string())
    .expect("no encoder there");
    assert!(e.contains("apt-get install ffmpeg"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Mean RGB of the pixels in columns `c0..c1` of the middle third of the rows.
fn mean_rgb(f: &[u8], c0: usize, c1: usize) -> [f64; 3] {
    let mut s = [0.0; 3];
    let mut n = 0.0;
    for row in H / 3..2 * H / 3 {
        for col in c0..c1 {
            let i = (row * W + col) * 3;
            for k in 0..3 {
                s[k] += f[i + k] as f64;
            }
            n += 1.0;
        }
    }
    s.map(|v| v / n)
}

#[test]
fn the_terrain_is_coloured_by_height() {
    // Ground at 0 for x < 0, a 0.3 m plateau for x >= 0.
    let heights = (0..81 * 81)
        .map(|i| if i % 81 >= 40 { 0.3 } else { 0.0 })
        .collect();
    let map = HeightMap::new("plateau", 81, 81, 0.05, [-2.0, -2.0], heights).unwrap();
    let robot = tacl_sim::RobotSpec::go2();
    let (shaded, layout) = tacl_render::shaded_model(&robot, &map).unwrap();
    let shaded = std::sync::Arc::new(shaded);
    let root = layout.root_qpos;
    let mut d = MjData::new(shaded.clone());
    d.qpos_mut()[root] = 50.0;
    d.forward();
    let top = View {
        track: false,
        lookat_m: [0.0, 0.0, 0.15],
        distance_m: 3.0,
        azimuth_deg: 90.0,
        elevation_deg: -89.0,
    };
    let mut r = FrameRenderer::new(&shaded, W, H, 0, top).unwrap();
    let f = r.render(&mut d, &[]).unwrap().to_vec();
    // Viridis: the lowest cells purple (blue over green), the highest yellow
    // (red and green over blue); +x is to the right of the image.
    let low = mean_rgb(&f, W / 8, 3 * W / 8);
    let high = mean_rgb(&f, 5 * W / 8, 7 * W / 8);
    assert!(low[2] > low[1] + 20.0, "ground {low:?}");
    assert!(
        high[1] > high[2] + 40.0 && high[0] > high[2] + 40.0,
        "plateau {high:?}"
    );
}
