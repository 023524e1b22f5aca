//! Generated bad configurations: every field of a run configuration, in
//! turn, set past any sane bound, to a non-finite number, to an empty or
//! oversized list and to the wrong type. Each is either refused with an
//! error naming the field, or accepted and then trains an iteration (or
//! fails with an error) without a panic.

use std::panic::{AssertUnwindSafe, catch_unwind};

use tacl_train::{TrainConfig, TrainOptions, train};
use toml::Value;

/// A small run: 4 environments, small networks, a flat 8 m map.
const TINY: &str = r#"
seed = 3
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 4
num_threads = 1
steps_per_env = 4
max_iterations = 1
save_interval = 1
progress = false
[tasks.sampler]
num_waypoints = 3
[policy]
actor_hidden = [16]
critic_hidden = [16]
scan_encoder = [8, 4]
priv_encoder = [8, 4]
estimator_hidden = [8]
[ppo]
mini_batches = 1
learning_epochs = 1
"#;

/// Every leaf of `v` with its dotted path.
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&p, x, out);
            }
        }
        _ => out.push((prefix.to_string(), v.clone())),
    }
}

/// `root` with the leaf at `path` replaced by `x`.
fn with_leaf(root: &Value, path: &str, x: Value) -> Value {
    let mut v = root.clone();
    let mut at = &mut v;
    let keys: Vec<&str> = path.split('.').collect();
    for k in &keys[..keys.len() - 1] {
        at = at.get_mut(*k).unwrap();
    }
    at.as_table_mut()
        .unwrap()
        .insert(keys[keys.len() - 1].into(), x);
    v
}

/// The bad values tried for a leaf like `v`.
fn bad_values(v: &Value) -> Vec<Value> {
    let huge_f = [1e12, -1e12, f64::NAN, f64::INFINITY, -1.0, 0.0];
    match v {
        Value::Integer(_) => vec![
            Value::Integer(i64::MAX),
            Value::Integer(-1),
            Value::Integer(0),
            Value::Integer(1 << 40),
            Value::String("x".into()),
        ],
        Value::Float(_) => huge_f
            .iter()
            .map(|&x| Value::Float(x))
            .chain([Value::String("x".into())])
            .collect(),
        Value::Boolean(_) => vec![Value::Integer(2), Value::String("x".into())],
        Value::String(_) => vec![Value::Integer(5), Value::String("no-such-value".into())],
        Value::Array(a) => {
            let mut out = vec![Value::Array(vec![]), Value::String("x".into())];
            if let Some(first) = a.first() {
                for b in bad_values(first) {
                    let mut bigger = a.clone();
                    bigger[0] = b;
                    out.push(Value::Array(bigger));
                }
                let mut longer = a.clone();
                longer.extend(std::iter::repeat_n(first.clone(), 64));
                out.push(Value::Array(longer));
            }
            out
        }
        _ => vec![],
    }
}

#[test]
fn every_field_past_its_bounds_is_refused_by_name_or_runs_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let base: TrainConfig = toml::from_str(TINY).unwrap();
    let root = Value::try_from(&base).unwrap();
    let mut all = Vec::new();
    leaves("", &root, &mut all);
    assert!(all.len() > 150, "only {} fields", all.len());
    let (mut refused, mut ran) = (0, 0);
    let mut wrong = Vec::new();
    for (i, (path, v)) in all.iter().enumerate() {
        for (j, bad) in bad_values(v).into_iter().enumerate() {
            let shown = bad.to_string();
            let text = toml::to_string(&with_leaf(&root, path, bad)).unwrap();
            let file = dir.path().join(format!("c{i}-{j}.toml"));
            std::fs::write(&file, &text).unwrap();
            let leaf = path.rsplit('.').next().unwrap();
            match TrainConfig::load(&file) {
                Err(e) => {
                    let e = e.to_string();
                    if !e.contains(leaf) {
                        wrong.push(format!("{path} = {shown}: the error does not name it: {e}"));
                    }
                    refused += 1;
                }
                Ok(cfg) => {
                    if shown.contains("nan") || shown.contains("inf") {
                        wrong.push(format!("{path} = {shown}: a non-finite value was accepted"));
                    }
                    // Accepted: starting the run must not panic (an error
                    // is fine: some values only fail against the files).
                    let out = dir.path().join(format!("run{i}-{j}"));
                    let r = catch_unwind(AssertUnwindSafe(|| {
                        train(
                            Some(&cfg),
                            &out,
                            &TrainOptions {
                                stop_after: 1,
                                ..Default::default()
                            },
                        )
                    }));
                    match r {
                        Err(_) => wrong.push(format!("{path} = {shown}: the run panicked")),
                        Ok(Err(_)) if out.exists() => {
                            wrong.push(format!("{path} = {shown}: a failed start left its folder"))
                        }
                        _ => {}
                    }
                    ran += 1;
                }
            }
        }
    }
    eprintln!("{refused} refused, {ran} accepted and run");
    assert!(
        wrong.is_empty(),
        "{} defects:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    assert!(refused > 300, "{refused} refused");
}
