//! The teacher observation of Extreme Parkour (its `compute_observations`):
//! 753 values, the same order and scales.
//!
//! | slice | size | content |
//! |---|---|---|
//! | 0..53 | 53 | proprioception |
//! | 53..185 | 132 | height scan, `clip(base_z - 0.3 - h, -1, 1)` on the 12 x 11 grid |
//! | 185..194 | 9 | privileged explicit: base linear velocity (body) x 2, then 6 zeros |
//! | 194..223 | 29 | privileged latent: added mass, COM offset xyz, friction, Kp and Kd strength - 1 |
//! | 223..753 | 530 | history: 10 proprio frames, oldest first, delta yaws zeroed |

/// Proprioception size.
pub const N_PROPRIO: usize = 53;
/// Height-scan size.
pub const N_SCAN: usize = 132;
/// Privileged explicit size.
pub const N_PRIV_EXPLICIT: usize = 9;
/// Privileged latent size.
pub const N_PRIV_LATENT: usize = 29;
/// History length in frames.
pub const HISTORY_LEN: usize = 10;
/// Full observation size.
pub const N_OBS: usize =
    N_PROPRIO + N_SCAN + N_PRIV_EXPLICIT + N_PRIV_LATENT + HISTORY_LEN * N_PROPRIO;

/// Start of the height scan.
pub const SCAN_START: usize = N_PROPRIO;
/// Start of the privileged explicit part.
pub const PRIV_EXPLICIT_START: usize = SCAN_START + N_SCAN;
/// Start of the privileged latent part.
pub const PRIV_LATENT_START: usize = PRIV_EXPLICIT_START + N_PRIV_EXPLICIT;
/// Start of the history.
pub const HISTORY_START: usize = PRIV_LATENT_START + N_PRIV_LATENT;

/// Indices inside the proprioception frame.
pub mod proprio {
    /// Base angular velocity (body frame) x 0.25, 3 values.
    pub const ANG_VEL: usize = 0;
    /// Roll and pitch, rad.
    pub const ROLL_PITCH: usize = 3;
    /// Yaw error to the current goal (refreshed every 5 steps).
    pub const DELTA_YAW: usize = 6;
    /// Yaw error to the next goal.
    pub const DELTA_NEXT_YAW: usize = 7;
    /// Commanded forward speed, m/s.
    pub const COMMAND: usize = 10;
    /// 1 unless on the reference's flat class (always 1 here).
    pub const NOT_FLAT: usize = 11;
    /// 1 on the reference's flat class (always 0 here).
    pub const FLAT: usize = 12;
    /// Joint angles minus default, policy order, 12 values.
    pub const DOF_POS: usize = 13;
    /// Joint velocities x 0.05, 12 values.
    pub const DOF_VEL: usize = 25;
    /// Last raw action (before clipping and delay), 12 values.
    pub const LAST_ACTION: usize = 37;
    /// Foot contact (filtered) - 0.5, FR FL RR RL, 4 values.
    pub const CONTACT: usize = 49;
}

/// Scale of the angular velocity.
pub const ANG_VEL_SCALE: f32 = 0.25;
/// Scale of the joint velocities.
pub const DOF_VEL_SCALE: f32 = 0.05;
/// Scale of the privileged linear velocity.
pub const LIN_VEL_SCALE: f32 = 2.0;
/// Observations are clipped to +-this.
pub const CLIP_OBS: f32 = 100.0;

/// Height-scan points along the base's x axis, m.
pub const SCAN_X_M: [f32; 12] = [
    -0.45, -0.30, -0.15, 0.0, 0.15, 0.30, 0.45, 0.60, 0.75, 0.90, 1.05, 1.20,
];
/// Height-scan points along the base's y axis, m.
pub const SCAN_Y_M: [f32; 11] = [
    -0.75, -0.60, -0.45, -0.30, -0.15, 0.0, 0.15, 0.30, 0.45, 0.60, 0.75,
];

/// Names of the observation slices with their start and length (ONNX metadata, docs).
pub fn layout() -> [(&'static str, usize, usize); 5] {
    [
        ("proprio", 0, N_PROPRIO),
        ("height_scan", SCAN_START, N_SCAN),
        ("priv_explicit", PRIV_EXPLICIT_START, N_PRIV_EXPLICIT),
        ("priv_latent", PRIV_LATENT_START, N_PRIV_LATENT),
        ("history", HISTORY_START, HISTORY_LEN * N_PROPRIO),
    ]
}

/// Names of the 53 proprioceptive entries in order, each with its scale
/// where it is not 1 (ONNX metadata `tacl.proprio_entries`, docs).
pub fn proprio_names() -> Vec<String> {
    let mut n: Vec<String> = ["x", "y", "z"]
        .iter()
        .map(|a| format!("base_ang_vel_{a}_body_x{ANG_VEL_SCALE}"))
        .collect();
    n.extend(
        [
            "roll_rad",
            "pitch_rad",
            "zero",
            "delta_yaw_rad",
            "delta_next_yaw_rad",
        ]
        .map(String::from),
    );
    n.extend(["zero", "zero", "command_vx_mps", "not_flat_1", "flat_0"].map(String::from));
    let joints = crate::robot::LEGS
        .iter()
        .flat_map(|l| {
            crate::robot::LEG_JOINTS
                .iter()
                .map(move |j| format!("{l}_{j}"))
        })
        .collect::<Vec<_>>();
    n.extend(joints.iter().map(|j| format!("{j}_pos_minus_default_rad")));
    n.extend(
        joints
            .iter()
            .map(|j| format!("{j}_vel_radps_x{DOF_VEL_SCALE}")),
    );
    n.extend(joints.iter().map(|j| format!("{j}_last_action")));
    n.extend(
        crate::robot::LEGS
            .iter()
            .map(|l| format!("{l}_contact_minus_0.5")),
    );
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_adds_up_to_753() {
        assert_eq!(N_OBS, 753);
        assert_eq!(HISTORY_START, 223);
        let l = layout();
        for w in l.windows(2) {
            assert_eq!(w[0].1 + w[0].2, w[1].1);
        }
        assert_eq!(l[4].1 + l[4].2, N_OBS);
    }

    #[test]
    fn proprio_names_match_the_indices() {
        let n = proprio_names();
        assert_eq!(n.len(), N_PROPRIO);
        assert!(n[proprio::ANG_VEL].starts_with("base_ang_vel_x"));
        assert_eq!(n[proprio::ROLL_PITCH + 1], "pitch_rad");
        assert_eq!(n[proprio::DELTA_YAW], "delta_yaw_rad");
        assert_eq!(n[proprio::DELTA_NEXT_YAW], "delta_next_yaw_rad");
        assert_eq!(n[proprio::COMMAND], "command_vx_mps");
        assert_eq!(n[proprio::NOT_FLAT], "not_flat_1");
        assert_eq!(n[proprio::DOF_POS], "FR_hip_pos_minus_default_rad");
        assert_eq!(n[proprio::DOF_VEL + 11], "RL_calf_vel_radps_x0.05");
        assert_eq!(n[proprio::LAST_ACTION], "FR_hip_last_action");
        assert_eq!(n[proprio::CONTACT + 3], "RL_contact_minus_0.5");
    }
}
