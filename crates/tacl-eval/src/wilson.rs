//! Success rates with Wilson score intervals.

use serde::{Deserialize, Serialize};

/// A success rate over `trials` with its 95 % Wilson score interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// Successful trials.
    pub successes: u64,
    /// Trials.
    pub trials: u64,
    /// `successes / trials` (0 without trials).
    pub rate: f64,
    /// Lower end of the 95 % interval.
    pub ci_low: f64,
    /// Upper end of the 95 % interval.
    pub ci_high: f64,
}

/// z of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_963_984_540_054;

impl Rate {
    /// The rate of `successes` out of `trials` (`successes <= trials`).
    pub fn new(successes: u64, trials: u64) -> Self {
        assert!(
            successes <= trials,
            "{successes} successes of {trials} trials"
        );
        let (lo, hi) = wilson(successes, trials, Z_95);
        Self {
            successes,
            trials,
            rate: if trials == 0 {
                0.0
            } else {
                successes as f64 / trials as f64
            },
            ci_low: lo,
            ci_high: hi,
        }
    }

    /// The rate of the trues in `outcomes`.
    pub fn of(outcomes: impl IntoIterator<Item = bool>) -> Self {
        let (mut s, mut n) = (0, 0);
        for o in outcomes {
            s += u64::from(o);
            n += 1;
        }
        Self::new(s, n)
    }

    /// Whether the two intervals are disjoint.
    pub fn separated_from(&self, other: &Rate) -> bool {
        self.ci_low > other.ci_high || other.ci_low > self.ci_high
    }
}

/// Wilson score interval of `k` successes in `n` trials at normal quantile
/// `z`; `(0, 1)` when `n = 0`. The ends at `k = 0` and `k = n` are exactly 0
/// and 1: the formula gives them only up to rounding (2.8e-17 at 0 of 3).
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    let low = if k == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let high = if k == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (low, high)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ends_at_none_and_all_successes_are_exact() {
        for n in [1, 3, 7, 160, 640, 100_000] {
            let none = Rate::new(0, n);
            assert_eq!(none.ci_low, 0.0, "0 of {n}");
            assert!(none.ci_high > 0.0 && none.ci_high < 1.0);
            let all = Rate::new(n, n);
            assert_eq!(all.ci_high, 1.0, "{n} of {n}");
            assert!(all.ci_low > 0.0 && all.ci_low < 1.0);
            // Mirror images of each other.
            assert!((none.ci_high - (1.0 - all.ci_low)).abs() < 1e-15);
        }
        // 0 of 3: [0, 56.1 %].
        let r = Rate::new(0, 3);
        assert!((r.ci_high - 0.5615).abs() < 1e-4, "{}", r.ci_high);
    }
}
