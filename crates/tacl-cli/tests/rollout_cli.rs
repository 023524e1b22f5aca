//! `tacl rollout`: the arrays it writes, their shapes, that the same
//! configuration and action seed give the same files, and its refusals.

use std::process::Command;

fn tacl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs")
}

const CONFIG: &str = "seed = 2\n[map]\npreset = \"flat\"\nflat_size_m = [8.0, 8.0]\n\
                      [runner]\nnum_envs = 3\nnum_threads = 1\n[tasks]\nsource = \"randst\"\n";

fn shape(path: &std::path::Path) -> Vec<u64> {
    let bytes = std::fs::read(path).unwrap();
    npyz::NpyFile::new(&bytes[..]).unwrap().shape().to_vec()
}

#[test]
fn rollout_writes_every_array_and_repeats_itself() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let run = |out: &str| {
        let out = dir.path().join(out);
        let o = tacl(&[
            "rollout",
            "--config",
            cfg.to_str().unwrap(),
            "--steps",
            "7",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(shape(&a.join("actions.npy")), [7, 3, 12]);
    assert_eq!(shape(&a.join("observations.npy"))[..2], [8, 3]);
    assert_eq!(shape(&a.join("rewards.npy")), [7, 3]);
    assert_eq!(shape(&a.join("dones.npy")), [7, 3]);
    for f in [
        "actions.npy",
        "observations.npy",
        "rewards.npy",
        "dones.npy",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn rollout_refuses_bad_steps_and_a_bad_config() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let cfg = dir.path().join("run.toml");
    std::fs::write(&cfg, "[runner]\nnum_envs = 0\n").unwrap();
    let o = tacl(&[
        "rollout",
        "--config",
        cfg.to_str().unwrap(),
        "--steps",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--steps 0"));
    let o = tacl(&[
        "rollout",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("run.toml") && e.contains("runner.num_envs"),
        "{e}"
    );
    assert!(!out.exists(), "a failed start leaves nothing behind");
}
