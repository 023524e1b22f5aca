//! `tacl`: trajectory-level automatic curriculum learning for legged robots.

mod commands;
mod kernels;
mod openmp;
mod output;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

/// Train legged robots across unstructured terrain with a trajectory-level
/// automatic curriculum.
#[derive(Parser, Debug)]
#[command(name = "tacl", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Generate a built-in map (height map, trajectories, preview), or inspect
    /// a height map of your own.
    Map(commands::map::MapArgs),
    /// Run the main job on its embedded default and write a report.
    Demo(commands::demo::DemoArgs),
    /// Train a policy: `tacl train --config run.toml --out runs/name`.
    Train(commands::train::TrainArgs),
    /// Distil a trained teacher into a depth student (DAgger, stage 2).
    Distill(commands::distill::DistillArgs),
    /// Transition descriptors of given trajectories as PNGs.
    Descriptors(commands::descriptors::DescriptorsArgs),
    /// Learning curves of a run (PNG) from its metrics.jsonl.
    Plot(commands::plot::PlotArgs),
    /// Export a run's actor as ONNX.
    Export(commands::export::ExportArgs),
    /// Render one trial of a run's policy to an MP4 (MuJoCo's renderer, headless).
    Render(commands::render::RenderArgs),
    /// Step a configuration's environments with seeded random actions and
    /// save what they observe as NPY.
    Rollout(commands::rollout::RolloutArgs),
    /// Watch trials of a run's policy in real time in a window (MuJoCo's viewer).
    View(commands::view::ViewArgs),
    /// Evaluate a checkpoint with one of the paper's protocols.
    Eval(commands::eval::EvalArgs),
    /// Train several methods at equal budget, evaluate them, write a report.
    Experiment(commands::experiment::ExperimentArgs),
    /// Benchmarks that print their figures (speed of the simulator, ...).
    Bench(commands::bench::BenchArgs),
}

/// glibc serves allocations above 32 MiB (every minibatch activation of the
/// reference networks) with a fresh mmap and gives them back on free, so each
/// PPO minibatch pays their page faults again; from the heap, freed memory
/// is reused. The heap then stays at its peak size, which a training process
/// reaches in its first iteration anyway.
fn reuse_large_allocations() {
    // SAFETY: mallopt only changes allocator parameters; it is called before
    // any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}

/// `tacl --version`: the program's and the engines' it runs on (MuJoCo as
/// loaded, libtorch as built against).
fn version() -> String {
    format!(
        "{} (MuJoCo {}, libtorch {})",
        env!("CARGO_PKG_VERSION"),
        mujoco_rs::mujoco_version(),
        tacl_learn::LIBTORCH_VERSION
    )
}

fn main() -> std::process::ExitCode {
    openmp::choose_wait_policy();
    reuse_large_allocations();
    // Usage errors exit 1 like every other refused input (clap's own is 2);
    // help and version print and exit 0.
    let cli = match Cli::command()
        .version(version().leak() as &str)
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m))
    {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return std::process::ExitCode::from(u8::from(e.use_stderr()));
        }
    };
    let result = match &cli.command {
        Command::Map(a) => commands::map::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Train(a) => commands::train::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::View(a) => commands::view::run(a),
        Command::Rollout(a) => commands::rollout::run(a),
        Command::Distill(a) => commands::distill::run(a),
        Command::Eval(a) => commands::eval::run(a),
        Command::Experiment(a) => commands::experiment::run(a),
        Command::Plot(a) => commands::plot::run(a),
        Command::Descriptors(a) => commands::descriptors::run(a),
        Command::Bench(a) => commands::bench::run(a),
    };
    let comm = tacl_dist::world();
    match result {
        Ok(()) => {
            tacl_dist::finalize();
            std::process::ExitCode::SUCCESS
        }
        Err(e) if comm.size() > 1 => {
            // The other ranks may be waiting in a collective call: end them
            // all rather than leave the job hanging.
            eprintln!("error (rank {} of {}): {e:#}", comm.rank(), comm.size());
            if !comm.is_root() {
                // Rank 0 may be removing a failed start's folder.
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
            comm.abort(1)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
