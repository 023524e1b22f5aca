//! `tacl`: trajectory-level automatic curriculum learning for legged robots.

mod commands;
mod output;

use clap::{Parser, Subcommand};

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
    /// Transition descriptors of given trajectories as PNGs.
    Descriptors(commands::descriptors::DescriptorsArgs),
    /// Learning curves of a run (PNG) from its metrics.jsonl.
    Plot(commands::plot::PlotArgs),
    /// Export a run's actor as ONNX.
    Export(commands::export::ExportArgs),
    /// Evaluate a checkpoint with one of the paper's protocols.
    Eval(commands::eval::EvalArgs),
    /// Train several methods at equal budget, evaluate them, write a report.
    Experiment(commands::experiment::ExperimentArgs),
    /// Benchmarks that print their figures (speed of the simulator, ...).
    Bench(commands::bench::BenchArgs),
}

/// libtorch's OpenMP threads spin after every parallel region by default,
/// taking the cores from the rayon threads that simulate, describe and sample
/// between two tensor operations (measured in docs/BENCHMARKS.md). GNU OpenMP
/// reads its settings once, when the library loads, so the program starts
/// itself again with passive waiting unless the user chose a policy.
fn passive_openmp() {
    use std::os::unix::process::CommandExt;
    if std::env::var_os("OMP_WAIT_POLICY").is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else {
        return;
    };
    let err = std::process::Command::new(exe)
        .args(std::env::args_os().skip(1))
        .env("OMP_WAIT_POLICY", "PASSIVE")
        .exec();
    // Only reached when the exec failed: run as we are.
    eprintln!("warning: could not restart with OMP_WAIT_POLICY=PASSIVE: {err}");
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

fn main() -> std::process::ExitCode {
    passive_openmp();
    reuse_large_allocations();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Map(a) => commands::map::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Train(a) => commands::train::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Eval(a) => commands::eval::run(a),
        Command::Experiment(a) => commands::experiment::run(a),
        Command::Plot(a) => commands::plot::run(a),
        Command::Descriptors(a) => commands::descriptors::run(a),
        Command::Bench(a) => commands::bench::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
