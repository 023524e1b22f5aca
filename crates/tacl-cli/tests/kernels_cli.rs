//! Which CPU kernels a run uses, end to end: a native run differs from the
//! same run on a CPU of a lower vector level (emulated here by libtorch's,
//! oneMKL's and oneDNN's own ceilings), a portable run does not; the run's
//! config.toml records the kernels; and a run beside a busy process on every
//! core computes what the quiet run does.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;

/// One test at a time: the quiet run must be quiet, and the other test's
/// runs must not share the cores with the busy processes.
static ALONE: Mutex<()> = Mutex::new(());

const TINY: &str = r#"
seed = 3
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 16
num_threads = 2
steps_per_env = 8
max_iterations = 4
save_interval = 4
keep_checkpoints = 0
progress = false
[tasks.sampler]
num_waypoints = 3
[policy]
actor_hidden = [128, 64]
critic_hidden = [128, 64]
scan_encoder = [32, 16]
priv_encoder = [32, 16]
estimator_hidden = [32]
[ppo]
mini_batches = 2
learning_epochs = 2
"#;

/// The variables a user could have set that change libtorch's kernels: the
/// tests start from none of them.
const KERNEL_VARS: [&str; 6] = [
    "ATEN_CPU_CAPABILITY",
    "MKL_CBWR",
    "MKL_ENABLE_INSTRUCTIONS",
    "ONEDNN_MAX_CPU_ISA",
    "DNNL_MAX_CPU_ISA",
    "MKL_DEBUG_CPU_TYPE",
];

fn train(cfg: &Path, out: &Path, env: &[(&str, &str)]) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tacl"));
    c.args(["train", "--config"]).arg(cfg).arg("--out").arg(out);
    for k in KERNEL_VARS {
        c.env_remove(k);
    }
    c.envs(env.iter().copied());
    let o = c.output().expect("tacl runs");
    let t = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{t}");
    t
}

/// What two runs of one configuration must share: the metrics without
/// their timings, and the final weights.
fn outcome(run: &Path) -> (Vec<serde_json::Value>, Vec<u8>) {
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("perf");
            v.as_object_mut().unwrap().remove("wall_s");
            v
        })
        .collect();
    let weights = std::fs::read(run.join("checkpoints/ckpt_00000004/policy.safetensors")).unwrap();
    (metrics, weights)
}

/// The run's recorded kernels (config.toml's `[cpu]`).
fn recorded(run: &Path) -> tacl_learn::CpuRecord {
    tacl_train::TrainConfig::load(&run.join("config.toml"))
        .unwrap()
        .cpu
}

/// An environment that makes this CPU compute as one a vector level lower
/// does: libtorch's, oneMKL's and oneDNN's ceilings.
fn lower_cpu(capability: &str) -> Option<[(&'static str, &'static str); 3]> {
    match capability {
        "AVX512" => Some([
            ("ATEN_CPU_CAPABILITY", "avx2"),
            ("MKL_ENABLE_INSTRUCTIONS", "AVX2"),
            ("ONEDNN_MAX_CPU_ISA", "AVX2"),
        ]),
        "AVX2" => Some([
            ("ATEN_CPU_CAPABILITY", "default"),
            ("MKL_ENABLE_INSTRUCTIONS", "SSE4_2"),
            ("ONEDNN_MAX_CPU_ISA", "SSE41"),
        ]),
        _ => None,
    }
}

#[test]
fn portable_kernels_repeat_a_run_on_a_lower_cpu_where_native_ones_do_not() {
    let _alone = ALONE.lock().unwrap_or_else(|e| e.into_inner());
    let root = tempfile::tempdir().unwrap();
    let native_cfg = root.path().join("native.toml");
    std::fs::write(&native_cfg, TINY).unwrap();
    let portable_cfg = root.path().join("portable.toml");
    std::fs::write(
        &portable_cfg,
        TINY.replace("[runner]\n", "[runner]\ncpu_kernels = \"portable\"\n"),
    )
    .unwrap();
    let run = |name: &str| root.path().join(name);

    train(&native_cfg, &run("native"), &[]);
    let here = recorded(&run("native"));
    assert!(!here.cpu_capability.is_empty(), "{here:?}");
    assert!(here.mkl_cbwr == "OFF", "{here:?}");

    train(&portable_cfg, &run("portable"), &[]);
    let p = recorded(&run("portable"));
    assert_eq!(
        (p.cpu_capability.as_str(), p.mkl_cbwr.as_str()),
        ("DEFAULT", "COMPATIBLE"),
        "{p:?}"
    );
    assert_eq!(p.onednn_max_cpu_isa, "SSE41");
    let Some(lower) = lower_cpu(&here.cpu_capability) else {
        eprintln!(
            "this CPU runs {} kernels: no lower level to emulate",
            here.cpu_capability
        );
        return;
    };
    train(&native_cfg, &run("native-lower"), &lower);
    assert_eq!(
        recorded(&run("native-lower")).cpu_capability,
        lower[0].1.to_uppercase()
    );
    assert!(
        outcome(&run("native")) != outcome(&run("native-lower")),
        "native kernels at {} and {} gave the same run: the emulation changed nothing",
        here.cpu_capability,
        lower[0].1
    );
    let t = train(&portable_cfg, &run("portable-lower"), &lower);
    // Each emulating variable that portable sets otherwise is replaced, and
    // the program says so.
    for (k, v) in lower {
        let pinned = tacl_learn::kernels::PORTABLE_ENV
            .iter()
            .find(|(p, _)| *p == k);
        if let Some((_, p)) = pinned.filter(|(_, p)| *p != v) {
            assert!(t.contains(&format!("sets {k}={p} (it was {v})")), "{t}");
        }
    }
    assert!(
        outcome(&run("portable")) == outcome(&run("portable-lower")),
        "portable kernels differ between {} and the emulated lower CPU",
        here.cpu_capability
    );
}

/// Busy processes, one per core, each under `timeout` so that they end
/// within minutes should the test die before it ends them.
struct Hogs(Vec<Child>);

impl Hogs {
    fn start() -> Hogs {
        let n = std::thread::available_parallelism().map_or(2, |n| n.get());
        Hogs(
            (0..n)
                .map(|_| {
                    Command::new("timeout")
                        .args(["300", "sh", "-c", "while :; do :; done"])
                        .stdout(Stdio::null())
                        .spawn()
                        .expect("a busy process starts")
                })
                .collect(),
        )
    }
}

impl Drop for Hogs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            // `timeout` passes SIGTERM on to its busy child.
            // SAFETY: a signal to a child this test started and still owns.
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
            let _ = c.wait();
        }
    }
}

#[test]
fn a_run_beside_a_busy_process_on_every_core_equals_the_quiet_run() {
    let _alone = ALONE.lock().unwrap_or_else(|e| e.into_inner());
    let root = tempfile::tempdir().unwrap();
    let cfg = root.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    train(&cfg, &root.path().join("quiet"), &[]);
    {
        let hogs = Hogs::start();
        train(&cfg, &root.path().join("busy"), &[]);
        drop(hogs);
    }
    assert!(
        outcome(&root.path().join("quiet")) == outcome(&root.path().join("busy")),
        "the run beside busy processes differs from the quiet one"
    );
}
