//! What the run loop shares across MPI ranks: rank 0's clock, and every
//! rank's finished episodes on rank 0 for its logs.

use tacl_dist::Comm;

use crate::metrics::EpisodeStat;

/// Rank 0's value of `v` on every rank (the stopping rules must agree).
pub fn root_value(comm: &dyn Comm, v: f64) -> f64 {
    if comm.size() == 1 {
        return v;
    }
    let mut b = [if comm.is_root() { v } else { 0.0 }];
    comm.sum_f64(&mut b);
    b[0]
}

/// Replaces this rank's finished episodes with every rank's, in rank order,
/// on rank 0 (each rank keeps its own elsewhere).
pub fn gather_episodes(comm: &dyn Comm, episodes: &mut Vec<EpisodeStat>) {
    if comm.size() == 1 {
        return;
    }
    let bytes = serde_json::to_vec(&*episodes).expect("episode statistics serialise");
    let all = comm.gather(0, &bytes);
    if comm.is_root() {
        episodes.clear();
        for b in &all {
            episodes.extend(serde_json::from_slice::<Vec<EpisodeStat>>(b).expect("sent by a rank"));
        }
    }
}
