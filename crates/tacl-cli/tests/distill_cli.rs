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
        e.contains("no-such-run") && e.contains("no such folder"),
        "{e}"
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = refused(&tacl(&[
        "distill",
        "--teacher",
        empty.to_str().unwrap(),
        "--out",
        o,
    ]));
    assert!(
        e.contains("empty") && e.contains("not a run folder (config.toml is missing)"),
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

const TEACHER: &str = r#"
seed = 3
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 6
num_threads = 1
steps_per_env = 8
max_iterations = 2
save_interval = 2
progress = false
[env.episode]
episode_length_s = 1.0
[policy]
actor_hidden = [32, 32]
critic_hidden = [32, 32]
scan_encoder = [16, 8]
priv_encoder = [16, 8]
[ppo]
mini_batches = 2
learning_epochs = 1
"#;

const STUDENT: &str = r#"
[runner]
num_envs = 4
num_threads = 1
steps_per_env = 10
max_iterations = 2
save_interval = 2
device = "cpu"
[camera]
width_px = 40
height_px = 30
crop_px = [0, 2, 2, 2]
output_px = [32, 24]
[student]
image_px = [24, 32]
backbone_hidden = 16
latent = 8
combine_hidden = 16
gru_hidden = 32
"#;

fn ok(o: &std::process::Output) -> String {
    let t = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{t}");
    t
}

#[test]
fn a_student_distils_evaluates_beside_its_teacher_renders_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    std::fs::write(p("teacher.toml"), TEACHER).unwrap();
    std::fs::write(p("student.toml"), STUDENT).unwrap();
    ok(&tacl(&[
        "train",
        "--config",
        &p("teacher.toml"),
        "--out",
        &p("teacher"),
    ]));
    let t = ok(&tacl(&[
        "distill",
        "--teacher",
        &p("teacher"),
        "--config",
        &p("student.toml"),
        "--out",
        &p("student"),
    ]));
    assert!(t.contains("iterations          2"), "{t}");
    std::fs::write(p("pc.toml"), "random_trials = 3\n").unwrap();
    let t = ok(&tacl(&[
        "eval",
        "--run",
        &p("student"),
        "--protocol",
        "random-feasible",
        "--protocol-config",
        &p("pc.toml"),
        "--envs",
        "3",
        "--threads",
        "1",
        "--with-teacher",
        "--json",
        &p("side.json"),
    ]));
    assert!(t.contains("student against teacher"), "{t}");
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("side.json")).unwrap()).unwrap();
    assert_eq!(side["student"]["success"]["trials"], 3);
    assert_eq!(side["teacher"]["success"]["trials"], 3);
    let e = refused(&tacl(&[
        "eval",
        "--run",
        &p("student"),
        "--protocol",
        "random-feasible",
        "--student-yaw",
        "guessed",
    ]));
    assert!(e.contains("guessed") && e.contains("commanded"), "{e}");
    // A student has no training policy to sample.
    let e = refused(&tacl(&[
        "eval",
        "--run",
        &p("student"),
        "--protocol",
        "random-feasible",
        "--stochastic",
    ]));
    assert!(
        e.contains("--stochastic") && e.contains("distillation"),
        "{e}"
    );
    // A distillation is no teacher, and says so.
    let e = refused(&tacl(&[
        "distill",
        "--teacher",
        &p("student"),
        "--out",
        &p("student-of-student"),
    ]));
    assert!(e.contains("a teacher must be a training run"), "{e}");
    assert!(!std::path::Path::new(&p("student-of-student")).exists());
    // --with-teacher on a training run is refused.
    let e = refused(&tacl(&[
        "eval",
        "--run",
        &p("teacher"),
        "--protocol",
        "random-feasible",
        "--with-teacher",
    ]));
    assert!(e.contains("--with-teacher"), "{e}");
    let t = ok(&tacl(&[
        "render",
        "--run",
        &p("student"),
        "--out",
        &p("v/student.mp4"),
        "--width",
        "160",
        "--height",
        "96",
    ]));
    assert!(t.contains("frames/s"), "{t}");
    let bytes = std::fs::read(p("v/student.mp4")).unwrap();
    assert_eq!(&bytes[4..8], b"ftyp", "not an MP4");
    ok(&tacl(&[
        "export",
        "--run",
        &p("student"),
        "--onnx",
        &p("x/student.onnx"),
    ]));
    assert!(std::path::Path::new(&p("x/student.onnx")).is_file());
    assert!(std::path::Path::new(&p("x/student_encoder.onnx")).is_file());
    let t = ok(&tacl(&[
        "plot",
        "--run",
        &p("student"),
        "--out",
        &p("plots"),
    ]));
    assert!(t.contains("distill-losses.png"), "{t}");
    assert!(std::path::Path::new(&p("plots/distill-episodes.png")).is_file());
}
