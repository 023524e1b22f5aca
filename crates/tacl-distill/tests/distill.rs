//! The distillation end to end on a tiny teacher: a resumed run equals the
//! uninterrupted one, the student starts as its teacher and evaluates on the
//! teacher's protocols, and bad starts are refused with nothing left behind.

use std::path::Path;

use tacl_distill::{DistillOptions, distill};
use tacl_eval::{EvalOptions, Protocol, ProtocolConfig};
use tacl_student::DistillConfig;
use tacl_student::eval::{evaluate, load_student};
use tacl_train::{TrainConfig, TrainOptions, train};

/// libtorch's settings are global to the process: runs take turns.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn teacher_config() -> TrainConfig {
    toml::from_str(
        r#"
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
        [tasks.sampler]
        num_waypoints = 3
        [policy]
        actor_hidden = [32, 32]
        critic_hidden = [32, 32]
        scan_encoder = [16, 8]
        priv_encoder = [16, 8]
        [ppo]
        mini_batches = 2
        learning_epochs = 1
        dagger_update_freq = 1
        "#,
    )
    .unwrap()
}

/// A small camera and encoder, so that the test runs in seconds.
fn distill_config(teacher: &Path) -> DistillConfig {
    let mut c: DistillConfig = toml::from_str(
        r#"
        seed = 5
        [runner]
        num_envs = 4
        num_threads = 1
        steps_per_env = 15
        max_iterations = 4
        save_interval = 2
        keep_checkpoints = 0
        progress = false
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
        "#,
    )
    .unwrap();
    c.teacher.run = Some(teacher.to_path_buf());
    c
}

fn make_teacher(dir: &Path) {
    train(Some(&teacher_config()), dir, &TrainOptions::default()).unwrap();
}

/// The logged lines without their timings.
fn logs(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("wall_s");
            o.remove("perf");
            v
        })
        .collect()
}

fn weights(dir: &Path, it: u64) -> Vec<u8> {
    std::fs::read(dir.join(format!("checkpoints/ckpt_{it:08}/student.safetensors"))).unwrap()
}

#[test]
fn a_resumed_distillation_equals_the_uninterrupted_one_and_evaluates() {
    let _g = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let teacher = tmp.path().join("teacher");
    make_teacher(&teacher);
    let cfg = distill_config(&teacher);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let whole = distill(Some(&cfg), &a, &DistillOptions::default()).unwrap();
    assert_eq!(whole.run.iterations, 4);
    assert_eq!(whole.run.env_steps, 4 * 4 * 15);
    // distill.toml names its teacher relative to its own folder, and reads
    // it back as the same folder.
    let saved = std::fs::read_to_string(a.join("distill.toml")).unwrap();
    assert!(saved.contains("run = \"../teacher\""), "{saved}");
    let back = DistillConfig::load(&a.join("distill.toml")).unwrap();
    assert_eq!(
        back.teacher.run.unwrap().canonicalize().unwrap(),
        teacher.canonicalize().unwrap()
    );
    assert!(whole.action_loss.is_finite() && whole.action_loss > 0.0);
    let part = DistillOptions {
        stop_after: 3,
        ..Default::default()
    };
    distill(Some(&cfg), &b, &part).unwrap();
    // A resume continues from the resume point at 2 and recomputes 3.
    let resume = DistillOptions {
        resume: true,
        ..Default::default()
    };
    assert_eq!(weights(&a, 2), weights(&b, 2), "before the stop");
    distill(None, &b, &resume).unwrap();
    assert_eq!(logs(&a), logs(&b));
    assert_eq!(weights(&a, 4), weights(&b, 4));
    assert_eq!(logs(&a), logs(&b));
    assert_eq!(logs(&a).len(), 4);
    // A resume's new stopping rule is kept, and the teacher stays named
    // relative to the folder.
    let mut more = DistillConfig::load(&b.join("distill.toml")).unwrap();
    more.runner.max_wall_s = 3600.0;
    distill(Some(&more), &b, &resume).unwrap();
    let saved = std::fs::read_to_string(b.join("distill.toml")).unwrap();
    assert!(
        saved.contains("max_wall_s = 3600.0") && saved.contains("run = \"../teacher\""),
        "{saved}"
    );
    // The student moved away from the teacher's actor: it was trained.
    assert_ne!(weights(&a, 2), weights(&a, 4));

    // Evaluation on the teacher's protocol, named as the distillation.
    let opts = EvalOptions {
        protocol: ProtocolConfig {
            random_trials: 6,
            ..Default::default()
        },
        num_envs: 6,
        num_threads: 1,
        seed: 2,
        progress: false,
        action_delay_steps: None,
        stochastic: false,
    };
    let r = evaluate(&a, None, Protocol::RandomFeasible, &opts, None).unwrap();
    assert_eq!(r.success.trials, 6);
    assert_eq!(r.iteration, 4);
    assert_eq!(r.env_steps, 240);
    assert_eq!(r.run, a.display().to_string());
    assert!(r.evaluator_accuracy.is_none());
    assert!((0.0..=1.0).contains(&r.mean_completion));
    // The same seed gives the same evaluation.
    let again = evaluate(&a, None, Protocol::RandomFeasible, &opts, None).unwrap();
    assert_eq!(r.mean_completion, again.mean_completion);
    // The actor on the true yaw errors (a waypoint follower's heading).
    let c = evaluate(
        &a,
        None,
        Protocol::RandomFeasible,
        &opts,
        Some(tacl_student::config::YawSource::Commanded),
    )
    .unwrap();
    assert_eq!(c.success.trials, 6);
    // The run's copy of the teacher is a run folder of its own.
    let t = tacl_eval::evaluate(&a.join("teacher"), None, Protocol::RandomFeasible, &opts).unwrap();
    assert_eq!(t.success.trials, 6);
    // The export writes the actor and the encoder beside it.
    let onnx = tmp.path().join("export/student.onnx");
    let ex = tacl_student::export::export_onnx(&a, None, &onnx).unwrap();
    assert_eq!(ex.state.iteration, 4);
    let enc = tacl_student::export::encoder_path(&onnx);
    assert!(enc.ends_with("student_encoder.onnx"));
    for f in [&onnx, &enc] {
        assert!(
            std::fs::metadata(f).unwrap().len() > 1000,
            "{}",
            f.display()
        );
    }
    // An earlier checkpoint loads by number; a missing one is named.
    assert_eq!(load_student(&a, Some(2)).unwrap().state.iteration, 2);
    let e = load_student(&a, Some(3)).err().unwrap().to_string();
    assert!(e.contains("after 3 iterations"), "{e}");
}

