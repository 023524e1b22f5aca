//! `tacl distill` refuses bad starts with exit 1 and a message naming what
//! is wrong, leaving no folder behind; the shipped configuration loads.

use std::process::Command;

fn tacl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs")
}

fn refused(o: &std::process::Output) -> String {
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn distill_refuses_bad_starts_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("student");
    let o = out.to_str().unwrap();
    let e = refused(&tacl(&["distill", "--out", o]));
    assert!(e.contains("--teacher"), "{e}");
    let missing = dir.path().join("no-such-run");
    let e = refused(&tacl(&[
        "distill",
        "--teacher",
        missing.to_str().unwrap(),
        "--out",
        o,
    ]));
    assert!(
        e.contains("no-such-run") && e.contains("config.toml"),
        "{e}"
    );
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "[learn]\nlearning_rate = 2.0\n").unwrap();
    let e = refused(&tacl(&[
        "distill",
        "--teacher",
        missing.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        o,
    ]));
    assert!(
        e.contains("bad.toml") && e.contains("learn.learning_rate") && e.contains("(0, 1]"),
        "{e}"
    );
    let e = refused(&tacl(&["distill", "--out", o, "--resume"]));
    assert!(e.contains("distill.toml"), "{e}");
    assert!(!out.exists());
    // The shipped configuration is valid.
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/distill-cpu.toml"
    );
    tacl_distill_config_loads(shipped);
}

fn tacl_distill_config_loads(path: &str) {
    let e = refused(&tacl(&[
        "distill",
        "--teacher",
        "/nonexistent-teacher",
        "--config",
        path,
        "--out",
        "/nonexistent-dir/x",
    ]));
    // It got past the configuration to the teacher.
    assert!(e.contains("nonexistent-teacher"), "{e}");
}
