//! One policy step of one environment, as named parts: the action and PD
//! control, contacts, goals and labels, commands and pushes, terminations,
//! rewards, and the episode's end.

use super::contacts::Contacts;
use super::context::Shared;
use super::goals::GoalState;
use super::segment::SegmentEnd;
use super::state::EnvState;
use super::terminations::Termination;
use crate::math::{quat_to_mat, rpy, world_to_body};
use crate::rewards::{self, NUM_TERMS};
use crate::robot::NUM_JOINTS;

/// Summary of a finished episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeInfo {
    /// Environment index.
    pub env: usize,
    /// Trajectory id.
    pub trajectory_id: u64,
    /// Policy steps.
    pub steps: u32,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Goals reached.
    pub goals_reached: u32,
    /// Goals of the trajectory.
    pub num_goals: u32,
    /// Every goal reached.
    pub success: bool,
    /// Ended by a fall.
    pub fell: bool,
    /// Per reward term, the episode's sum (order of [`rewards::TERMS`]).
    pub reward_terms: [f64; NUM_TERMS],
    /// Straight-line distance of the base from the start `p0` at the end, m
    /// (what the HCL-E rule reads).
    pub distance_m: f32,
    /// Commanded forward speed at the end, m/s.
    pub command_mps: f32,
}

/// Waypoint completion: the share of a trajectory's `num_goals` waypoints
/// reached (0 for a trajectory without any), the one definition that
/// training logs, evaluations and the Python package report.
pub fn waypoint_completion(goals_reached: u32, num_goals: u32) -> f64 {
    goals_reached as f64 / num_goals.max(1) as f64
}

impl EpisodeInfo {
    /// The episode's [`waypoint_completion`].
    pub fn waypoint_completion(&self) -> f64 {
        waypoint_completion(self.goals_reached, self.num_goals)
    }
}

// Joint loops index several per-joint arrays at once; a range reads best.
#[allow(clippy::needless_range_loop)]
impl EnvState {
    /// One policy step of physics, goals, terminations and rewards.
    pub(crate) fn advance(&mut self, env: usize, raw: &[f32], sh: &Shared) {
        self.seg_out.clear();
        self.finished = None;
        let target = self.take_action(raw, sh);
        self.pd_steps(&target, sh);
        self.episode_step += 1;
        let contacts = self.contacts(sh);
        let (pos, quat, vel_w, ang_b) = self.base(sh.layout);
        let [roll, pitch, yaw] = rpy(quat);
        let goal = self.advance_goals(env, sh, pos);
        self.commands_and_pushes(sh);
        let term = self.terminations(sh, pos, quat, roll, pitch);
        self.done = term.done();
        self.time_out = term.time_out();
        self.step_reward(sh, &contacts, &goal, &term, quat, yaw, vel_w, ang_b);
        if self.done {
            self.end_episode(env, sh, &term, pos);
        }
    }

    /// Fills the reward terms' view of the step and adds up the reward.
    #[allow(clippy::too_many_arguments)]
    fn step_reward(
        &mut self,
        sh: &Shared,
        contacts: &Contacts,
        goal: &GoalState,
        term: &Termination,
        quat: [f64; 4],
        yaw: f64,
        vel_w: [f64; 3],
        ang_b: [f64; 3],
    ) {
        let rot = quat_to_mat(quat);
        let (q, qd) = self.joint_state(sh.layout);
        let yaw_error = self.yaw_err(sh, goal.target_yaw, yaw);
        let edge_penalty_on = self
            .task
            .level
            .is_none_or(|lv| lv > sh.cfg.rewards.feet_edge_min_level);
        let st = &mut self.st;
        let inv = 1.0 / (goal.dist + 1e-5);
        st.goal_dir = [goal.rel[0] * inv, goal.rel[1] * inv];
        st.lin_vel_world = vel_w;
        st.lin_vel_body = world_to_body(&rot, vel_w);
        st.ang_vel_body = ang_b;
        st.projected_gravity = world_to_body(&rot, [0.0, 0.0, -1.0]);
        st.vx_cmd = self.vx_cmd;
        st.yaw_error = yaw_error;
        for j in 0..NUM_JOINTS {
            st.dof_err[j] = q[j] - sh.cfg.control.default_joint_rad[j];
        }
        st.dof_vel = qd;
        st.last_dof_vel = self.dof_vel_prev;
        st.action = self.action;
        st.last_action = self.last_action;
        st.torques = self.torques;
        st.last_torques = self.last_torques;
        st.collisions = contacts.penalised_hit.count_ones();
        st.stumble = contacts.stumble;
        st.feet_on_edge = contacts.feet_on_edge;
        st.edge_penalty_on = edge_penalty_on;
        st.flat_class = false;
        st.dt_s = sh.dt_s;
        let mut r = rewards::evaluate(
            st,
            &sh.scales,
            sh.cfg.rewards.only_positive_rewards,
            &mut self.step_terms,
        );
        // A diverged state has no meaningful reward; a NaN here would reach
        // the returns and, through the gradients, every weight.
        if term.diverged || !r.is_finite() {
            r = 0.0;
            self.step_terms = [0.0; NUM_TERMS];
        }
        self.reward = r as f32;
        self.ep_return += r;
        for k in 0..NUM_TERMS {
            self.ep_terms[k] += self.step_terms[k];
        }
    }

    /// Labels the open segment (unless the trajectory was completed) and
    /// sums the episode up; the base ended at `pos`.
    fn end_episode(&mut self, env: usize, sh: &Shared, term: &Termination, pos: [f64; 3]) {
        if !term.completed {
            self.label(
                env,
                sh,
                false,
                if term.fell {
                    SegmentEnd::Fall
                } else {
                    SegmentEnd::EpisodeEnd
                },
            );
        }
        let num_goals = self.task.num_goals();
        let p0 = self.task.waypoints_m[0];
        self.finished = Some(EpisodeInfo {
            env,
            trajectory_id: self.task.id,
            steps: self.episode_step,
            episode_return: self.ep_return,
            goals_reached: self.goal_idx.min(num_goals) as u32,
            num_goals: num_goals as u32,
            success: term.completed,
            fell: term.fell,
            reward_terms: self.ep_terms,
            distance_m: if pos[0].is_finite() && pos[1].is_finite() {
                ((pos[0] - p0[0] as f64).hypot(pos[1] - p0[1] as f64)) as f32
            } else {
                0.0
            },
            command_mps: self.vx_cmd as f32,
        });
    }
}
