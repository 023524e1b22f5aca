//! Trajectory files: JSON `{"trajectories": [{"id": 0, "waypoints_m": [[x, y], ...]}, ...]}`.
//! An item may carry `spawn_m` (prepended as `p0`) and `level`, so the
//! `trajectories.json` that `tacl map --preset map-hcl` writes loads as is.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{Result, TaskError, Trajectory};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileItem {
    #[serde(default)]
    id: Option<u64>,
    #[serde(default)]
    spawn_m: Option<[f32; 2]>,
    waypoints_m: Vec<[f32; 2]>,
    #[serde(default)]
    level: Option<u32>,
    // What map-hcl's `trajectories.json` also says of a lane: read past, so
    // that the file loads as is; any other field is an error.
    #[serde(default, rename = "family")]
    _family: serde::de::IgnoredAny,
    #[serde(default, rename = "instance")]
    _instance: serde::de::IgnoredAny,
    #[serde(default, rename = "column")]
    _column: serde::de::IgnoredAny,
    #[serde(default, rename = "goal_shift_m")]
    _goal_shift_m: serde::de::IgnoredAny,
    #[serde(default, rename = "sub_terrain_origin_m")]
    _sub_terrain_origin_m: serde::de::IgnoredAny,
    #[serde(default, rename = "obstacles")]
    _obstacles: serde::de::IgnoredAny,
}

/// The file: `trajectories`, and what map-hcl's file says of the map
/// (`preset`, `seed`, `config`, `sub_terrain_size_m`), read past.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    trajectories: Vec<FileItem>,
    #[serde(default, rename = "preset")]
    _preset: serde::de::IgnoredAny,
    #[serde(default, rename = "seed")]
    _seed: serde::de::IgnoredAny,
    #[serde(default, rename = "config")]
    _config: serde::de::IgnoredAny,
    #[serde(default, rename = "sub_terrain_size_m")]
    _sub_terrain_size_m: serde::de::IgnoredAny,
}

/// Shortest segment a trajectory file may hold, m: a zero-length segment
/// would count as reached without a step.
pub const MIN_SEGMENT_M: f32 = 0.01;

#[derive(Serialize)]
struct FileOut<'a> {
    trajectories: &'a [Trajectory],
}

/// Reads and checks a trajectory file: every trajectory needs at least 2
/// finite waypoints (a map-hcl `spawn_m` counts as the first).
pub fn load(path: &Path) -> Result<Vec<Trajectory>> {
    let err = |reason: String| TaskError::File {
        path: path.to_path_buf(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let file: File =
        serde_json::from_str(&text).map_err(|e| err(format!("invalid trajectory file: {e}")))?;
    if file.trajectories.is_empty() {
        return Err(err("no trajectories".into()));
    }
    file.trajectories
        .into_iter()
        .enumerate()
        .map(|(k, item)| {
            let mut w = Vec::with_capacity(item.waypoints_m.len() + 1);
            w.extend(item.spawn_m);
            w.extend(item.waypoints_m);
            if w.len() < 2 {
                return Err(err(format!(
                    "trajectory {k}: {} waypoints, at least 2 are needed",
                    w.len()
                )));
            }
            if let Some(i) = w
                .iter()
                .position(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(err(format!("trajectory {k}: waypoint {i} is not finite")));
            }
            if let Some(i) = w
                .windows(2)
                .position(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]) < MIN_SEGMENT_M)
            {
                return Err(err(format!(
                    "trajectory {k}: segment {i} (waypoints {i} and {}) is shorter than \
                     {MIN_SEGMENT_M} m",
                    i + 1
                )));
            }
            Ok(Trajectory {
                id: item.id.unwrap_or(k as u64),
                waypoints_m: w,
                level: item.level,
            })
        })
        .collect()
}

/// The first two trajectories (by position) that share an id, for commands
/// that name files by id.
pub fn duplicate_id(trajectories: &[Trajectory]) -> Option<(usize, usize, u64)> {
    let mut seen = std::collections::BTreeMap::new();
    trajectories
        .iter()
        .enumerate()
        .find_map(|(k, t)| seen.insert(t.id, k).map(|first| (first, k, t.id)))
}

/// Writes trajectories in the same format (atomically).
pub fn save(path: &Path, trajectories: &[Trajectory]) -> Result<()> {
    let text =
        serde_json::to_string_pretty(&FileOut { trajectories }).expect("trajectories serialise");
    tacl_terrain::io::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(
        |e| TaskError::File {
            path: path.to_path_buf(),
            reason: e.to_string(),
        },
    )
}
