//! How a protocol's trials are summarised: success and waypoint completion
//! per group (platform, height bin, family, level, direction), and how the
//! labelled segments ended.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use tacl_sim::{SegmentEnd, SegmentOutcome};

use crate::protocol::{Protocol, ProtocolConfig, Trial};
use crate::rollout::TrialOutcome;
use crate::wilson::Rate;

/// A rate in one group of trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupRate {
    /// The group's key (platform id, height bin, family, direction, ...).
    pub key: String,
    /// Platform or bin height, m, where the group has one.
    pub height_m: Option<f32>,
    /// Approach direction, degrees, where the group has one.
    pub direction_deg: Option<f32>,
    /// Difficulty level (hcl-levels), where the group has one.
    #[serde(default)]
    pub level: Option<usize>,
    /// Success in the group.
    pub success: Rate,
    /// Mean fraction of waypoints reached.
    pub mean_completion: f64,
}

/// Segments crossing a height range under this count as flat ground in
/// [`EvalReport::flat_segment_ends`] (the first bin of the report's tables), m.
pub const FLAT_CROSSING_M: f32 = 0.05;

/// How labelled segments ended (the environment's labels: reached in time, or
/// a failure by segment timeout, fall, or the episode's end).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SegmentEnds {
    /// Reached within the segment's time limit (label success).
    pub reached: u64,
    /// Not reached within l / v + eps.
    pub timeout: u64,
    /// The robot fell on the segment.
    pub fall: u64,
    /// The episode ended (its time limit) before the segment's did.
    pub episode_end: u64,
}

impl SegmentEnds {
    /// Counts `segments`, keeping those `keep` accepts.
    pub fn count<'a>(
        segments: impl IntoIterator<Item = &'a SegmentOutcome>,
        mut keep: impl FnMut(&SegmentOutcome) -> bool,
    ) -> Self {
        let mut c = Self::default();
        for s in segments.into_iter().filter(|s| keep(s)) {
            *match s.end {
                SegmentEnd::Reached => &mut c.reached,
                SegmentEnd::Timeout => &mut c.timeout,
                SegmentEnd::Fall => &mut c.fall,
                SegmentEnd::EpisodeEnd => &mut c.episode_end,
            } += 1;
        }
        c
    }

    /// Every counted segment.
    pub fn total(&self) -> u64 {
        self.reached + self.timeout + self.fall + self.episode_end
    }
}

fn group_rate(
    key: String,
    height_m: Option<f32>,
    direction_deg: Option<f32>,
    o: &[&TrialOutcome],
) -> GroupRate {
    GroupRate {
        key,
        height_m,
        direction_deg,
        level: None,
        success: Rate::of(o.iter().map(|x| x.success)),
        mean_completion: mean_completion(o.iter().copied()),
    }
}

/// Mean fraction of waypoints reached.
pub(crate) fn mean_completion<'a>(o: impl ExactSizeIterator<Item = &'a TrialOutcome>) -> f64 {
    let n = o.len().max(1) as f64;
    o.map(|x| tacl_sim::waypoint_completion(x.goals_reached, x.num_goals))
        .sum::<f64>()
        / n
}

/// Groups outcomes by `key` (sorted by key order of first appearance).
fn grouped<'o, K: Ord + Clone>(
    trials: &[Trial],
    outcomes: &'o [TrialOutcome],
    key: impl Fn(&Trial) -> Option<K>,
) -> BTreeMap<K, (Trial, Vec<&'o TrialOutcome>)> {
    let mut g: BTreeMap<K, (Trial, Vec<&'o TrialOutcome>)> = BTreeMap::new();
    for (t, o) in trials.iter().zip(outcomes) {
        if let Some(k) = key(t) {
            g.entry(k)
                .or_insert_with(|| (t.clone(), Vec::new()))
                .1
                .push(o);
        }
    }
    g
}

/// Summarises outcomes per the protocol's groups.
pub fn summarise(
    protocol: Protocol,
    trials: &[Trial],
    outcomes: &[TrialOutcome],
    pc: &ProtocolConfig,
) -> (Vec<GroupRate>, Vec<GroupRate>) {
    let mm = |h: f32| (h * 1000.0).round() as i64;
    let (groups, by_height) = match protocol {
        Protocol::MapAClimb => {
            let g = grouped(trials, outcomes, |t| t.labels.platform)
                .into_iter()
                .map(|(k, (t, o))| group_rate(format!("platform {k}"), t.labels.height_m, None, &o))
                .collect();
            let bin = pc.height_bin_m;
            let h = grouped(trials, outcomes, |t| {
                t.labels.height_m.map(|h| (h / bin).floor() as i64)
            })
            .into_iter()
            .map(|(b, (_, o))| {
                let (lo, hi) = (b as f32 * bin, (b + 1) as f32 * bin);
                group_rate(
                    format!("{lo:.2}-{hi:.2} m"),
                    Some(0.5 * (lo + hi)),
                    None,
                    &o,
                )
            })
            .collect();
            (g, h)
        }
        Protocol::HclMax => {
            let g = grouped(trials, outcomes, |t| t.labels.family.clone())
                .into_iter()
                .map(|(k, (_, o))| group_rate(k, None, None, &o))
                .collect();
            (g, Vec::new())
        }
        Protocol::HclLevels => {
            let with_level = |l: usize, key: String, o: &[&TrialOutcome]| GroupRate {
                level: Some(l),
                ..group_rate(key, None, None, o)
            };
            let g = grouped(trials, outcomes, |t| {
                Some((t.labels.family.clone()?, t.labels.level?))
            })
            .into_iter()
            .map(|((f, l), (_, o))| with_level(l, format!("{f} level {l}"), &o))
            .collect();
            let by_level = grouped(trials, outcomes, |t| t.labels.level)
                .into_iter()
                .map(|(l, (_, o))| with_level(l, format!("level {l}"), &o))
                .collect();
            (g, by_level)
        }
        Protocol::Approach => {
            let g = grouped(trials, outcomes, |t| {
                Some((
                    mm(t.labels.height_m.unwrap_or(0.0)),
                    mm(t.labels.direction_deg.unwrap_or(0.0)),
                ))
            })
            .into_iter()
            .map(|((h, d), (_, o))| {
                group_rate(
                    format!(
                        "{:.2} m from {:.0} deg",
                        h as f32 / 1000.0,
                        d as f32 / 1000.0
                    ),
                    Some(h as f32 / 1000.0),
                    Some(d as f32 / 1000.0),
                    &o,
                )
            })
            .collect();
            let h = grouped(trials, outcomes, |t| t.labels.height_m.map(mm))
                .into_iter()
                .map(|(h, (_, o))| {
                    group_rate(
                        format!("{:.2} m", h as f32 / 1000.0),
                        Some(h as f32 / 1000.0),
                        None,
                        &o,
                    )
                })
                .collect();
            (g, h)
        }
        Protocol::RandomFeasible => (Vec::new(), Vec::new()),
    };
    (groups, by_height)
}
