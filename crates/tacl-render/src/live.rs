//! `tacl view`: trials of a run replayed in a window in real time (MuJoCo's
//! viewer through mujoco-rs, feature `viewer`), one after the other, with the
//! same terrain shading and markers as the videos. Needs a display; without
//! one the error says so and points at `tacl render`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use mujoco_rs::prelude::MjData;
use mujoco_rs::viewer::MjViewer;

use crate::error::{RenderError, Result};
use crate::frame::{MAX_MARKERS, draw_markers};
use crate::markers::{Progress, markers};
use crate::replay::Replay;

/// How a live view runs.
#[derive(Clone, Copy, Debug)]
pub struct LiveView {
    /// The first trial shown.
    pub first_trial: usize,
    /// How many trials, one after the other (the last wraps to the first).
    pub trials: usize,
    /// Playback speed, x real time, in [0.05, 10].
    pub speed: f64,
}

impl LiveView {
    /// Ranges of the settings.
    pub fn validate(&self) -> Result<()> {
        let v = self;
        if !(v.speed.is_finite() && (0.05..=10.0).contains(&v.speed)) {
            return Err(RenderError::Config {
                field: "--speed".into(),
                reason: format!("{} is outside [0.05, 10]", v.speed),
            });
        }
        if !(1..=100_000).contains(&v.trials) {
            return Err(RenderError::Config {
                field: "--trials".into(),
                reason: format!("{} is outside [1, 100000]", v.trials),
            });
        }
        Ok(())
    }
}

/// What a viewed trial came to.
#[derive(Clone, Debug)]
pub struct Viewed {
    /// The trial.
    pub trial: usize,
    /// Waypoints reached, of how many.
    pub goals: (u32, u32),
    /// It ended in a fall.
    pub fell: bool,
}

/// Whether this process can open a window: an X11 or Wayland display.
pub fn check_display() -> Result<()> {
    let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") || set("WAYLAND_DISPLAY") {
        Ok(())
    } else {
        Err(RenderError::Config {
            field: "display".into(),
            reason: "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): `tacl view` opens \
                     a window; on a machine without one, `tacl render` writes the same replay \
                     to an MP4"
                .into(),
        })
    }
}

/// Shows the trials `v` names in a window until they are done or the window
/// is closed; `each` hears of every trial as it ends.
pub fn view(replay: &Replay, v: &LiveView, mut each: impl FnMut(&Viewed)) -> Result<()> {
    v.validate()?;
    replay.trial(v.first_trial)?;
    check_display()?;
    let (model, _) = crate::shaded_model(&replay.robot()?, replay.map())?;
    let model = Arc::new(model);
    let mut viewer = MjViewer::builder()
        .window_name(format!(
            "tacl view: {} (iteration {})",
            replay.what(),
            replay.iteration()
        ))
        .max_user_geoms(MAX_MARKERS)
        .build_passive(&model)
        .map_err(|e| RenderError::Gl {
            reason: format!("the viewer's window: {e}"),
        })?;
    let mut shown = MjData::new(model.clone());
    let step_s = replay.policy_dt_s() / v.speed;
    let n = replay.trials().len();
    for i in 0..v.trials {
        let k = (v.first_trial + i) % n;
        let w = replay.trial(k)?.waypoints_m.clone();
        let mut clock = Instant::now();
        let mut drawn = clock;
        let mut closed = false;
        let e = replay.episode(k, |env, _, ends, _, _| {
            if closed || !viewer.running() {
                closed = true;
                return Ok(());
            }
            // Real time: the simulation keeps the clock; a frame is drawn
            // only when there is time for it (software GL draws a large
            // window at a few frames/s), and at least every half second.
            clock += Duration::from_secs_f64(step_s);
            let now = Instant::now();
            if now > clock && now.duration_since(drawn) < Duration::from_millis(500) {
                return Ok(());
            }
            let d = env.data(0);
            shown.qpos_mut().copy_from_slice(d.qpos());
            shown.qvel_mut().copy_from_slice(d.qvel());
            shown.forward();
            let progress = Progress {
                reached: env.goals_reached(0),
                ended: None,
            };
            let ms = markers(&w, ends, progress, replay.map());
            viewer
                .with_state_lock(|mut state| draw_markers(state.user_scene_mut(), &ms))
                .map_err(|_| RenderError::Frame("the viewer's state is poisoned".into()))??;
            viewer.sync_data(&mut shown);
            viewer
                .render()
                .map_err(|e| RenderError::Frame(e.to_string()))?;
            drawn = Instant::now();
            match clock.checked_duration_since(drawn) {
                Some(wait) => std::thread::sleep(wait),
                // Far behind (a slow frame): start the clock again from now.
                None if drawn.duration_since(clock) > Duration::from_secs(1) => clock = drawn,
                None => {}
            }
            Ok(())
        })?;
        if closed {
            break;
        }
        each(&Viewed {
            trial: k,
            goals: (e.goals_reached, e.num_goals),
            fell: e.fell,
        });
    }
    Ok(())
}
