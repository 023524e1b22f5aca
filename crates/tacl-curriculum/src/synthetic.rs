//! A known-answer capability model: a stand-in for the policy with a known
//! failure probability per segment, only to check the curriculum against the
//! truth (`tacl bench curriculum`). It is not a policy and cannot train one.
//!
//! Difficulty of a segment: the largest height change over `window_m` along
//! its centre line, climbs counted fully and drops at `drop_weight`, plus
//! `turn_weight_m_per_rad` times the absolute turn from the previous segment.
//! Failure probability: `sigmoid(sharpness_per_m * (difficulty - capability_m))`.

use tacl_descriptors::{SegmentRef, relative_yaw_rad};
use tacl_terrain::HeightMap;

/// The model.
#[derive(Clone, Debug, PartialEq)]
pub struct CapabilityModel {
    /// Difficulty the robot handles half the time, m.
    pub capability_m: f32,
    /// Steepness of the logistic, 1/m.
    pub sharpness_per_m: f32,
    /// Window of a height change, m.
    pub window_m: f32,
    /// Weight of drops relative to climbs.
    pub drop_weight: f32,
    /// Difficulty per radian of turn, m.
    pub turn_weight_m_per_rad: f32,
}

impl Default for CapabilityModel {
    fn default() -> Self {
        Self {
            capability_m: 0.25,
            sharpness_per_m: 80.0,
            window_m: 0.2,
            drop_weight: 0.6,
            turn_weight_m_per_rad: 0.03,
        }
    }
}

impl CapabilityModel {
    /// Difficulty of a segment, m.
    pub fn difficulty_m(&self, map: &HeightMap, s: &SegmentRef) -> f32 {
        let (a, b) = (s.start, s.end);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let step = map.cell_m();
        let n = (len / step).ceil().max(1.0) as usize;
        let w = ((self.window_m / step).round() as usize).max(1);
        let prof: Vec<f32> = (0..=n)
            .map(|k| {
                let t = k as f32 / n as f32;
                map.sample_bilinear(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
            })
            .collect();
        let mut worst = 0.0f32;
        for k in 0..prof.len().saturating_sub(w) {
            let d = prof[k + w] - prof[k];
            worst = worst.max(d).max(-d * self.drop_weight);
        }
        let turn = s
            .prev
            .map(|p| relative_yaw_rad(p, s.start, s.end).abs())
            .unwrap_or(0.0);
        worst + self.turn_weight_m_per_rad * turn
    }

    /// Failure probability of a segment.
    pub fn failure_probability(&self, map: &HeightMap, s: &SegmentRef) -> f32 {
        let x = self.sharpness_per_m * (self.difficulty_m(map, s) - self.capability_m);
        1.0 / (1.0 + (-x).exp())
    }
}
