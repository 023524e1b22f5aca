//! The communicator of a data-parallel run, as rsl_rl's multi-GPU training
//! uses one: every rank holds its own environments, the learner's gradients
//! are averaged over the ranks before each optimiser step, and the
//! curriculum's labels meet on rank 0, which updates and hands the new task
//! set to every rank.
//!
//! [`Single`] is the one-process communicator (every call is the identity);
//! [`world`] returns MPI's world when the program was built with the `mpi`
//! feature and started by `mpirun` / `srun` with more than one rank.

#![warn(missing_docs)]

#[cfg(feature = "mpi")]
mod mpi_comm;

use std::sync::Arc;

/// What the ranks of a run can do together. Every call is collective: each
/// rank must make the same calls in the same order.
pub trait Comm: Send + Sync {
    /// This process's rank, 0-based.
    fn rank(&self) -> usize;
    /// The number of ranks.
    fn size(&self) -> usize;
    /// Element-wise sum over the ranks, in place (the same result on every
    /// rank, bit for bit).
    fn sum_f32(&self, buf: &mut [f32]);
    /// Element-wise sum over the ranks, in place.
    fn sum_f64(&self, buf: &mut [f64]);
    /// Rank `root`'s bytes, on every rank.
    fn broadcast(&self, root: usize, buf: &mut Vec<u8>);
    /// Every rank's bytes, in rank order, on `root` (empty elsewhere).
    fn gather(&self, root: usize, send: &[u8]) -> Vec<Vec<u8>>;
    /// Waits for every rank.
    fn barrier(&self);
    /// Ends every rank of the job with `code` (a rank that fails alone must
    /// not leave the others waiting in a collective call).
    fn abort(&self, code: i32) -> !;
    /// Rank 0 (where checkpoints, logs and curriculum updates happen).
    fn is_root(&self) -> bool {
        self.rank() == 0
    }
    /// The mean over the ranks, in place.
    fn mean_f32(&self, buf: &mut [f32]) {
        if self.size() > 1 {
            self.sum_f32(buf);
            let n = self.size() as f32;
            buf.iter_mut().for_each(|v| *v /= n);
        }
    }
    /// The mean of one value over the ranks.
    fn mean_scalar(&self, v: f64) -> f64 {
        if self.size() == 1 {
            return v;
        }
        let mut b = [v];
        self.sum_f64(&mut b);
        b[0] / self.size() as f64
    }
}

/// One process: every collective is the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Single;

impl Comm for Single {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_f32(&self, _: &mut [f32]) {}
    fn sum_f64(&self, _: &mut [f64]) {}
    fn broadcast(&self, _: usize, _: &mut Vec<u8>) {}
    fn gather(&self, _: usize, send: &[u8]) -> Vec<Vec<u8>> {
        vec![send.to_vec()]
    }
    fn barrier(&self) {}
    fn abort(&self, code: i32) -> ! {
        std::process::exit(code)
    }
}

/// The communicator of this process: MPI's world when built with the `mpi`
/// feature and started under an MPI launcher, otherwise [`Single`].
/// Initialises MPI on the first call; later calls return the same one.
pub fn world() -> Arc<dyn Comm> {
    static WORLD: std::sync::OnceLock<Arc<dyn Comm>> = std::sync::OnceLock::new();
    WORLD
        .get_or_init(|| {
            #[cfg(feature = "mpi")]
            if let Some(c) = mpi_comm::MpiComm::init() {
                return Arc::new(c);
            }
            Arc::new(Single)
        })
        .clone()
}

/// Ends MPI at the end of the program (every rank, after its last
/// collective call); nothing in one process.
pub fn finalize() {
    #[cfg(feature = "mpi")]
    mpi_comm::finalize();
}

/// The number of copies an MPI launcher started of this process (OpenMPI's
/// `mpirun`, MPICH's Hydra, Slurm's `srun`) when more than one, so that a
/// build without the `mpi` feature refuses to run as one of several copies
/// (each would train alone into the same folder).
pub fn launched_by_mpi() -> Option<usize> {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"]
        .iter()
        .filter_map(|k| std::env::var(k).ok())
        .filter_map(|v| v.parse::<usize>().ok())
        .find(|&n| n > 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_process_is_the_identity() {
        let c = Single;
        let mut b = [1.0f32, 2.0];
        c.mean_f32(&mut b);
        assert_eq!(b, [1.0, 2.0]);
        assert_eq!(c.gather(0, b"x"), vec![b"x".to_vec()]);
        assert_eq!(c.mean_scalar(3.5), 3.5);
        assert!(c.is_root());
    }
}
