//! The 14 reward terms of the Extreme Parkour teacher (reference section 2.9),
//! each a small named function of one environment's step. A term's scale comes
//! from [`crate::config::RewardConfig`] and is multiplied by the policy dt.

use crate::config::RewardConfig;

/// What a reward term may read about one environment after a policy step.
#[derive(Clone, Debug, Default)]
pub struct StepState {
    /// Unit vector from the base to the current goal (world xy).
    pub goal_dir: [f64; 2],
    /// Base linear velocity, world frame.
    pub lin_vel_world: [f64; 3],
    /// Base linear velocity, body frame.
    pub lin_vel_body: [f64; 3],
    /// Base angular velocity, body frame.
    pub ang_vel_body: [f64; 3],
    /// Gravity direction in the body frame.
    pub projected_gravity: [f64; 3],
    /// Commanded forward speed, m/s.
    pub vx_cmd: f64,
    /// Yaw error to the current goal, rad (wrapped or not, per configuration).
    pub yaw_error: f64,
    /// Joint angles minus default.
    pub dof_err: [f64; 12],
    /// Joint velocities now and one policy step ago.
    pub dof_vel: [f64; 12],
    /// Joint velocities one policy step ago.
    pub last_dof_vel: [f64; 12],
    /// Applied (clipped, delayed) action now and one step ago.
    pub action: [f64; 12],
    /// Previous applied action.
    pub last_action: [f64; 12],
    /// Torques of the last physics step, and of the one before the policy step.
    pub torques: [f64; 12],
    /// Torques of the previous policy step's last physics step.
    pub last_torques: [f64; 12],
    /// Penalised bodies in contact (force above 0.1 N).
    pub collisions: u32,
    /// A foot with horizontal force above 4x its vertical force.
    pub stumble: bool,
    /// Feet in (filtered) contact on an edge cell.
    pub feet_on_edge: u32,
    /// Whether `feet_edge` applies (terrain level above the configured minimum).
    pub edge_penalty_on: bool,
    /// On the reference's flat class (never, on height maps).
    pub flat_class: bool,
    /// Policy dt, s.
    pub dt_s: f64,
}

