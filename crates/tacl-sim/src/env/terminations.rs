//! Terminations: a fall (roll, pitch, a pit, or a diverged simulation), the
//! trajectory completed, or the episode's time limit.

use super::context::Shared;
use super::state::EnvState;

/// Why an episode ends after this step, if it does.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Termination {
    /// The simulation diverged (MuJoCo reset a NaN state).
    pub diverged: bool,
    /// The robot fell (or diverged).
    pub fell: bool,
    /// Every goal reached.
    pub completed: bool,
    /// The episode's time limit passed.
    pub timed_out: bool,
}

impl Termination {
    /// The episode ends.
    pub fn done(&self) -> bool {
        self.fell || self.completed || self.timed_out
    }

    /// It ends without a fall: PPO bootstraps the value (reference quirk 7.10).
    pub fn time_out(&self) -> bool {
        !self.fell && (self.completed || self.timed_out)
    }
}

impl EnvState {
    /// The terminations of the base at `pos`, `quat` with `roll`, `pitch`.
    pub(crate) fn terminations(
        &self,
        sh: &Shared,
        pos: [f64; 3],
        quat: [f64; 4],
        roll: f64,
        pitch: f64,
    ) -> Termination {
        let t = &sh.cfg.termination;
        // A diverged simulation (MuJoCo resets NaN states itself) counts as a fall.
        let diverged = !(pos[2].is_finite() && quat[0].is_finite());
        Termination {
            diverged,
            fell: diverged
                || roll.abs() > t.max_roll_rad
                || pitch.abs() > t.max_pitch_rad
                || pos[2] < sh.ground_m - t.fall_depth_m,
            completed: self.goal_idx >= self.task.num_goals(),
            timed_out: self.episode_step > sh.max_steps,
        }
    }
}
