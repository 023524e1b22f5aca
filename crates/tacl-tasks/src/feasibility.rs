//! The hard energy `E_hard(T)`: large penalties for infeasible trajectories
//! (paper section "Task generation"; tacl-method.md "Hard energy"). It is 0
//! exactly when a trajectory is feasible.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use tacl_terrain::{HeightMap, Mask};

use crate::{Result, TaskError, Trajectory};

/// Segment limits and penalties. Every default is a choice the paper leaves
/// open; the comments say why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeasibilityConfig {
    /// Shortest allowed segment, m: shorter than the goal radius (0.2 m) plus a
    /// body length would be reached without moving. Range (0, 20].
    pub min_segment_m: f32,
    /// Longest allowed segment, m: the descriptor patch covers it, and four
    /// segments fit a 20 s episode at 0.4 m/s. Range [min_segment_m, 50].
    pub max_segment_m: f32,
    /// Keep-out band along the map border for waypoints, m (on top of the
    /// traversability rule's own border margin). Range [0, 50].
    pub border_margin_m: f32,
    /// Penalty for a waypoint off the map or inside the border margin.
    pub off_map_penalty: f64,
    /// Penalty per segment outside the length limits, plus `length_penalty_per_m`
    /// per metre outside.
    pub length_penalty: f64,
    /// Additional penalty per metre outside the length limits.
    pub length_penalty_per_m: f64,
    /// Penalty for a waypoint on a non-traversable cell (pit, cliff edge).
    pub non_traversable_penalty: f64,
}

impl Default for FeasibilityConfig {
    fn default() -> Self {
        Self {
            min_segment_m: 0.8,
            max_segment_m: 2.0,
            border_margin_m: 0.5,
            off_map_penalty: 100.0,
            length_penalty: 10.0,
            length_penalty_per_m: 10.0,
            non_traversable_penalty: 50.0,
        }
    }
}

impl FeasibilityConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(TaskError::Config {
                field: field.into(),
                reason,
            })
        };
        if !(self.min_segment_m > 0.0 && self.min_segment_m <= 20.0) {
            return bad(
                "min_segment_m",
                format!("{} is outside the range (0, 20]", self.min_segment_m),
            );
        }
        if !(self.max_segment_m >= self.min_segment_m && self.max_segment_m <= 50.0) {
            return bad(
                "max_segment_m",
                format!(
                    "{} is outside the range [min_segment_m = {}, 50]",
                    self.max_segment_m, self.min_segment_m
                ),
            );
        }
        if !(0.0..=50.0).contains(&self.border_margin_m) {
            return bad(
                "border_margin_m",
                format!("{} is outside the range [0, 50]", self.border_margin_m),
            );
        }
        for (f, v) in [
            ("off_map_penalty", self.off_map_penalty),
            ("length_penalty", self.length_penalty),
            ("length_penalty_per_m", self.length_penalty_per_m),
            ("non_traversable_penalty", self.non_traversable_penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(f, format!("{v} must be a finite, non-negative penalty"));
            }
        }
        Ok(())
    }
}

/// Evaluates `E_hard` on one map.
#[derive(Clone, Debug)]
pub struct HardEnergy {
    map: Arc<HeightMap>,
    traversable: Arc<Mask>,
    cfg: FeasibilityConfig,
}

impl HardEnergy {
    /// `E_hard` for trajectories on `map` with its traversable mask (shared,
    /// so samplers and curricula can own their rule).
    pub fn new(
        map: impl Into<Arc<HeightMap>>,
        traversable: impl Into<Arc<Mask>>,
        cfg: FeasibilityConfig,
    ) -> Result<Self> {
        let (map, traversable) = (map.into(), traversable.into());
        cfg.validate()?;
        Ok(Self {
            map,
            traversable,
            cfg,
        })
    }

    /// The map.
    pub fn map(&self) -> &HeightMap {
        &self.map
    }

    /// The traversable mask.
    pub fn traversable(&self) -> &Mask {
        &self.traversable
    }

    /// The configuration in force.
    pub fn config(&self) -> &FeasibilityConfig {
        &self.cfg
    }

    /// Penalty of one waypoint (off the map, border band, non-traversable).
    pub fn waypoint(&self, p: [f32; 2]) -> f64 {
        let [ox, oy] = self.map.origin_m();
        let [ex, ey] = self.map.extent_m();
        let b = self.cfg.border_margin_m;
        if !(p[0].is_finite() && p[1].is_finite())
            || p[0] < ox + b
            || p[1] < oy + b
            || p[0] > ox + ex - b
            || p[1] > oy + ey - b
        {
            return self.cfg.off_map_penalty;
        }
        if self.traversable.at_world(&self.map, p[0], p[1]) {
            0.0
        } else {
            self.cfg.non_traversable_penalty
        }
    }

    /// Penalty of a segment of length `len_m`.
    pub fn segment(&self, len_m: f32) -> f64 {
        let (lo, hi) = (self.cfg.min_segment_m, self.cfg.max_segment_m);
        let out = if len_m < lo {
            lo - len_m
        } else if len_m > hi {
            len_m - hi
        } else {
            return 0.0;
        };
        self.cfg.length_penalty + self.cfg.length_penalty_per_m * out as f64
    }

    /// `E_hard(T)`: the sum over waypoints and segments.
    pub fn energy(&self, t: &Trajectory) -> f64 {
        let w: f64 = t.waypoints_m.iter().map(|&p| self.waypoint(p)).sum();
        let s: f64 = (0..t.num_segments())
            .map(|i| self.segment(t.segment_length_m(i)))
            .sum();
        w + s
    }

    /// Whether `E_hard(T) = 0`.
    pub fn is_feasible(&self, t: &Trajectory) -> bool {
        t.waypoints_m.len() >= 2 && self.energy(t) == 0.0
    }
}
