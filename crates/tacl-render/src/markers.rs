//! The trial's markers: its waypoints (spheres) and segments (dots),
//! coloured by how far the trial has come and how each segment ended.

use tacl_sim::SegmentEnd;

use crate::Marker;

/// How far a trial has come, for its markers: the waypoints reached, and
/// how the episode ended once it has.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Waypoints reached (the start excluded).
    pub reached: usize,
    /// The episode is over: `Some(fell)`.
    pub ended: Option<bool>,
}

const BLUE: [f32; 4] = [0.2, 0.4, 1.0, 1.0];
const GREEN: [f32; 4] = [0.1, 0.85, 0.2, 1.0];
const YELLOW: [f32; 4] = [1.0, 0.9, 0.1, 1.0];
const ORANGE: [f32; 4] = [1.0, 0.55, 0.0, 1.0];
const RED: [f32; 4] = [0.9, 0.1, 0.1, 1.0];
const WHITE: [f32; 4] = [0.95, 0.95, 0.95, 1.0];

/// Waypoint `k` (0 = the start): blue start, green reached, yellow the
/// current goal, red where a fall ended the episode, orange where it ran out
/// of time, white ahead.
fn waypoint_colour(k: usize, p: Progress) -> [f32; 4] {
    match k {
        0 => BLUE,
        k if k <= p.reached => GREEN,
        k if k == p.reached + 1 => match p.ended {
            None => YELLOW,
            Some(true) => RED,
            Some(false) => ORANGE,
        },
        _ => WHITE,
    }
}

/// The dots of segment `i`: its curriculum label once it has one (green in
/// time, orange over its time limit, red at a fall or the episode's end;
/// a late waypoint is still reached), else the colour of its end waypoint.
fn segment_colour(i: usize, ends: &[Option<SegmentEnd>], p: Progress) -> [f32; 4] {
    match ends.get(i).copied().flatten() {
        Some(SegmentEnd::Reached) => GREEN,
        Some(SegmentEnd::Timeout) => ORANGE,
        Some(SegmentEnd::Fall) | Some(SegmentEnd::EpisodeEnd) => RED,
        None => waypoint_colour(i + 1, p),
    }
}

/// The waypoints (spheres) and the segments between them (dots every
/// 0.2 m), coloured by the trial's progress and the segments' labels.
pub fn markers(
    w: &[[f32; 2]],
    ends: &[Option<SegmentEnd>],
    progress: Progress,
    map: &tacl_terrain::HeightMap,
) -> Vec<Marker> {
    let at =
        |x: f32, y: f32, lift: f64| [x as f64, y as f64, map.sample_bilinear(x, y) as f64 + lift];
    let mut out: Vec<Marker> = w
        .iter()
        .enumerate()
        .map(|(k, p)| Marker {
            pos_m: at(p[0], p[1], 0.05),
            radius_m: 0.08,
            rgba: waypoint_colour(k, progress),
        })
        .collect();
    for (i, s) in w.windows(2).enumerate() {
        let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
        let n = (len / 0.2).floor() as usize;
        let mut rgba = segment_colour(i, ends, progress);
        rgba[3] = 0.8;
        for j in 1..n {
            let t = j as f32 / n as f32;
            let (x, y) = (
                s[0][0] + t * (s[1][0] - s[0][0]),
                s[0][1] + t * (s[1][1] - s[0][1]),
            );
            out.push(Marker {
                pos_m: at(x, y, 0.03),
                radius_m: 0.025,
                rgba,
            });
        }
    }
    out.truncate(crate::frame::MAX_MARKERS);
    out
}
