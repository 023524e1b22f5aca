//! `tacl map` end to end: the files it writes, and every bad input it must
//! refuse with a clear message, a non-zero exit and no partial output.

use std::path::Path;
use std::process::{Command, Output};

fn tacl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs a command that must fail; returns its error message.
fn fails(args: &[&str]) -> String {
    let o = tacl(args);
    assert!(
        !o.status.success(),
        "{args:?} succeeded: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    stderr(&o)
}

fn write_npy_f32(path: &Path, shape: &[u64], data: &[f32]) {
    use npyz::WriterBuilder;
    let mut bytes = Vec::new();
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(&mut bytes)
        .begin_nd()
        .unwrap();
    w.extend(data.iter().copied()).unwrap();
    w.finish().unwrap();
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn map_a_preset_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a");
    let o = tacl(&[
        "map",
        "--preset",
        "map-a",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "heightmap.png",
        "heightmap.json",
        "heightmap.npy",
        "trajectories.json",
        "preview.png",
        "map.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trajectories.json")).unwrap())
            .unwrap();
    assert_eq!(t["preset"], "map-a");
    let obstacles = t["obstacles"].as_array().unwrap();
    assert!(obstacles.len() >= 30, "{} obstacles", obstacles.len());
    for ob in obstacles {
        assert!(ob["shape"] == "circle" || ob["shape"] == "box");
        assert!(
            ob["centre_m"].as_array().unwrap().len() == 2 && ob["top_height_m"].as_f64().is_some()
        );
    }
    // The PNG and the .npy describe the same map, up to the vertical quantum.
    let png = tacl_terrain::io::load(&out.join("heightmap.png")).unwrap();
    let npy = tacl_terrain::io::load(&out.join("heightmap.npy")).unwrap();
    assert_eq!((png.nx(), png.ny()), (640, 320));
    for (a, b) in png.heights_m().iter().zip(npy.heights_m()) {
        assert!((a - b).abs() < 1e-6);
    }
    // No staging folders left behind.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");

    // Inspecting the written map reports its size and traversable fraction.
    let o = tacl(&[
        "map",
        "--input",
        out.join("heightmap.png").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("640 x 320 samples") && text.contains("traversable"),
        "{text}"
    );
    assert!(out.join("heightmap-preview.png").is_file());
    // The folder itself, as `train` takes it.
    let o = tacl(&["map", "--input", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("640 x 320 samples"));
}

#[test]
fn map_hcl_preset_lists_all_320_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("h");
    let o = tacl(&[
        "map",
        "--preset",
        "map-hcl",
        "--seed",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--preview-px",
        "400",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trajectories.json")).unwrap())
            .unwrap();
    let list = t["trajectories"].as_array().unwrap();
    assert_eq!(list.len(), 320);
    for tr in list {
        assert!(["parkour", "hurdle", "step", "gap"].contains(&tr["family"].as_str().unwrap()));
        assert!(tr["level"].as_u64().unwrap() <= 9 && tr["instance"].as_u64().unwrap() <= 7);
        assert_eq!(tr["waypoints_m"].as_array().unwrap().len(), 8);
    }
}

#[test]
fn unknown_preset_and_bad_config_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let e = fails(&["map", "--preset", "map-z", "--out", out.to_str().unwrap()]);
    assert!(
        e.contains("unknown preset `map-z`") && e.contains("map-a, map-hcl"),
        "{e}"
    );
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "[map_a]\nlength_m = 1.0\n").unwrap();
    let e = fails(&[
        "map",
        "--preset",
        "map-a",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        e.contains("c.toml") && e.contains("length_m") && e.contains("[8, 500]"),
        "{e}"
    );
    std::fs::write(&cfg, "[map_a]\nlenght_m = 30.0\n").unwrap();
    let e = fails(&[
        "map",
        "--preset",
        "map-a",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("c.toml") && e.contains("lenght_m"), "{e}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the config file remains"
    );
}

#[test]
fn bad_height_map_files_are_rejected_with_file_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    let s = |n: &str| p(n).to_str().unwrap().to_string();
    let sidecar = r#"{"cell_size_m": 0.05, "vertical_scale_m": 0.005, "offset_m": 0.0}"#;

    // Missing file.
    let e = fails(&["map", "--input", &s("none.png")]);
    assert!(e.contains("none.png"), "{e}");

    // Unsupported format.
    std::fs::write(p("m.tif"), b"II*\0").unwrap();
    let e = fails(&["map", "--input", &s("m.tif")]);
    assert!(
        e.contains("m.tif") && e.contains("unsupported height-map format"),
        "{e}"
    );

    // Corrupt PNG.
    std::fs::write(p("bad.png"), b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    std::fs::write(p("bad.json"), sidecar).unwrap();
    let e = fails(&["map", "--input", &s("bad.png")]);
    assert!(e.contains("bad.png") && e.contains("corrupt PNG"), "{e}");

    // A header that claims 100 000 x 100 000 pixels is refused by its size,
    // before decoding asks for the memory.
    std::fs::write(p("huge.png"), png_header_only(100_000, 100_000)).unwrap();
    std::fs::write(p("huge.json"), sidecar).unwrap();
    let e = fails(&["map", "--input", &s("huge.png")]);
    assert!(
        e.contains("huge.png") && e.contains("100000 x 100000") && e.contains("20000 per side"),
        "{e}"
    );

    // A colour PNG is taken as MuJoCo takes it (its red channel).
    image::RgbImage::new(8, 8).save(p("rgb.png")).unwrap();
    std::fs::write(p("rgb.json"), sidecar).unwrap();
    let ok = tempfile::tempdir().unwrap();
    let o = tacl(&[
        "map",
        "--input",
        &s("rgb.png"),
        "--out",
        ok.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = fails(&["map", "--input", &s("rgb.png"), "--preview-px", "0"]);
    assert!(
        e.contains("--preview-px") && e.contains("[16, 20000]"),
        "{e}"
    );

    // Sidecar missing, missing a field, out of range, unknown field.
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(8, 8)
        .save(p("g.png"))
        .unwrap();
    let e = fails(&["map", "--input", &s("g.png")]);
    assert!(
        e.contains("g.json") && e.contains("sidecar not found"),
        "{e}"
    );
    std::fs::write(p("g.json"), r#"{"vertical_scale_m": 0.005, "offset_m": 0}"#).unwrap();
    let e = fails(&["map", "--input", &s("g.png")]);
    assert!(e.contains("g.json") && e.contains("cell_size_m"), "{e}");
    std::fs::write(p("g.json"), r#"{"cell_size_m": 0.05, "offset_m": 0}"#).unwrap();
    let e = fails(&["map", "--input", &s("g.png")]);
    assert!(
        e.contains("g.json") && e.contains("vertical_scale_m") && e.contains("missing"),
        "{e}"
    );
    std::fs::write(
        p("g.json"),
        r#"{"cell_size_m": -1, "vertical_scale_m": 0.005, "offset_m": 0}"#,
    )
    .unwrap();
    let e = fails(&["map", "--input", &s("g.png")]);
    assert!(
        e.contains("g.json") && e.contains("cell_size_m") && e.contains("(0, 10]"),
        "{e}"
    );
    std::fs::write(
        p("g.json"),
        r#"{"cell_size_m": 0.05, "vertical_scale_m": 5, "offset_m": 0}"#,
    )
    .unwrap();
    let e = fails(&["map", "--input", &s("g.png")]);
    assert!(
        e.contains("vertical_scale_m") && e.contains("(0, 1]"),
        "{e}"
    );
    std::fs::write(p("g.json"), r#"{"cell_size_m": 0.05, "cell_m": 1}"#).unwrap();
    let e = fails(&["map", "--input", &s("g.png")]);
    assert!(e.contains("g.json") && e.contains("cell_m"), "{e}");

    // .npy: NaN, infinite, empty, corrupt, wrong dtype, wrong rank.
    std::fs::write(p("n.json"), r#"{"cell_size_m": 0.05}"#).unwrap();
    let mut data = vec![0.0f32; 12];
    data[7] = f32::NAN;
    write_npy_f32(&p("n.npy"), &[3, 4], &data);
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(
        e.contains("n.npy") && e.contains("not finite") && e.contains("ix 3, iy 1"),
        "{e}"
    );
    data[7] = f32::INFINITY;
    write_npy_f32(&p("n.npy"), &[3, 4], &data);
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("not finite"), "{e}");
    write_npy_f32(&p("n.npy"), &[0, 4], &[]);
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("n.npy") && e.contains("empty map"), "{e}");
    write_npy_f32(&p("n.npy"), &[12], &[0.0; 12]);
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("n.npy") && e.contains("2 dimensions"), "{e}");
    std::fs::write(p("n.npy"), b"\x93NUMPY garbage").unwrap();
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("n.npy") && e.contains("corrupt"), "{e}");
    {
        use npyz::WriterBuilder;
        let mut bytes = Vec::new();
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[2, 2])
            .writer(&mut bytes)
            .begin_nd()
            .unwrap();
        w.extend([1u8, 2, 3, 4]).unwrap();
        w.finish().unwrap();
        std::fs::write(p("n.npy"), bytes).unwrap();
    }
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(
        e.contains("n.npy") && e.contains("unsupported dtype"),
        "{e}"
    );
    // Trailing bytes after the data; scale fields on a float array; a
    // sidecar that is not an object.
    write_npy_f32(&p("n.npy"), &[3, 4], &[0.0; 12]);
    let mut full = std::fs::read(p("n.npy")).unwrap();
    full.extend_from_slice(&[0u8; 8]);
    std::fs::write(p("n.npy"), &full).unwrap();
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("n.npy") && e.contains("8 bytes after"), "{e}");
    write_npy_f32(&p("n.npy"), &[3, 4], &[0.0; 12]);
    std::fs::write(
        p("n.json"),
        r#"{"cell_size_m": 0.05, "vertical_scale_m": 0.005}"#,
    )
    .unwrap();
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(
        e.contains("n.json") && e.contains("integer files only"),
        "{e}"
    );
    std::fs::write(p("n.json"), "[0.05, 0, 0]").unwrap();
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("n.json") && e.contains("JSON object"), "{e}");
    std::fs::write(p("n.json"), r#"{"cell_size_m": 0.05}"#).unwrap();
    // A truncated data section.
    write_npy_f32(&p("n.npy"), &[3, 4], &[0.0; 12]);
    let full = std::fs::read(p("n.npy")).unwrap();
    std::fs::write(p("n.npy"), &full[..full.len() - 10]).unwrap();
    let e = fails(&["map", "--input", &s("n.npy")]);
    assert!(e.contains("n.npy") && e.contains("corrupt"), "{e}");
    // No preview is written for any of the rejected inputs.
    let previews = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("preview")
        })
        .count();
    assert_eq!(previews, 0);
}

/// A PNG of a signature and an 8-bit grey IHDR chunk claiming `w x h` pixels,
/// with no image data.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut chunk = b"IHDR".to_vec();
    chunk.extend_from_slice(&w.to_be_bytes());
    chunk.extend_from_slice(&h.to_be_bytes());
    chunk.extend_from_slice(&[8, 0, 0, 0, 0]);
    let crc = chunk.iter().fold(!0u32, |mut c, &b| {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
        c
    });
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend_from_slice(&13u32.to_be_bytes());
    out.extend_from_slice(&chunk);
    out.extend_from_slice(&(!crc).to_be_bytes());
    out
}