#[test]
fn the_student_starts_with_its_teachers_actor() {
    let _g = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let teacher = tmp.path().join("teacher");
    make_teacher(&teacher);
    let t = tacl_train::export::load_run(&teacher, None).unwrap();
    let cfg = distill_config(&teacher);
    let s = tacl_student::student::Student::new(
        &t.ppo,
        &t.config.policy,
        cfg.student.clone(),
        tacl_learn::tch::Device::Cpu,
    )
    .unwrap();
    let (tv, sv) = (t.ppo.vs.variables(), s.vs.variables());
    let mut actor = 0;
    for (name, v) in &tv {
        if name.starts_with("actor.") {
            assert!(v.equal(&sv[name]), "{name}");
            actor += 1;
        }
    }
    assert!(actor > 4);
    assert!(sv.keys().any(|k| k.starts_with("encoder.gru")));
    // A latent of another size than the teacher's scan latent is refused.
    let mut bad = cfg.student.clone();
    bad.latent = 9;
    let e = tacl_student::student::Student::new(
        &t.ppo,
        &t.config.policy,
        bad,
        tacl_learn::tch::Device::Cpu,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("student.latent") && e.contains('8'), "{e}");
}

#[test]
fn bad_starts_are_refused_and_leave_nothing() {
    let _g = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let teacher = tmp.path().join("teacher");
    // No teacher run there yet: refused, nothing written.
    let out = tmp.path().join("d");
    let e = distill(
        Some(&distill_config(&teacher)),
        &out,
        &DistillOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("teacher") && e.contains("no such folder"), "{e}");
    assert!(!out.exists());
    make_teacher(&teacher);
    // The student's image must be the camera's output.
    let mut c = distill_config(&teacher);
    c.student.image_px = [24, 30];
    let e = c.validate().unwrap_err().to_string();
    assert!(
        e.contains("student.image_px") && e.contains("output_px"),
        "{e}"
    );
    let mut c = distill_config(&teacher);
    c.learn.learning_rate = 0.0;
    assert!(
        c.validate()
            .unwrap_err()
            .to_string()
            .contains("learn.learning_rate")
    );
    let mut c = distill_config(&teacher);
    c.runner.kind.action_delay_steps = Some(3);
    assert!(
        c.validate()
            .unwrap_err()
            .to_string()
            .contains("runner.action_delay_steps")
    );
    // A latent mismatch found after the folder was made removes it again.
    let mut c = distill_config(&teacher);
    c.student.latent = 9;
    assert!(distill(Some(&c), &out, &DistillOptions::default()).is_err());
    assert!(!out.exists(), "a failed start left {}", out.display());
    // A run in the folder is not overwritten; a resume with other settings is refused.
    let mut c = distill_config(&teacher);
    c.runner.max_iterations = 2;
    distill(Some(&c), &out, &DistillOptions::default()).unwrap();
    let e = distill(Some(&c), &out, &DistillOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("--resume"), "{e}");
    c.learn.learning_rate = 0.5;
    let resume = DistillOptions {
        resume: true,
        ..Default::default()
    };
    let e = distill(Some(&c), &out, &resume).unwrap_err().to_string();
    assert!(e.contains("differs"), "{e}");
    // An unknown field in a file is named with the file.
    let p = tmp.path().join("bad.toml");
    std::fs::write(&p, "[runner]\nnum_env = 4\n").unwrap();
    let e = DistillConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("num_env"), "{e}");
    // So is a field of training's [runner] that a distillation lacks.
    std::fs::write(&p, "[runner]\ninit_policy = \"x.safetensors\"\n").unwrap();
    let e = DistillConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("runner.init_policy"), "{e}");
    // A distillation's own [runner] field of the wrong type is named too.
    std::fs::write(&p, "[runner]\nflush_denormals = 3\n").unwrap();
    let e = DistillConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("runner.flush_denormals"), "{e}");
}

