//! `tacl bench sim` end to end: the JSON it writes (no timing is asserted) and
//! its refusals.

use std::process::Command;

fn tacl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tacl"))
        .args(args)
        .output()
        .expect("tacl runs")
}

#[test]
fn bench_sim_writes_every_figure() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("sim.json");
    let o = tacl(&[
        "bench",
        "sim",
        "--envs",
        "2",
        "--threads",
        "1",
        "--seconds",
        "0.2",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["envs"], 2);
    assert_eq!(v["threads"], 1);
    for key in [
        "policy_steps_per_s",
        "physics_steps_per_s",
        "raw_physics_steps_per_s",
        "ratio",
    ] {
        assert!(
            v[key].as_f64().is_some_and(|x| x > 0.0),
            "{key}: {}",
            v[key]
        );
    }
    let (p, r) = (
        v["physics_steps_per_s"].as_f64().unwrap(),
        v["policy_steps_per_s"].as_f64().unwrap(),
    );
    assert!((p / r - 4.0).abs() < 1e-9, "decimation 4");
}

#[test]
fn bench_sim_refuses_a_bad_robot_or_config() {
    let dir = tempfile::tempdir().unwrap();
    let robot = dir.path().join("broken.xml");
    std::fs::write(
        &robot,
        "<mujoco><worldbody><geom type=\"box\"/></worldbody></mujoco>",
    )
    .unwrap();
    let o = tacl(&[
        "bench",
        "sim",
        "--envs",
        "1",
        "--seconds",
        "0.1",
        "--robot",
        robot.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("broken.xml"), "{e}");
    let cfg = dir.path().join("env.toml");
    std::fs::write(&cfg, "[control]\nkp = -3.0\n").unwrap();
    let o = tacl(&[
        "bench",
        "sim",
        "--envs",
        "1",
        "--seconds",
        "0.1",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("control.kp") && e.contains("(0, 500]"), "{e}");
    std::fs::write(&cfg, "[control]\nkpp = 3.0\n").unwrap();
    let o = tacl(&[
        "bench",
        "sim",
        "--envs",
        "1",
        "--seconds",
        "0.1",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("env.toml") && e.contains("kpp"),
        "{e}"
    );
}

#[test]
fn bench_ppo_names_a_missing_python() {
    let o = tacl(&[
        "bench",
        "ppo",
        "--envs",
        "4",
        "--steps",
        "2",
        "--threads",
        "1",
        "--python",
        "/nonexistent/python",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("/nonexistent/python"), "{e}");
}
