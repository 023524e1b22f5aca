//! Two equal-size FIFO queues of labelled segments, one for successes and
//! one for failures: whatever the policy's success rate, the evaluator trains
//! on balanced classes.

use std::collections::VecDeque;

use tacl_descriptors::SegmentRef;

use crate::{Result, config_err};

/// The queues.
#[derive(Clone, Debug)]
pub struct BalancedQueues {
    capacity: usize,
    success: VecDeque<SegmentRef>,
    failure: VecDeque<SegmentRef>,
}

impl BalancedQueues {
    /// Queues of `capacity` segments each (at least 1).
    pub fn new(capacity: usize) -> Result<Self> {
        if capacity == 0 {
            return Err(config_err(
                "queue_size",
                "0 is outside the range [1, 10^7]".into(),
            ));
        }
        Ok(Self {
            capacity,
            success: VecDeque::with_capacity(capacity),
            failure: VecDeque::with_capacity(capacity),
        })
    }

    /// Adds one label; the oldest of its class leaves a full queue.
    pub fn push(&mut self, seg: SegmentRef, failed: bool) {
        let q = if failed {
            &mut self.failure
        } else {
            &mut self.success
        };
        if q.len() == self.capacity {
            q.pop_front();
        }
        q.push_back(seg);
    }

    /// (successes, failures) held.
    pub fn lens(&self) -> (usize, usize) {
        (self.success.len(), self.failure.len())
    }

    /// The held segments, (successes, failures), oldest first (for a
    /// checkpoint: the failure queue can hold labels older than any window of
    /// recent labels).
    pub fn contents(&self) -> (Vec<SegmentRef>, Vec<SegmentRef>) {
        (
            self.success.iter().copied().collect(),
            self.failure.iter().copied().collect(),
        )
    }

    /// A balanced training set: the newest `min(successes, failures)` of each
    /// class, with labels (true = failed).
    pub fn balanced(&self) -> Vec<(SegmentRef, bool)> {
        let n = self.success.len().min(self.failure.len());
        let s = self.success.iter().rev().take(n).map(|s| (*s, false));
        let f = self.failure.iter().rev().take(n).map(|s| (*s, true));
        s.chain(f).collect()
    }
}
