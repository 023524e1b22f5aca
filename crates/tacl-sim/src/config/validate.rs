//! Reading an [`EnvConfig`] from TOML and checking every field against the
//! range its documentation gives, so bad input names its field and range.

use tacl_terrain::range::check;

use super::EnvConfig;
use crate::error::{Result, SimError};

fn check_pair(field: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<()> {
    let ok = r[0].is_finite() && r[1].is_finite() && lo <= r[0] && r[0] <= r[1] && r[1] <= hi;
    check(
        field,
        ok,
        &format!("lo <= hi within [{lo}, {hi}]"),
        format!("[{}, {}]", r[0], r[1]),
    )?;
    Ok(())
}

impl EnvConfig {
    /// Reads a TOML file.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::File {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let cfg: Self = toml::from_str(&text).map_err(|e| SimError::File {
            path: path.to_path_buf(),
            reason: format!(
                "{}: {}",
                tacl_terrain::io::toml_location(&text, &e),
                e.message()
            ),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        self.check_rewards_and_control()?;
        self.check_episode()?;
        self.check_goals()?;
        self.check_termination()?;
        self.check_randomization()?;
        self.check_physics()?;
        self.check_segments()?;
        Ok(())
    }

    /// The reward scales and `[control]`.
    fn check_rewards_and_control(&self) -> Result<()> {
        let c = &self.control;
        // Reward scales, each finite and at most 10^4 in size.
        for (name, v) in self.rewards.named_scales() {
            check(
                &format!("rewards.{name}"),
                v.is_finite() && v.abs() <= 1e4,
                "[-10^4, 10^4]",
                v,
            )?;
        }
        if let Some(j) = c
            .default_joint_rad
            .iter()
            .position(|a| !(-3.2..=3.2).contains(a))
        {
            check(
                "control.default_joint_rad",
                false,
                "[-3.2, 3.2] rad each",
                format!("joint {j}: {}", c.default_joint_rad[j]),
            )?;
        }
        check("control.kp", c.kp > 0.0 && c.kp <= 500.0, "(0, 500]", c.kp)?;
        check("control.kd", (0.0..=50.0).contains(&c.kd), "[0, 50]", c.kd)?;
        check(
            "control.action_scale",
            c.action_scale > 0.0 && c.action_scale <= 2.0,
            "(0, 2]",
            c.action_scale,
        )?;
        check(
            "control.clip_actions",
            c.clip_actions > 0.0 && c.clip_actions <= 100.0,
            "(0, 100]",
            c.clip_actions,
        )?;
        check(
            "control.decimation",
            (1..=50).contains(&c.decimation),
            "[1, 50]",
            c.decimation,
        )?;
        check(
            "control.dt_s",
            c.dt_s > 0.0 && c.dt_s <= 0.05,
            "(0, 0.05]",
            c.dt_s,
        )?;
        check(
            "control.action_delay_steps",
            c.action_delay_steps <= 7,
            "[0, 7]",
            c.action_delay_steps,
        )?;
        Ok(())
    }

    /// `[episode]`.
    fn check_episode(&self) -> Result<()> {
        let e = &self.episode;
        check(
            "episode.episode_length_s",
            e.episode_length_s > 0.0 && e.episode_length_s <= 3600.0,
            "(0, 3600]",
            e.episode_length_s,
        )?;
        check(
            "episode.spawn_height_m",
            e.spawn_height_m > 0.0 && e.spawn_height_m <= 2.0,
            "(0, 2]",
            e.spawn_height_m,
        )?;
        check_pair(
            "episode.reset_joint_offset_rad",
            e.reset_joint_offset_rad,
            -3.2,
            3.2,
        )?;
        check_pair("episode.lin_vel_x_mps", e.lin_vel_x_mps, 0.05, 5.0)?;
        check(
            "episode.command_resample_s",
            e.command_resample_s > 0.0 && e.command_resample_s <= 3600.0,
            "(0, 3600]",
            e.command_resample_s,
        )?;
        Ok(())
    }

    /// `[goals]`.
    fn check_goals(&self) -> Result<()> {
        let g = &self.goals;
        check(
            "goals.reach_radius_m",
            g.reach_radius_m > 0.0 && g.reach_radius_m <= 5.0,
            "(0, 5]",
            g.reach_radius_m,
        )?;
        check(
            "goals.reach_delay_steps",
            g.reach_delay_steps <= 1000,
            "[0, 1000]",
            g.reach_delay_steps,
        )?;
        check(
            "goals.refresh_steps",
            (1..=100).contains(&g.refresh_steps),
            "[1, 100]",
            g.refresh_steps,
        )?;
        Ok(())
    }

    /// `[termination]`.
    fn check_termination(&self) -> Result<()> {
        let t = &self.termination;
        check(
            "termination.max_roll_rad",
            t.max_roll_rad > 0.0 && t.max_roll_rad <= 3.2,
            "(0, 3.2]",
            t.max_roll_rad,
        )?;
        check(
            "termination.max_pitch_rad",
            t.max_pitch_rad > 0.0 && t.max_pitch_rad <= 3.2,
            "(0, 3.2]",
            t.max_pitch_rad,
        )?;
        check(
            "termination.fall_depth_m",
            t.fall_depth_m > 0.0 && t.fall_depth_m <= 10.0,
            "(0, 10]",
            t.fall_depth_m,
        )?;
        Ok(())
    }

    /// `[randomization]`.
    fn check_randomization(&self) -> Result<()> {
        let r = &self.randomization;
        check_pair("randomization.friction_range", r.friction_range, 0.0, 10.0)?;
        check_pair("randomization.added_mass_kg", r.added_mass_kg, -5.0, 20.0)?;
        check_pair("randomization.com_offset_m", r.com_offset_m, -0.5, 0.5)?;
        check_pair(
            "randomization.motor_strength_range",
            r.motor_strength_range,
            0.0,
            5.0,
        )?;
        check(
            "randomization.push_interval_s",
            r.push_interval_s > 0.0 && r.push_interval_s <= 1e6,
            "(0, 10^6]",
            r.push_interval_s,
        )?;
        check(
            "randomization.push_max_vel_mps",
            (0.0..=10.0).contains(&r.push_max_vel_mps),
            "[0, 10]",
            r.push_max_vel_mps,
        )?;
        check(
            "randomization.model_buckets",
            (1..=256).contains(&r.model_buckets),
            "[1, 256]",
            r.model_buckets,
        )?;
        Ok(())
    }

    /// `[physics]`.
    fn check_physics(&self) -> Result<()> {
        let p = &self.physics;
        for (field, v) in [
            ("physics.solver_iterations", p.solver_iterations),
            ("physics.ls_iterations", p.ls_iterations),
        ] {
            if let Some(n) = v {
                check(field, (1..=1000).contains(&n), "[1, 1000]", n)?;
            }
        }
        Ok(())
    }

    /// `[segments]`.
    fn check_segments(&self) -> Result<()> {
        let s = &self.segments;
        check(
            "segments.time_tolerance_s",
            (0.0..=60.0).contains(&s.time_tolerance_s),
            "[0, 60]",
            s.time_tolerance_s,
        )?;
        Ok(())
    }
}
