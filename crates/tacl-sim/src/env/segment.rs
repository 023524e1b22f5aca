//! A segment's label: how the robot's attempt at `tau_i = (p_i, p_i+1)`
//! ended (the curriculum's training data; goals.rs decides it).

/// How a labelled segment ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentEnd {
    /// The goal was reached within the time limit.
    Reached,
    /// The time limit passed first.
    Timeout,
    /// The robot fell (roll, pitch or pit).
    Fall,
    /// The episode ended for another reason (episode time limit).
    EpisodeEnd,
}

/// The label of one segment `tau_i = (p_i, p_i+1)` of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentOutcome {
    /// Environment index.
    pub env: usize,
    /// Trajectory id.
    pub trajectory_id: u64,
    /// Segment index i.
    pub segment: u32,
    /// Whether p_i+1 was reached within T_i (label y_i = 0).
    pub success: bool,
    /// How it ended.
    pub end: SegmentEnd,
    /// Time spent on the segment, s.
    pub duration_s: f32,
    /// Its limit T_i = l_i / v + eps, s.
    pub limit_s: f32,
}
