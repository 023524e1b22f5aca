//! Which trial of a protocol shows a policy best, found by replaying trials
//! without drawing them: on map-a-climb the highest platform the policy
//! climbs (tried from the highest platform down, one trial a platform per
//! pass), on
//! hcl-max one lane per obstacle family, on any other protocol the first
//! trial that succeeds. A replay is deterministic, so the trial found
//! succeeds again when drawn.

use std::collections::BTreeSet;

use tacl_eval::Protocol;
use tacl_eval::protocol::Trial;

use crate::error::Result;
use crate::replay::Replay;

/// Most trials replayed to find one clip's trial.
pub const MAX_TRIES: usize = 40;

/// A trial to find: its clip's name suffix, what it shows, the trials to
/// try in order.
pub struct Want {
    /// Appended to a clip's name ("-<family>" on hcl-max, else empty).
    pub suffix: String,
    caption: Box<dyn Fn(&Trial) -> String>,
    candidates: Vec<usize>,
}

/// What to look for among `trials` of `protocol` (no replay yet).
pub fn wants(protocol: Protocol, trials: &[Trial]) -> Vec<Want> {
    match protocol {
        Protocol::MapAClimb => {
            // Platforms from the highest down, one trial each per pass: the
            // first pass finds the highest platform climbed at the first
            // try, later passes give the higher ones another chance.
            let h = |k: usize| trials[k].labels.height_m.unwrap_or(0.0);
            let mut order: Vec<usize> = (0..trials.len()).collect();
            order.sort_by(|&a, &b| h(b).total_cmp(&h(a)));
            let mut groups: Vec<Vec<usize>> = Vec::new();
            for k in order {
                match groups.last_mut() {
                    Some(g) if h(g[0]) == h(k) => g.push(k),
                    _ => groups.push(vec![k]),
                }
            }
            let passes = groups.iter().map(Vec::len).max().unwrap_or(0);
            let candidates = (0..passes)
                .flat_map(|p| groups.iter().filter_map(move |g| g.get(p).copied()))
                .collect();
            vec![Want {
                suffix: String::new(),
                caption: Box::new(|t| {
                    format!(
                        "the highest platform it climbs ({:.2} m)",
                        t.labels.height_m.unwrap_or(0.0)
                    )
                }),
                candidates,
            }]
        }
        Protocol::HclMax => {
            let families: BTreeSet<&str> = trials
                .iter()
                .filter_map(|t| t.labels.family.as_deref())
                .collect();
            families
                .into_iter()
                .map(|f| {
                    // Rollouts of a lane repeat its waypoints: one try a lane.
                    let mut seen: Vec<&[[f32; 2]]> = Vec::new();
                    let candidates = (0..trials.len())
                        .filter(|&k| trials[k].labels.family.as_deref() == Some(f))
                        .filter(|&k| {
                            let w = trials[k].waypoints_m.as_slice();
                            let new = !seen.contains(&w);
                            seen.push(w);
                            new
                        })
                        .collect();
                    let name = f.to_string();
                    Want {
                        suffix: format!("-{f}"),
                        caption: Box::new(move |_| format!("a {name} lane")),
                        candidates,
                    }
                })
                .collect()
        }
        _ => vec![Want {
            suffix: String::new(),
            caption: Box::new(|_| "its first trial that succeeds".into()),
            candidates: (0..trials.len().min(MAX_TRIES)).collect(),
        }],
    }
}

/// A trial picked to show.
#[derive(Clone, Debug, PartialEq)]
pub struct Pick {
    /// Appended to a clip's name ("-<family>" on hcl-max, else empty).
    pub suffix: String,
    /// The trial, as `tacl eval` numbers them.
    pub trial: usize,
    /// What it shows, e.g. "the highest platform it climbs (0.35 m)"; says
    /// so when no trial tried succeeds (the first is picked then).
    pub caption: String,
    /// Whether its replay succeeds.
    pub succeeds: bool,
}

/// Replays at most [`MAX_TRIES`] of `want`'s candidates to find one that
/// succeeds (`None`: `want` has no candidate).
pub fn find(replay: &Replay, want: &Want) -> Result<Option<Pick>> {
    let Some(&first) = want.candidates.first() else {
        return Ok(None);
    };
    let mut found = None;
    for &k in want.candidates.iter().take(MAX_TRIES) {
        let e = replay.outcome(k)?;
        if e.goals_reached == e.num_goals {
            found = Some(k);
            break;
        }
    }
    let trial = found.unwrap_or(first);
    let caption = (want.caption)(&replay.trials()[trial]);
    Ok(Some(Pick {
        suffix: want.suffix.clone(),
        trial,
        caption: match found {
            Some(_) => caption,
            None => format!(
                "{caption}: none of the {} trials tried succeeds, the first shown",
                want.candidates.len().min(MAX_TRIES)
            ),
        },
        succeeds: found.is_some(),
    }))
}

/// Every trial of `replay` (of `protocol`) to show.
pub fn picks(replay: &Replay, protocol: Protocol) -> Result<Vec<Pick>> {
    let mut out = Vec::new();
    for w in wants(protocol, replay.trials()) {
        out.extend(find(replay, &w)?);
    }
    Ok(out)
}
