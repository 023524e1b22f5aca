//! A tiny experiment end to end (seconds): every method trains, every
//! protocol evaluates, the report names every figure and every figure file
//! exists; running again redoes nothing.

use std::path::Path;

use tacl_experiment::ExperimentConfig;

mod common;
use common::{TINY_MAP_A, train_table};

/// libtorch's seed and thread count are process-wide: two experiments
/// training at once in one test process would disturb each other's draws.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn figures_of(report: &str) -> Vec<String> {
    report
        .split("](figures/")
        .skip(1)
        .map(|s| s.split(')').next().unwrap().to_string())
        .collect()
}

#[test]
fn tiny_map_a_experiment_writes_a_complete_report() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"
title = "tiny"
methods = ["tacl", "randst", "tacl-nocvae"]
seeds = [1]
env_steps = 4608
eval_every_iterations = 3
protocols = ["map-a-climb", "random-feasible"]
final_protocols = ["approach"]
eval_envs = 16
[protocol]
climb_trials_per_platform = 2
approach_heights_m = [0.1, 0.3]
approach_directions = 4
approach_trials = 1
random_trials = 8
{}"#,
        train_table(TINY_MAP_A)
    );
    let cfg = ExperimentConfig::parse(&text, dir.path()).unwrap();
    let out = dir.path().join("exp");
    let s = tacl_experiment::run(&cfg, &out, false).unwrap();
    assert_eq!(s.methods.len(), 3);
    for m in s.methods.values() {
        assert!(m.trials > 0 && (0.0..=1.0).contains(&m.success));
        assert!(m.ci_low <= m.success && m.success <= m.ci_high);
        assert_eq!(m.env_steps, 4608);
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let figs = figures_of(&report);
    for want in [
        "learning-map-a-climb.png",
        "learning-random-feasible.png",
        "by-height-map-a-climb-tacl.png",
        "by-height-map-a-climb-randst.png",
        "by-height-approach-tacl-nocvae.png",
        "directions-randst.png",
        "curriculum-height.png",
        "curriculum-difficulty.png",
        "curriculum-bins-tacl-seed1.png",
        "evaluator-accuracy.png",
        "sampler-energy.png",
    ] {
        assert!(
            figs.iter().any(|f| f == want),
            "{want} not in the report: {figs:?}"
        );
    }
    assert!(
        figs.iter().any(|f| f.starts_with("sampled-tacl-seed1-")),
        "no sampled task set of the TACL run: {figs:?}"
    );
    // The start set (before any update) is saved and drawn, and its row says so.
    assert!(
        out.join("runs/tacl-seed1/curriculum/update_0000.json")
            .is_file()
    );
    assert!(
        figs.iter()
            .any(|f| f == "sampled-tacl-seed1-iteration000000.png"),
        "no start set: {figs:?}"
    );
    assert!(report.contains("| tacl-seed1, 0 (start) |"), "{report}");
    for f in figs.iter().filter(|f| f.ends_with(".png")) {
        let p = out.join("figures").join(f);
        let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(img.width() > 100 && img.height() > 100);
    }
    // A clip per method, linked from the report, with its still.
    assert!(report.contains("## Videos"), "{report}");
    let clips: Vec<String> = std::fs::read_dir(out.join("figures/videos"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    for m in ["tacl-seed1", "tacl-nocvae-seed1"] {
        assert!(
            clips
                .iter()
                .any(|c| c.starts_with(m) && c.ends_with(".mp4"))
                && clips
                    .iter()
                    .any(|c| c.starts_with(m) && c.ends_with(".png")),
            "no clip of {m}: {clips:?}"
        );
    }
    // map-a-climb's clip looks for the highest platform climbed, and says
    // which trial it shows and how it ended.
    assert!(
        report.contains("the highest platform it climbs ("),
        "{report}"
    );
    assert!(
        out.join("figures/videos/tacl-seed1-00000006.json")
            .is_file()
    );
    assert!(report.contains("| tacl-nocvae |"), "{report}");
    // The task set by crossed height, per update: shares that add up to 100 %.
    let row = report
        .lines()
        .find(|l| l.starts_with("| tacl-seed1, "))
        .unwrap_or_else(|| panic!("no per-update bin row: {report}"));
    let total: f64 = row
        .split('|')
        .filter_map(|c| c.trim().strip_suffix(" %"))
        .map(|v| v.parse::<f64>().unwrap())
        .sum();
    assert!((total - 100.0).abs() <= 3.5, "{row}");
    // Every update of every TACL run in the CSV beside the report, the start
    // set first, one line per record.
    let csv = std::fs::read_to_string(out.join("curriculum-updates.csv")).unwrap();
    assert!(report.contains("](curriculum-updates.csv)"), "{report}");
    for run in ["tacl-seed1", "tacl-nocvae-seed1"] {
        let lines: Vec<&str> = csv
            .lines()
            .filter(|l| l.starts_with(&format!("{run},")))
            .collect();
        let records = std::fs::read_dir(out.join(format!("runs/{run}/curriculum")))
            .unwrap()
            .count();
        assert_eq!(lines.len(), records, "{csv}");
        assert!(
            lines[0].starts_with(&format!("{run},0,0,start,true,")),
            "{csv}"
        );
    }
    // How the labelled segments ended: every label counted once, the flat
    // ones a part of them, and the table in the report.
    for run in ["tacl-seed1", "randst-seed1"] {
        let e: tacl_eval::eval::EvalReport = serde_json::from_slice(
            &std::fs::read(out.join(format!("evals/{run}/random-feasible-00000006.json"))).unwrap(),
        )
        .unwrap();
        let (all, flat) = (e.segment_ends, e.flat_segment_ends);
        assert_eq!(all.total() as usize, e.labelled_segments);
        assert!(all.total() > 0 && flat.total() <= all.total());
        assert!(
            flat.reached <= all.reached
                && flat.timeout <= all.timeout
                && flat.fall <= all.fall
                && flat.episode_end <= all.episode_end
        );
        // Nothing is labelled after a failure: at most one per trial.
        assert!(all.timeout + all.fall + all.episode_end <= e.success.trials);
        assert!(
            report.contains(&format!("| {run} (flat) | {} |", flat.total())),
            "{report}"
        );
    }
    // The curriculum's tables: labels / tasks by height.
    assert!(
        report.contains("| tacl-seed1 labels, iteration 6 |"),
        "{report}"
    );
    assert!(
        report.contains("| tacl-seed1 tasks, iteration 6 |"),
        "{report}"
    );
    assert!(out.join("summary.json").is_file());
    // Checkpoints at 0 (the starting policy), 3 and 6 iterations, each
    // evaluated with every protocol; the final protocol on the last one only.
    let evals = out.join("evals/tacl-seed1");
    assert_eq!(std::fs::read_dir(&evals).unwrap().count(), 7);
    let start: tacl_eval::EvalReport =
        serde_json::from_slice(&std::fs::read(evals.join("map-a-climb-00000000.json")).unwrap())
            .unwrap();
    assert_eq!((start.iteration, start.env_steps), (0, 0));
    assert!(evals.join("approach-00000006.json").is_file());
    assert!(!evals.join("approach-00000003.json").exists());
    assert!(report.contains("| tacl | approach |"), "{report}");
    // summary.json: every protocol by method, and the ablation's figures
    // (an evaluator for the curriculum runs only), read back with its type.
    let back: tacl_experiment::Summary =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let protocols: Vec<&String> = back.by_protocol.keys().collect();
    assert_eq!(protocols, ["approach", "map-a-climb", "random-feasible"]);
    for by_method in back.by_protocol.values() {
        assert_eq!(by_method.len(), 3);
        for m in by_method.values() {
            assert_eq!(m.iterations, [6]);
            assert!(m.ci_low <= m.success && m.success <= m.ci_high);
        }
    }
    assert_eq!(
        back.by_protocol["map-a-climb"]["tacl"].success,
        back.methods["tacl"].success
    );
    assert_eq!(back.ablation.len(), 3);
    assert!(back.ablation["randst"].evaluator_accuracy.is_none());
    assert!(back.ablation["randst"].sampler_energy.is_none());
    for m in ["tacl", "tacl-nocvae"] {
        let a = &back.ablation[m];
        assert!(
            a.evaluator_accuracy
                .is_some_and(|x| (0.0..=1.0).contains(&x)),
            "{a:?}"
        );
        assert!(
            a.in_loop_accuracy.is_some_and(|x| (0.0..=1.0).contains(&x)),
            "{a:?}"
        );
        assert!(a.sampler_energy.is_some_and(f64::is_finite), "{a:?}");
        assert_eq!(a.success, back.by_protocol["random-feasible"][m].success);
    }
    // The ablation table in the paper's order, with the paper's figures.
    let rows: Vec<&str> = report
        .lines()
        .skip_while(|l| !l.starts_with("| method | evaluator accuracy |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(rows.len(), 3, "{report}");
    assert!(
        rows[0].starts_with("| randst | - |") && rows[0].ends_with("| 35.2 % |"),
        "{rows:?}"
    );
    assert!(
        rows[1].starts_with("| tacl-nocvae |") && rows[1].contains("| 67.3 % | 0.013 | 47.4 % |"),
        "{rows:?}"
    );
    assert!(
        rows[2].starts_with("| tacl |") && rows[2].contains("| 92.5 % |"),
        "{rows:?}"
    );
    assert!(
        report.contains("- success, tacl above randst: "),
        "{report}"
    );

    // Running again redoes nothing: the evaluation files keep their bytes and times.
    let stamp = |p: &Path| std::fs::metadata(p).unwrap().modified().unwrap();
    let f = evals.join("map-a-climb-00000006.json");
    let (before, bytes) = (stamp(&f), std::fs::read(&f).unwrap());
    // A clip of an older checkpoint is removed when the report is rewritten;
    // the current one is kept, not rendered again.
    let clip = out.join("figures/videos/tacl-seed1-00000006.mp4");
    let clip_stamp = stamp(&clip);
    let old = out.join("figures/videos/tacl-seed1-00000003.mp4");
    std::fs::write(&old, b"old").unwrap();
    let other = out.join("figures/videos/tacl-seed1-notes.txt");
    std::fs::write(&other, b"mine").unwrap();
    tacl_experiment::run(&cfg, &out, false).unwrap();
    assert_eq!(stamp(&f), before);
    assert_eq!(std::fs::read(&f).unwrap(), bytes);
    assert!(!old.exists(), "the older clip is still there");
    assert!(other.exists(), "a file that is not a clip was removed");
    assert_eq!(stamp(&clip), clip_stamp);
}

#[test]
fn tiny_map_hcl_experiment_reports_families() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"
methods = ["hcl"]
seeds = [1]
env_steps = 1536
eval_every_iterations = 2
protocols = ["hcl-max", "hcl-levels"]
headline = "hcl-max"
eval_envs = 16
obstacle_crossing_m = 0.15
[[variants]]
name = "hcl-tol3"
method = "hcl"
about = "a looser time limit"
[variants.train.env.segments]
time_tolerance_s = 3.0
[protocol]
hcl_rollouts = 2
hcl_level_rollouts = 1
{}"#,
        train_table(
            r#"[train.map]
preset = "map-hcl"
[train.map.map_hcl]
levels = 2
instances = 1
border_m = 1.0"#
        )
    );
    let cfg = ExperimentConfig::parse(&text, dir.path()).unwrap();
    let out = dir.path().join("exp");
    // The run was killed before its first checkpoint: its folder holds only
    // its configuration, and the experiment starts it over.
    let run = &cfg.runs().unwrap()[0];
    let run_dir = out.join("runs").join(&run.name);
    tacl_train::core::folder::prepare(Some(&run.config), &run_dir, false).unwrap();
    let s = tacl_experiment::run(&cfg, &out, false).unwrap();
    assert!(
        run_dir
            .join("checkpoints/ckpt_00000002/state.json")
            .is_file()
    );
    assert_eq!(s.methods["hcl"].trials, 4 * 2);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        figures_of(&report).iter().any(|f| f == "families-hcl.png"),
        "{report}"
    );
    assert!(out.join("figures/families-hcl.png").is_file());
    // hcl-max's clips: one lane per family.
    let lanes = report
        .lines()
        .filter(|l| l.starts_with("- hcl-seed1 at iteration 2, a ") && l.contains(" lane"))
        .count();
    assert_eq!(lanes, 4, "{report}");
    // hcl-levels: both levels of the four families, the per-run figure and
    // the methods' comparison with its table.
    let figs = figures_of(&report);
    for f in ["levels-hcl.png", "levels.png", "levels-completion.png"] {
        assert!(figs.iter().any(|x| x == f), "{f} missing: {report}");
        assert!(out.join("figures").join(f).is_file(), "{f}");
    }
    assert!(
        report.contains("| level | hcl success, completion | hcl-tol3 success, completion |"),
        "{report}"
    );
    // The variant: its own run with its setting over the experiment's, one
    // more arm of the report and the summary.
    let v = tacl_train::TrainConfig::load(&out.join("runs/hcl-tol3-seed1/config.toml")).unwrap();
    assert_eq!(v.env.segments.time_tolerance_s, 3.0);
    assert_eq!(run.config.env.segments.time_tolerance_s, 1.0);
    assert_eq!(v.tasks.source, tacl_train::Method::Hcl);
    assert!(
        report.contains(
            "- **hcl-tol3** (hcl), a looser time limit: `[env.segments]; time_tolerance_s = 3.0`"
        ),
        "{report}"
    );
    assert!(report.contains("| hcl-tol3 | hcl-levels |"), "{report}");
    let glance = report
        .lines()
        .skip_while(|l| !l.starts_with("## Arms side by side"))
        .find(|l| l.starts_with("| hcl-tol3 | ") && l.contains("(n=8) |"))
        .unwrap_or_else(|| panic!("no arms table: {report}"));
    assert!(report.contains("## Arms side by side"), "{report}");
    assert!(report.contains("crossing at least 0.15 m"), "{report}");
    assert!(glance.ends_with(" % | - | - | - |"), "{glance}");
    assert_eq!(s.by_protocol["hcl-levels"]["hcl-tol3"].trials, 4 * 2);
    let e: tacl_eval::eval::EvalReport = serde_json::from_slice(
        &std::fs::read(out.join("evals/hcl-seed1/hcl-levels-00000002.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(e.success.trials, 4 * 2);
    assert_eq!(e.groups.len(), 4 * 2);
    assert_eq!(
        e.by_height.iter().map(|g| g.level).collect::<Vec<_>>(),
        [Some(0), Some(1)]
    );
}

#[test]
fn bad_experiment_files_name_the_field() {
    let d = Path::new(".");
    let e = ExperimentConfig::parse("methods = [\"tacl\", \"curriculum\"]", d).unwrap_err();
    assert!(
        e.to_string().contains("methods") && e.to_string().contains("randst"),
        "{e}"
    );
    let e = ExperimentConfig::parse("protocols = [\"hcl-min\"]", d).unwrap_err();
    assert!(e.to_string().contains("hcl-min"), "{e}");
    let e = ExperimentConfig::parse("final_protocols = [\"approach-x\"]", d).unwrap_err();
    assert!(
        e.to_string().contains("final_protocols") && e.to_string().contains("approach-x"),
        "{e}"
    );
    for (variant, field, says) in [
        (
            "name = \"Tol 3\"\nmethod = \"tacl\"",
            "variants[0].name",
            "lower-case",
        ),
        (
            "name = \"randst\"\nmethod = \"tacl\"",
            "variants[0].name",
            "taken",
        ),
        (
            "name = \"a\"\nmethod = \"file\"",
            "variants[0].method",
            "unknown method",
        ),
    ] {
        let e = ExperimentConfig::parse(&format!("[[variants]]\n{variant}"), d).unwrap_err();
        let e = e.to_string();
        assert!(e.contains(field) && e.contains(says), "{e}");
    }
    // A repeated seed or method would train one run and pool its trials twice.
    let e = ExperimentConfig::parse("seeds = [1, 2, 1]", d)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("seeds") && e.contains("seed 1 is listed twice"),
        "{e}"
    );
    let e = ExperimentConfig::parse("methods = [\"randst\", \"randst\"]", d)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("methods") && e.contains("`randst` is listed twice"),
        "{e}"
    );
    let twice = "[[variants]]\nname = \"a\"\nmethod = \"tacl\"\n".repeat(2);
    let e = ExperimentConfig::parse(&twice, d).unwrap_err().to_string();
    assert!(e.contains("variants[1].name") && e.contains("taken"), "{e}");
    let e = ExperimentConfig::parse(
        "[[variants]]\nname = \"a\"\nmethod = \"tacl\"\n[variants.train.runner]\nnum_envs = 0",
        d,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("a-seed1") && e.contains("num_envs"), "{e}");
    let e = ExperimentConfig::parse(
        "eval_every_iterations = 500\ncheckpoint_every_iterations = 300",
        d,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("checkpoint_every_iterations") && e.contains("does not divide"),
        "{e}"
    );
    let e = ExperimentConfig::parse("checkpoint_every_iterations = 0", d).unwrap_err();
    assert!(e.to_string().contains("[1, 10^6]"), "{e}");
    let e = ExperimentConfig::parse("obstacle_crossing_m = 0.0", d).unwrap_err();
    assert!(
        e.to_string().contains("obstacle_crossing_m") && e.to_string().contains("(0, 2] m"),
        "{e}"
    );
    let e = ExperimentConfig::parse("env_steps = 0", d).unwrap_err();
    assert!(e.to_string().contains("env_steps"), "{e}");
    let e = ExperimentConfig::parse("headline = \"approach\"", d).unwrap_err();
    assert!(e.to_string().contains("headline"), "{e}");
    let e = ExperimentConfig::parse("[train.runner]\nnum_envs = 0", d).unwrap_err();
    assert!(e.to_string().contains("num_envs"), "{e}");
    let e = ExperimentConfig::parse("[clips]\nwidth_px = 33", d).unwrap_err();
    assert!(
        e.to_string().contains("clips.width_px") && e.to_string().contains("even"),
        "{e}"
    );
    let e = ExperimentConfig::parse("[clips]\nfps = 0.5", d).unwrap_err();
    assert!(e.to_string().contains("clips.fps"), "{e}");
    let e = ExperimentConfig::parse("colour = 1", d).unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
}
