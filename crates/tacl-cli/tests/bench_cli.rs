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
    assert_eq!(v["speedup"][0], 1.0);
    let v = &v["results"][0];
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
fn bench_sim_refuses_a_thread_count_out_of_range() {
    let o = tacl(&["bench", "sim", "--envs", "1", "--threads", "1,0"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--threads 0") && e.contains("[1, 256]"), "{e}");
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

/// A tiny flat-ground run: 4 environments, 4 steps, the default networks.
fn tiny_run_config(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("run.toml");
    std::fs::write(
        &p,
        "seed = 3\n[map]\npreset = \"flat\"\nflat_size_m = [6.0, 6.0]\n\
         [runner]\nnum_envs = 4\nsteps_per_env = 4\nnum_threads = 1\nmax_iterations = 100000\n\
         [policy]\nactor_hidden = [32, 32]\ncritic_hidden = [32, 32]\n",
    )
    .unwrap();
    p
}

#[test]
fn bench_train_writes_every_figure_per_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny_run_config(dir.path());
    let json = dir.path().join("train.json");
    let scratch = dir.path().join("scratch");
    std::fs::create_dir(&scratch).unwrap();
    let o = tacl(&[
        "bench",
        "train",
        "--config",
        cfg.to_str().unwrap(),
        "--iterations",
        "3",
        "--warmup",
        "1",
        "--repeats",
        "2",
        "--threads",
        "1,2",
        "--sim-seconds",
        "0.1",
        "--scratch",
        scratch.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    assert_eq!(v["speedup"][0], 1.0);
    for (r, threads) in results.iter().zip([1, 2]) {
        assert_eq!(r["threads"], threads);
        assert_eq!(r["envs"], 4);
        assert_eq!(r["steps_per_iteration"], 16);
        assert_eq!(r["iterations"], 3);
        assert_eq!(r["method"], "randst");
        assert_eq!(r["env_steps_per_s_runs"].as_array().unwrap().len(), 2);
        for key in [
            "env_steps_per_s",
            "sim_limit_policy_steps_per_s",
            "ratio_to_sim_limit",
        ] {
            assert!(
                r[key].as_f64().is_some_and(|x| x > 0.0),
                "{key}: {}",
                r[key]
            );
        }
        let p = &r["seconds_per_iteration"];
        let total = p["total_s"].as_f64().unwrap();
        let parts: f64 = ["rollout_s", "update_s", "curriculum_s", "other_s"]
            .iter()
            .map(|k| p[*k].as_f64().unwrap())
            .sum();
        assert!(p["rollout_s"].as_f64().unwrap() > 0.0 && p["update_s"].as_f64().unwrap() > 0.0);
        assert!(parts >= total * (1.0 - 1e-9), "{parts} < {total}");
        // RandST makes no curriculum update.
        assert_eq!(r["curriculum_updates"].as_array().unwrap().len(), 0);
    }
    // The repeats' run folders are gone, and nothing else was written.
    assert_eq!(std::fs::read_dir(&scratch).unwrap().count(), 0);
}

#[test]
fn bench_train_refuses_bad_arguments_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny_run_config(dir.path());
    for (flag, value, want) in [
        ("--iterations", "0", "--iterations"),
        ("--repeats", "0", "--repeats"),
        ("--threads", "0", "--threads"),
        ("--sim-seconds", "0", "--sim-seconds"),
        ("--method", "sideways", "sideways"),
        (
            "--scratch",
            "/nonexistent-scratch/x",
            "/nonexistent-scratch/x",
        ),
    ] {
        let mut args = vec!["bench", "train", "--config", cfg.to_str().unwrap()];
        if flag != "--iterations" {
            args.extend(["--iterations", "1"]);
        }
        args.extend([flag, value]);
        let o = tacl(&args);
        assert_eq!(o.status.code(), Some(1), "{flag} {value}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(want), "{flag} {value}: {e}");
    }
}

#[test]
fn bench_train_takes_an_experiment_and_a_method_it_does_not_train() {
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("experiment.toml");
    std::fs::write(
        &exp,
        "methods = [\"tacl\"]\nseeds = [5]\nenv_steps = 1000\nprotocols = [\"random-feasible\"]\n\
         [train.map]\npreset = \"flat\"\nflat_size_m = [6.0, 6.0]\n\
         [train.runner]\nnum_envs = 3\nsteps_per_env = 4\nnum_threads = 1\n\
         [train.policy]\nactor_hidden = [16]\ncritic_hidden = [16]\n",
    )
    .unwrap();
    let json = dir.path().join("train.json");
    let o = tacl(&[
        "bench",
        "train",
        "--experiment",
        exp.to_str().unwrap(),
        "--method",
        "randst",
        "--iterations",
        "2",
        "--warmup",
        "0",
        "--repeats",
        "1",
        "--sim-seconds",
        "0.1",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let r = &v["results"][0];
    assert_eq!(r["method"], "randst");
    assert_eq!(r["envs"], 3);
    assert_eq!(r["steps_per_iteration"], 12);
    assert_eq!(r["warmup_iterations"], 0);
}