/// `--heights-npy` and `--at` on an MJCF scene: the heights as MuJoCo scales
/// them (the PNG normalised to [0, 1], times the elevation of `size`), at
/// the world positions of the geom, in the file and at points.
#[test]
fn heights_of_an_mjcf_scene_export_and_read_at_world_points() {
    let dir = tempfile::tempdir().unwrap();
    let s = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    // 8 x 6 samples at 0.5 m; one sample at (ix 2, iy 5) raised.
    let mut h = vec![0.0f32; 8 * 6];
    h[5 * 8 + 2] = 1.0;
    let map = tacl_terrain::HeightMap::new("test", 8, 6, 0.5, [0.0, 0.0], h).unwrap();
    tacl_terrain::io::save_png16(&map, Path::new(&s("h.png")), 0.001).unwrap();
    std::fs::write(
        s("scene.xml"),
        r#"<mujoco><asset><hfield name="t" file="h.png" size="1.75 1.25 2.55 0.5"/></asset>
        <worldbody><geom type="hfield" hfield="t" pos="1.75 1.25 0"/></worldbody></mujoco>"#,
    )
    .unwrap();
    let e = fails(&["map", "--input", &s("scene.xml"), "--at", "9,0"]);
    assert!(e.contains("--at 9,0") && e.contains("off the map"), "{e}");
    let e = fails(&["map", "--input", &s("scene.xml"), "--at", "1,nan"]);
    assert!(e.contains("two finite numbers"), "{e}");
    let e = fails(&[
        "map",
        "--input",
        &s("scene.xml"),
        "--heights-npy",
        &s("x.png"),
    ]);
    assert!(e.contains("must end in .npy"), "{e}");
    // A refused argument leaves nothing behind, not even the preview.
    assert!(!Path::new(&s("scene-preview.png")).exists());
    let o = tacl(&[
        "map",
        "--input",
        &s("scene.xml"),
        "--heights-npy",
        &s("out.npy"),
        "--at",
        "1.0,2.5",
        "--at",
        "0,0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("height at (1, 2.5) m: 2.5500 m"), "{text}");
    assert!(text.contains("height at (0, 0) m: 0.0000 m"), "{text}");
    let back = tacl_terrain::io::load(Path::new(&s("out.npy"))).unwrap();
    assert_eq!((back.nx(), back.ny(), back.cell_m()), (8, 6, 0.5));
    assert_eq!(back.origin_m(), [0.0, 0.0]);
    let raised: Vec<usize> = (0..48).filter(|&k| back.heights_m()[k] != 0.0).collect();
    assert_eq!(raised, [5 * 8 + 2]);
    assert!((back.heights_m()[5 * 8 + 2] - 2.55).abs() < 1e-6);
}

#[test]
fn the_version_names_the_engines() {
    for args in [&["--version"][..], &["map", "--version"]] {
        let o = tacl(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let engine = |name: &str| {
            out.split(&format!("{name} "))
                .nth(1)
                .and_then(|v| v.split([',', ')']).next())
                .map(str::to_owned)
        };
        for name in ["MuJoCo", "libtorch"] {
            let v = engine(name).unwrap_or_else(|| panic!("{args:?}: no {name} in {out:?}"));
            // A wheel's local label (`2.13.0+cu130`) may follow.
            let v = v.split('+').next().unwrap_or_default();
            assert!(
                v.split('.').count() == 3 && v.split('.').all(|p| p.parse::<u32>().is_ok()),
                "{args:?}: {name} {v:?} in {out:?}"
            );
        }
    }
}