/// A reward term: its name and its unscaled value.
pub type Term = (&'static str, fn(&StepState) -> f64);

fn sq(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

fn tracking_goal_vel(s: &StepState) -> f64 {
    let along = s.goal_dir[0] * s.lin_vel_world[0] + s.goal_dir[1] * s.lin_vel_world[1];
    along.min(s.vx_cmd) / (s.vx_cmd + 1e-5)
}
fn tracking_yaw(s: &StepState) -> f64 {
    (-s.yaw_error.abs()).exp()
}
fn lin_vel_z(s: &StepState) -> f64 {
    let f = if s.flat_class { 1.0 } else { 0.5 };
    f * s.lin_vel_body[2] * s.lin_vel_body[2]
}
fn ang_vel_xy(s: &StepState) -> f64 {
    sq(&s.ang_vel_body[..2])
}
fn orientation(s: &StepState) -> f64 {
    if s.flat_class {
        sq(&s.projected_gravity[..2])
    } else {
        0.0
    }
}
fn dof_acc(s: &StepState) -> f64 {
    s.last_dof_vel
        .iter()
        .zip(&s.dof_vel)
        .map(|(a, b)| ((a - b) / s.dt_s).powi(2))
        .sum()
}
fn collision(s: &StepState) -> f64 {
    s.collisions as f64
}
fn action_rate(s: &StepState) -> f64 {
    s.last_action
        .iter()
        .zip(&s.action)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
}
fn delta_torques(s: &StepState) -> f64 {
    s.torques
        .iter()
        .zip(&s.last_torques)
        .map(|(a, b)| (a - b).powi(2))
        .sum()
}
fn torques(s: &StepState) -> f64 {
    sq(&s.torques)
}
fn hip_pos(s: &StepState) -> f64 {
    [0, 3, 6, 9].iter().map(|&i| s.dof_err[i].powi(2)).sum()
}
fn dof_error(s: &StepState) -> f64 {
    sq(&s.dof_err)
}
fn feet_stumble(s: &StepState) -> f64 {
    s.stumble as u8 as f64
}
fn feet_edge(s: &StepState) -> f64 {
    if s.edge_penalty_on {
        s.feet_on_edge as f64
    } else {
        0.0
    }
}

/// Every term, in the reference's order.
pub const TERMS: [Term; 14] = [
    ("tracking_goal_vel", tracking_goal_vel),
    ("tracking_yaw", tracking_yaw),
    ("lin_vel_z", lin_vel_z),
    ("ang_vel_xy", ang_vel_xy),
    ("orientation", orientation),
    ("dof_acc", dof_acc),
    ("collision", collision),
    ("action_rate", action_rate),
    ("delta_torques", delta_torques),
    ("torques", torques),
    ("hip_pos", hip_pos),
    ("dof_error", dof_error),
    ("feet_stumble", feet_stumble),
    ("feet_edge", feet_edge),
];

/// Number of terms.
pub const NUM_TERMS: usize = TERMS.len();

/// Scales of [`TERMS`] from the configuration, times the policy dt.
pub fn scaled(cfg: &RewardConfig, dt_s: f64) -> [f64; NUM_TERMS] {
    cfg.named_scales().map(|(_, s)| s * dt_s)
}

/// Evaluates every term: writes the scaled values into `out` and returns the
/// total (clipped at 0 when `only_positive`).
pub fn evaluate(
    s: &StepState,
    scales: &[f64; NUM_TERMS],
    only_positive: bool,
    out: &mut [f64; NUM_TERMS],
) -> f64 {
    let mut total = 0.0;
    for (k, (_, f)) in TERMS.iter().enumerate() {
        out[k] = if scales[k] == 0.0 {
            0.0
        } else {
            scales[k] * f(s)
        };
        total += out[k];
    }
    if only_positive { total.max(0.0) } else { total }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_configured_scales_are_in_the_order_of_the_terms() {
        let names = RewardConfig::default().named_scales().map(|(n, _)| n);
        assert_eq!(names, TERMS.map(|(n, _)| n));
    }

    #[test]
    fn goal_velocity_is_capped_at_the_command_and_yaw_decays() {
        let s = StepState {
            goal_dir: [1.0, 0.0],
            lin_vel_world: [2.0, 0.5, 0.0],
            vx_cmd: 0.5,
            yaw_error: 0.0,
            ..Default::default()
        };
        assert!((tracking_goal_vel(&s) - 1.0).abs() < 1e-4);
        let back = StepState {
            lin_vel_world: [-0.5, 0.0, 0.0],
            ..s.clone()
        };
        assert!(tracking_goal_vel(&back) < -0.99);
        assert!(
            (tracking_yaw(&StepState {
                yaw_error: -1.0,
                ..s
            }) - (-1.0f64).exp())
            .abs()
                < 1e-12
        );
    }

    #[test]
    fn action_rate_is_a_norm_and_totals_clip_at_zero() {
        let mut s = StepState {
            dt_s: 0.02,
            collisions: 3,
            ..Default::default()
        };
        s.action[0] = 3.0;
        s.action[1] = 4.0;
        assert_eq!(action_rate(&s), 5.0);
        let scales = scaled(&RewardConfig::default(), 0.02);
        let mut out = [0.0; NUM_TERMS];
        assert_eq!(evaluate(&s, &scales, true, &mut out), 0.0);
        let raw = evaluate(&s, &scales, false, &mut out);
        assert!(raw < 0.0);
        assert!(
            (out[6] - (-10.0 * 0.02 * 3.0)).abs() < 1e-12,
            "collision term {}",
            out[6]
        );
    }
}
