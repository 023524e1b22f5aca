//! `tacl experiment`'s own flags refuse bad input by name, exit 1, and leave
//! nothing behind: an out-of-range or misplaced `--watch`, an unknown method,
//! an out-of-range `--eval-threads`, a folder without an experiment, and
//! `tacl demo` with a budget out of range.

use std::process::Command;

fn tacl(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs");
    (
        o.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

#[test]
fn bad_experiment_flags_are_named_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("e.toml");
    std::fs::write(&cfg, "methods = [\"randst\"]\nseeds = [1]\n").unwrap();
    let out = dir.path().join("x");
    let (c, o) = (cfg.to_str().unwrap(), out.to_str().unwrap());
    for (args, want) in [
        (vec!["--eval-only", "--watch", "0.5"], "--watch"),
        (vec!["--watch", "5"], "--eval-only"),
        (vec!["--methods", "randst,magic"], "`magic` is not a method"),
        (vec!["--eval-threads", "0"], "--eval-threads"),
        (vec!["--eval-threads", "5000"], "[1, 256]"),
        (vec!["--seeds", "9"], "--seeds"),
    ] {
        let mut a = vec!["experiment", "--config", c, "--out", o];
        a.extend(&args);
        let (code, text) = tacl(&a);
        assert_eq!(code, 1, "{args:?}: {text}");
        assert!(text.contains(want), "{args:?}: {text}");
        assert!(!text.contains("panicked"), "{text}");
        assert!(!out.exists(), "{args:?} left {} behind", out.display());
    }
    let (code, text) = tacl(&["experiment", "--out", o]);
    assert_eq!(code, 1);
    assert!(text.contains("not an experiment folder"), "{text}");
    // `tacl demo` with a budget out of range writes nothing either.
    let (code, text) = tacl(&["demo", "--out", o, "--env-steps", "0"]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("env_steps"), "{text}");
    assert!(!out.exists(), "demo left {} behind", out.display());
}
