//! The observation's assembly: each environment writes its own row of the
//! layout that obs.rs defines.

use super::context::Shared;
use super::obs::{
    ANG_VEL_SCALE, CLIP_OBS, DOF_VEL_SCALE, HISTORY_LEN, HISTORY_START, LIN_VEL_SCALE, N_PROPRIO,
    N_SCAN, PRIV_EXPLICIT_START, PRIV_LATENT_START, SCAN_START, SCAN_X_M, SCAN_Y_M, proprio,
};
use super::state::EnvState;
use crate::math::{quat_to_mat, rpy, world_to_body};
use crate::robot::NUM_JOINTS;

// Joint loops index several per-joint arrays at once; a range reads best.
#[allow(clippy::needless_range_loop)]
impl EnvState {
    /// The yaw errors to the current and the next goal (refreshed every
    /// `refresh_steps`).
    pub(crate) fn refresh_heading(&mut self, sh: &Shared) {
        let (pos, quat, _, _) = self.base(sh.layout);
        let yaw = rpy(quat)[2];
        let n = self.task.num_goals();
        let g = self.goal(self.goal_idx.min(n - 1));
        let g2 = self.goal((self.goal_idx + 1).min(n - 1));
        self.delta_yaw = self.yaw_err(sh, (g[1] - pos[1]).atan2(g[0] - pos[0]), yaw) as f32;
        self.delta_next_yaw = self.yaw_err(sh, (g2[1] - pos[1]).atan2(g2[0] - pos[0]), yaw) as f32;
    }

    /// The height scan around the base, `clip(base_z - 0.3 - h, -1, 1)`.
    pub(crate) fn refresh_scan(&mut self, sh: &Shared) {
        let (pos, quat, _, _) = self.base(sh.layout);
        let yaw = rpy(quat)[2];
        let (s, c) = (yaw.sin() as f32, yaw.cos() as f32);
        let (bx, by, bz) = (pos[0] as f32, pos[1] as f32, pos[2] as f32);
        let mut k = 0;
        for &px in &SCAN_X_M {
            for &py in &SCAN_Y_M {
                let (wx, wy) = (bx + c * px - s * py, by + s * px + c * py);
                self.scan[k] = (bz - 0.3 - sh.map.scan_min3(wx, wy)).clamp(-1.0, 1.0);
                k += 1;
            }
        }
    }

    /// Writes the 753-value observation into `o` (and, after a step, pushes
    /// its proprioception into the history).
    pub(crate) fn observe(&mut self, sh: &Shared, o: &mut [f32], update_history: bool) {
        if sh.refresh_now {
            self.refresh_heading(sh);
            self.refresh_scan(sh);
        }
        let l = sh.layout;
        let (_, quat, _, ang_b) = self.base(l);
        let [roll, pitch, _] = rpy(quat);
        let (q, qd) = self.joint_state(l);
        let p = &mut o[..N_PROPRIO];
        p.fill(0.0);
        for k in 0..3 {
            p[proprio::ANG_VEL + k] = ang_b[k] as f32 * ANG_VEL_SCALE;
        }
        p[proprio::ROLL_PITCH] = roll as f32;
        p[proprio::ROLL_PITCH + 1] = pitch as f32;
        p[proprio::DELTA_YAW] = self.delta_yaw;
        p[proprio::DELTA_NEXT_YAW] = self.delta_next_yaw;
        p[proprio::COMMAND] = self.vx_cmd as f32;
        p[proprio::NOT_FLAT] = 1.0;
        p[proprio::FLAT] = 0.0;
        let last_raw = &self.raw_action_hist[self.hist_head];
        for j in 0..NUM_JOINTS {
            p[proprio::DOF_POS + j] = (q[j] - sh.cfg.control.default_joint_rad[j]) as f32;
            p[proprio::DOF_VEL + j] = qd[j] as f32 * DOF_VEL_SCALE;
            p[proprio::LAST_ACTION + j] = last_raw[j];
        }
        for k in 0..4 {
            p[proprio::CONTACT + k] = self.contact_filt[k] as u8 as f32 - 0.5;
        }
        o[SCAN_START..SCAN_START + N_SCAN].copy_from_slice(&self.scan);
        let (_, _, vel_w, _) = self.base(l);
        let vb = world_to_body(&quat_to_mat(quat), vel_w);
        let pe = &mut o[PRIV_EXPLICIT_START..PRIV_LATENT_START];
        pe.fill(0.0);
        for k in 0..3 {
            pe[k] = vb[k] as f32 * LIN_VEL_SCALE;
        }
        let b = &sh.buckets[self.bucket];
        let pl = &mut o[PRIV_LATENT_START..HISTORY_START];
        pl[0] = b.added_mass_kg as f32;
        for k in 0..3 {
            pl[1 + k] = b.com_offset_m[k] as f32;
        }
        pl[4] = b.friction as f32;
        for j in 0..NUM_JOINTS {
            pl[5 + j] = (self.kp_factor[j] - 1.0) as f32;
            pl[17 + j] = (self.kd_factor[j] - 1.0) as f32;
        }
        for (h, frame) in self.history.iter().enumerate() {
            o[HISTORY_START + h * N_PROPRIO..HISTORY_START + (h + 1) * N_PROPRIO]
                .copy_from_slice(frame);
        }
        for v in o.iter_mut() {
            *v = v.clamp(-CLIP_OBS, CLIP_OBS);
        }
        if !update_history {
            return;
        }
        // History update after the observation, delta yaws masked.
        let mut frame = [0.0f32; N_PROPRIO];
        frame.copy_from_slice(&o[..N_PROPRIO]);
        frame[proprio::DELTA_YAW] = 0.0;
        frame[proprio::DELTA_NEXT_YAW] = 0.0;
        if self.episode_step <= 1 {
            self.history = [frame; HISTORY_LEN];
        } else {
            self.history.rotate_left(1);
            self.history[HISTORY_LEN - 1] = frame;
        }
    }
}
