//! How libtorch's OpenMP threads wait, chosen by how busy the machine is
//! when the program starts (docs/BENCHMARKS.md, "A shared machine").
//!
//! On free cores a short spin keeps the threads awake within an update and
//! out of the way between phases: libgomp's default (300 000, some
//! milliseconds) takes the cores from the rayon threads that simulate, and
//! passive waiting makes every operation of the PPO update wake its threads
//! through the kernel. Beside another busy process every spin is a core
//! taken from a thread of the same team that waits for one, and a 2-thread
//! run fell below the 1-thread run's speed: then the threads wait
//! passively. The wait policy changes no number a run computes.

use std::time::Duration;

/// The spin on free cores, in GNU OpenMP's units.
const SPIN_COUNT_FREE: &str = "30000";
/// Cores busy with other work from which the threads wait passively.
const BUSY_CORES: f64 = 0.5;
/// How long the machine's load is sampled.
const SAMPLE: Duration = Duration::from_millis(100);

/// The busy and the total time of all cores in `/proc/stat`'s first line
/// (`cpu user nice system idle iowait irq softirq steal ...`, in ticks):
/// idle and iowait are free, the rest (steal too) is taken, except the time
/// of niced processes unless `niced_compete` (the scheduler gives a core to
/// a process of a lower nice value almost whenever it asks).
pub fn cpu_ticks(stat: &str, niced_compete: bool) -> Option<(u64, u64)> {
    let line = stat.lines().next()?.strip_prefix("cpu ")?;
    let v: Vec<u64> = line
        .split_whitespace()
        .take(8)
        .map(str::parse)
        .collect::<Result<_, _>>()
        .ok()?;
    if v.len() < 5 {
        return None;
    }
    let total: u64 = v.iter().sum();
    let niced = if niced_compete { 0 } else { v[1] };
    Some((total - v[3] - v[4] - niced, total))
}

/// Cores kept busy by other processes over [`SAMPLE`], from `/proc/stat`
/// (this process is starting and takes almost none).
fn busy_cores() -> Option<f64> {
    // SAFETY: getpriority only reads this process's nice value.
    let nice = unsafe { libc::getpriority(libc::PRIO_PROCESS, 0) };
    let read = || cpu_ticks(&std::fs::read_to_string("/proc/stat").ok()?, nice > 0);
    let (b0, t0) = read()?;
    std::thread::sleep(SAMPLE);
    let (b1, t1) = read()?;
    let cores = std::thread::available_parallelism().ok()?.get() as f64;
    (t1 > t0).then(|| cores * (b1 - b0) as f64 / (t1 - t0) as f64)
}

/// GNU OpenMP reads its settings once, when the library loads, so the
/// program starts itself again with the spin count this machine calls for,
/// unless the user chose a wait policy or a spin count (or only asked for
/// help or the version).
pub fn choose_wait_policy() {
    use std::os::unix::process::CommandExt;
    if std::env::var_os("OMP_WAIT_POLICY").is_some() || std::env::var_os("GOMP_SPINCOUNT").is_some()
    {
        return;
    }
    let args: Vec<_> = std::env::args_os().skip(1).collect();
    if args.is_empty()
        || args
            .iter()
            .any(|a| ["-h", "--help", "-V", "--version", "help"].contains(&&*a.to_string_lossy()))
    {
        return;
    }
    let Ok(exe) = std::env::current_exe() else {
        return;
    };
    let spin = match busy_cores() {
        Some(b) if b >= BUSY_CORES => {
            eprintln!(
                "note: {b:.1} cores busy with other work: libtorch's threads wait passively \
                 (GOMP_SPINCOUNT=0; set it to choose)"
            );
            "0"
        }
        _ => SPIN_COUNT_FREE,
    };
    let err = std::process::Command::new(exe)
        .args(args)
        .env("GOMP_SPINCOUNT", spin)
        .exec();
    // Only reached when the exec failed: run as we are.
    eprintln!("warning: could not restart with GOMP_SPINCOUNT={spin}: {err}");
}

#[cfg(test)]
mod tests {
    use super::cpu_ticks;

    #[test]
    fn proc_stat_counts_idle_iowait_and_niced_time_as_free() {
        let stat = "cpu  10 2 3 100 5 1 1 4 0 0\ncpu0 5 1 1 50 2 0 0 2 0 0\n";
        assert_eq!(cpu_ticks(stat, true), Some((21, 126)));
        // Niced time is free to a process that is not niced itself.
        assert_eq!(cpu_ticks(stat, false), Some((19, 126)));
        assert_eq!(cpu_ticks("intr 1 2 3\n", true), None);
        assert_eq!(cpu_ticks("cpu  1 2 x 4 5\n", true), None);
        assert_eq!(cpu_ticks("cpu  1 2 3\n", true), None);
    }
}
