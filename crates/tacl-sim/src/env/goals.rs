//! Goals and segment labels: a goal counts as reached after the robot stays
//! within the reach radius for `reach_delay_steps`; each segment
//! `tau_i = (p_i, p_i+1)` is labelled once, a success when its goal is
//! reached within `T_i = l_i / v + eps`, a failure at the first timeout,
//! fall or episode end.

use super::context::Shared;
use super::segment::{SegmentEnd, SegmentOutcome};
use super::state::EnvState;

/// Where the current goal is, from the base.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GoalState {
    /// Goal minus base position, world xy, m.
    pub rel: [f64; 2],
    /// Its length, m.
    pub dist: f64,
    /// Heading of the goal, rad.
    pub target_yaw: f64,
}

impl EnvState {
    pub(crate) fn segment_limit_s(&self, sh: &Shared, i: usize) -> f64 {
        let w = &self.task.waypoints_m;
        let l = ((w[i + 1][0] - w[i][0]) as f64).hypot((w[i + 1][1] - w[i][1]) as f64);
        l / self.vx_cmd + sh.cfg.segments.time_tolerance_s
    }

    pub(crate) fn label(&mut self, env: usize, sh: &Shared, success: bool, end: SegmentEnd) {
        if !self.labelling {
            return;
        }
        self.seg_out.push(SegmentOutcome {
            env,
            trajectory_id: self.task.id,
            segment: self.goal_idx as u32,
            success,
            end,
            duration_s: ((self.episode_step - self.seg_start_step) as f64 * sh.dt_s) as f32,
            limit_s: self.seg_limit_s as f32,
        });
        if !success {
            self.labelling = false;
        }
    }

    /// Moves to the next goal when the current one is reached, labels the
    /// segments that ended (reached, or past their limit), and returns where
    /// the current goal is from the base at `pos`.
    pub(crate) fn advance_goals(&mut self, env: usize, sh: &Shared, pos: [f64; 3]) -> GoalState {
        let prev_goal = self.goal_idx;
        if self.reach_timer > sh.cfg.goals.reach_delay_steps {
            self.goal_idx += 1;
            self.reach_timer = 0;
        }
        let num_goals = self.task.num_goals();
        if self.goal_idx > prev_goal {
            // Segment prev_goal reached.
            let elapsed = (self.episode_step - self.seg_start_step) as f64 * sh.dt_s;
            let ok = elapsed <= self.seg_limit_s;
            let idx = self.goal_idx;
            self.goal_idx = prev_goal;
            self.label(
                env,
                sh,
                ok,
                if ok {
                    SegmentEnd::Reached
                } else {
                    SegmentEnd::Timeout
                },
            );
            self.goal_idx = idx;
            if self.goal_idx < num_goals {
                self.seg_start_step = self.episode_step;
                self.seg_limit_s = self.segment_limit_s(sh, self.goal_idx);
            }
        }
        let g = self.goal(self.goal_idx.min(num_goals - 1));
        let rel = [g[0] - pos[0], g[1] - pos[1]];
        let dist = rel[0].hypot(rel[1]);
        if dist < sh.cfg.goals.reach_radius_m {
            self.reach_timer += 1;
        } else if sh.cfg.goals.reset_timer_on_leave {
            self.reach_timer = 0;
        }
        let target_yaw = rel[1].atan2(rel[0]);
        // Segment time limit.
        if self.goal_idx < num_goals && self.labelling {
            let elapsed = (self.episode_step - self.seg_start_step) as f64 * sh.dt_s;
            if elapsed > self.seg_limit_s {
                self.label(env, sh, false, SegmentEnd::Timeout);
            }
        }
        GoalState {
            rel,
            dist,
            target_yaw,
        }
    }
}