#[test]
fn defaults_are_the_documented_ones() {
    let d = DistillConfig::default();
    assert_eq!(d.seed, 1);
    assert_eq!(d.runner.steps_per_env, 120);
    // The shared [runner] fields with the distillation's own defaults.
    let r = &d.runner;
    let sizes = (
        r.num_envs,
        r.max_iterations,
        r.keep_checkpoints,
        r.episode_window,
    );
    assert_eq!(sizes, (64, 500, 3, 200));
    let t = tacl_train::TrainConfig::default().runner;
    let sizes = (
        t.num_envs,
        t.steps_per_env,
        t.max_iterations,
        t.keep_checkpoints,
    );
    assert_eq!((sizes, t.episode_window), ((256, 24, 1500, 5), 100));
    assert_eq!(d.learn.learning_rate, 1e-3);
    assert!(d.tasks.frozen && d.tasks.source.is_none() && d.learn.wrap_yaw);
    // An empty file is the defaults.
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("empty.toml");
    std::fs::write(&p, "").unwrap();
    assert_eq!(DistillConfig::load(&p).unwrap(), d);
    // The shipped profile differs from the defaults only where it says so.
    let shipped = DistillConfig::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/distill-cpu.toml"
    )))
    .unwrap();
    assert_eq!(shipped.runner.num_envs, 64);
    assert_eq!(shipped.student, d.student);
    assert_eq!(shipped.camera, d.camera);
}

#[test]
fn an_hcl_teachers_levels_carry_over_to_fewer_environments() {
    let _g = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let teacher = tmp.path().join("teacher");
    let mut t = teacher_config();
    t.map = toml::from_str(
        r#"
        preset = "map-hcl"
        [map_hcl]
        levels = 2
        instances = 1
        border_m = 1.0
        "#,
    )
    .unwrap();
    t.tasks.source = tacl_train::Method::Hcl;
    train(Some(&t), &teacher, &TrainOptions::default()).unwrap();
    let levels = |dir: &Path| -> Vec<u32> {
        let p = dir.join("tasks/hcl_levels.json");
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let ckpt = teacher.join("checkpoints/ckpt_00000002");
    assert_eq!(levels(&ckpt).len(), 6);
    // Levels of the teacher's six environments, distinct enough to tell a
    // spread from a copy or a reset.
    let taught = vec![1u32, 0, 0, 1, 1, 0];
    std::fs::write(
        ckpt.join("tasks/hcl_levels.json"),
        serde_json::to_string(&taught).unwrap(),
    )
    .unwrap();
    let mut c = distill_config(&teacher);
    c.runner.max_iterations = 2;
    let out = tmp.path().join("d");
    distill(Some(&c), &out, &DistillOptions::default()).unwrap();
    // Frozen: the four environments keep the levels spread from the six.
    let spread: Vec<u32> = (0..4).map(|i| taught[i * 6 / 4]).collect();
    assert_eq!(levels(&out.join("checkpoints/ckpt_00000002")), spread);
    assert!(!out.join(".teacher-levels").exists());
}
