//! [`Comm`] over MPI (rsmpi). Sums are reduced on rank 0 and broadcast, so
//! every rank holds the same bits (MPI does not promise that of an
//! all-reduce), which keeps the ranks' parameters identical step after step.

use mpi::collective::SystemOperation;
use mpi::datatype::{Equivalence, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use crate::Comm;

/// MPI's world communicator.
pub(crate) struct MpiComm {
    world: SimpleCommunicator,
}

/// The universe: dropping it finalises MPI, which [`finalize`] does once the
/// program is done (a rank that exits without it is reported by `mpirun` as
/// a failure).
struct Held {
    _universe: Universe,
}
// SAFETY: see `MpiComm`; the universe is only dropped, from the main thread.
unsafe impl Send for Held {}
static UNIVERSE: std::sync::Mutex<Option<Held>> = std::sync::Mutex::new(None);

/// Finalises MPI (nothing when it was never initialised).
pub(crate) fn finalize() {
    if let Ok(mut u) = UNIVERSE.lock() {
        u.take();
    }
}

// SAFETY: MPI is initialised with `Threading::Funneled` and the training loop
// makes every call from the one thread that drives it; the handles are never
// used by two threads at once.
unsafe impl Send for MpiComm {}
unsafe impl Sync for MpiComm {}

impl MpiComm {
    /// MPI's world when this process runs under an MPI launcher with more
    /// than one rank; `None` for a single process (started by hand or as
    /// one rank).
    pub(crate) fn init() -> Option<Self> {
        crate::launched_by_mpi()?;
        let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)?;
        let world = universe.world();
        if world.size() < 2 {
            return None;
        }
        *UNIVERSE.lock().ok()? = Some(Held {
            _universe: universe,
        });
        Some(Self { world })
    }
}

impl MpiComm {
    /// Reduced on rank 0, then broadcast: the same bits on every rank.
    fn sum<T: Equivalence + Copy>(&self, buf: &mut [T]) {
        let root = self.world.process_at_rank(0);
        let send = buf.to_vec();
        if self.is_root() {
            root.reduce_into_root(&send[..], buf, SystemOperation::sum());
        } else {
            root.reduce_into(&send[..], SystemOperation::sum());
        }
        root.broadcast_into(buf);
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn sum_f32(&self, buf: &mut [f32]) {
        self.sum(buf);
    }

    fn sum_f64(&self, buf: &mut [f64]) {
        self.sum(buf);
    }

    fn broadcast(&self, root: usize, buf: &mut Vec<u8>) {
        let r = self.world.process_at_rank(root as i32);
        let mut n = buf.len() as u64;
        r.broadcast_into(&mut n);
        buf.resize(n as usize, 0);
        if n > 0 {
            r.broadcast_into(&mut buf[..]);
        }
    }

    fn gather(&self, root: usize, send: &[u8]) -> Vec<Vec<u8>> {
        let r = self.world.process_at_rank(root as i32);
        let n = send.len() as i32;
        if self.rank() != root {
            r.gather_into(&n);
            r.gather_varcount_into(send);
            return Vec::new();
        }
        let mut counts = vec![0i32; self.size()];
        r.gather_into_root(&n, &mut counts[..]);
        let displs: Vec<i32> = counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        let mut all = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
        {
            let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            r.gather_varcount_into_root(send, &mut part);
        }
        counts
            .iter()
            .zip(&displs)
            .map(|(&c, &d)| all[d as usize..(d + c) as usize].to_vec())
            .collect()
    }

    fn barrier(&self) {
        self.world.barrier();
    }

    fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }
}
