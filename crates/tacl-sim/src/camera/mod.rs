//! The depth camera of Extreme Parkour's student (Extreme Parkour's
//! `legged_robot.py` depth settings): mounted at the front of the base,
//! pitched down by a per-environment draw, 106 x 60 pixels over 87 degrees
//! horizontally (square pixels), cropped, clipped to 0-2 m, resized to
//! 87 x 58 and normalised to [-0.5, 0.5].
//!
//! It casts one ray a pixel against the height map (tacl-terrain's
//! `RayGrid`, MuJoCo's height-field triangles) and the robot's own geoms
//! outside the base (the camera sits inside the head, as on the robot),
//! instead of MuJoCo's rangefinder camera (163 ms a frame on a 200 x 200
//! field, see the issue). Depth is planar (along the optical axis, as a
//! D435 and MuJoCo's renderer report it); a pixel with no hit within the far
//! plane reads the far plane.

pub mod bench;
mod geoms;
mod image;
mod rig;

use serde::{Deserialize, Serialize};
use tacl_terrain::raycast::RayGrid;

pub use geoms::{Kind, Primitive, RobotGeoms};
pub use image::Pipeline;
pub use rig::DepthRig;

use crate::error::{Result, SimError};

/// The camera's settings (reference values; `[camera]` of a distillation
/// configuration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthCameraConfig {
    /// Position in the base frame, m. Reference (0.27, 0, 0.03).
    pub position_m: [f64; 3],
    /// Pitch drawn once per environment, uniform in this range, degrees,
    /// positive nose down. Reference [-5, 5]. Range [-45, 45] each.
    pub pitch_range_deg: [f64; 2],
    /// Rendered width, pixels. Reference 106. Range [8, 1024].
    pub width_px: usize,
    /// Rendered height, pixels. Reference 60. Range [8, 1024].
    pub height_px: usize,
    /// Horizontal field of view, degrees. Reference 87. Range [10, 170].
    pub horizontal_fov_deg: f64,
    /// Pixels cropped off (top, bottom, left, right). Reference (0, 2, 4, 4).
    pub crop_px: [usize; 4],
    /// Output (width, height) after the resize, pixels. Reference (87, 58).
    pub output_px: [usize; 2],
    /// Near plane, m. Reference 0. Range [0, far).
    pub near_m: f32,
    /// Far plane, m. Reference 2. Range (near, 20].
    pub far_m: f32,
    /// A new frame every this many policy steps. Reference 5. Range [1, 100].
    pub update_interval_steps: usize,
    /// Frames of latency: the policy sees the frame rendered this many
    /// frames ago. Reference 1 (100 ms). Range [0, 4].
    pub latency_frames: usize,
    /// One offset U(-noise_m, noise_m) added to a whole frame before the
    /// clip (the reference's `dis_noise`, 0 there). Range [0, 1].
    pub noise_m: f32,
    /// Whether the robot's own legs appear in the image.
    pub see_robot: bool,
}

impl Default for DepthCameraConfig {
    fn default() -> Self {
        Self {
            position_m: [0.27, 0.0, 0.03],
            pitch_range_deg: [-5.0, 5.0],
            width_px: 106,
            height_px: 60,
            horizontal_fov_deg: 87.0,
            crop_px: [0, 2, 4, 4],
            output_px: [87, 58],
            near_m: 0.0,
            far_m: 2.0,
            update_interval_steps: 5,
            latency_frames: 1,
            noise_m: 0.0,
            see_robot: true,
        }
    }
}

impl DepthCameraConfig {
    /// (height, width) after the crop.
    pub fn cropped_px(&self) -> (usize, usize) {
        let [t, b, l, r] = self.crop_px;
        (
            self.height_px.saturating_sub(t + b),
            self.width_px.saturating_sub(l + r),
        )
    }

    /// Checks every field against its range; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(SimError::Config {
                field: format!("camera.{field}"),
                reason,
            })
        };
        if !self
            .position_m
            .iter()
            .all(|x| x.is_finite() && x.abs() <= 2.0)
        {
            return bad(
                "position_m",
                format!("{:?} is outside [-2, 2] m", self.position_m),
            );
        }
        let [lo, hi] = self.pitch_range_deg;
        if !(lo.is_finite() && hi.is_finite() && -45.0 <= lo && lo <= hi && hi <= 45.0) {
            return bad(
                "pitch_range_deg",
                format!("{lo}..{hi} is not an interval within [-45, 45]"),
            );
        }
        for (f, v) in [("width_px", self.width_px), ("height_px", self.height_px)] {
            if !(8..=1024).contains(&v) {
                return bad(f, format!("{v} is outside [8, 1024]"));
            }
        }
        if !(10.0..=170.0).contains(&self.horizontal_fov_deg) {
            return bad(
                "horizontal_fov_deg",
                format!("{} is outside [10, 170]", self.horizontal_fov_deg),
            );
        }
        let (ch, cw) = self.cropped_px();
        if ch < 4 || cw < 4 {
            return bad(
                "crop_px",
                format!(
                    "{:?} leaves {cw} x {ch} pixels, at least 4 x 4 needed",
                    self.crop_px
                ),
            );
        }
        let [ow, oh] = self.output_px;
        if !(4..=1024).contains(&ow) || !(4..=1024).contains(&oh) {
            return bad(
                "output_px",
                format!("{:?} is outside [4, 1024] each", self.output_px),
            );
        }
        if !(self.near_m.is_finite()
            && self.near_m >= 0.0
            && self.near_m < self.far_m
            && self.far_m <= 20.0)
        {
            return bad(
                "far_m",
                format!(
                    "near {} m, far {} m: need 0 <= near < far <= 20",
                    self.near_m, self.far_m
                ),
            );
        }
        if !(1..=100).contains(&self.update_interval_steps) {
            return bad(
                "update_interval_steps",
                format!("{} is outside [1, 100]", self.update_interval_steps),
            );
        }
        if self.latency_frames > 4 {
            return bad(
                "latency_frames",
                format!("{} is outside [0, 4]", self.latency_frames),
            );
        }
        if !(0.0..=1.0).contains(&self.noise_m) {
            return bad("noise_m", format!("{} is outside [0, 1]", self.noise_m));
        }
        Ok(())
    }
}

/// A camera pose in the world: position and axes (forward, left, up).
#[derive(Clone, Copy, Debug)]
pub struct CameraPose {
    /// Optical centre, world m.
    pub pos: [f32; 3],
    /// Optical axis (unit).
    pub forward: [f32; 3],
    /// Image left (unit).
    pub left: [f32; 3],
    /// Image up (unit).
    pub up: [f32; 3],
}

impl CameraPose {
    /// The camera of `cfg` on a base at `base_pos` with rotation `base_mat`
    /// (row-major, as MuJoCo's `xmat`), pitched down by `pitch_rad`.
    pub fn of_base(
        cfg: &DepthCameraConfig,
        base_pos: [f64; 3],
        base_mat: [f64; 9],
        pitch_rad: f64,
    ) -> Self {
        let rot = |v: [f64; 3]| -> [f32; 3] {
            let m = &base_mat;
            [
                (m[0] * v[0] + m[1] * v[1] + m[2] * v[2]) as f32,
                (m[3] * v[0] + m[4] * v[1] + m[5] * v[2]) as f32,
                (m[6] * v[0] + m[7] * v[1] + m[8] * v[2]) as f32,
            ]
        };
        let p = rot(cfg.position_m);
        let (s, c) = pitch_rad.sin_cos();
        Self {
            pos: [
                base_pos[0] as f32 + p[0],
                base_pos[1] as f32 + p[1],
                base_pos[2] as f32 + p[2],
            ],
            forward: rot([c, 0.0, -s]),
            left: rot([0.0, 1.0, 0.0]),
            up: rot([s, 0.0, c]),
        }
    }
}

/// The camera's rays, built once: per pixel (row-major from the top left),
/// its direction in the camera frame (forward, left, up), unit, and the
/// cosine to the optical axis that turns a ray length into planar depth.
#[derive(Clone, Debug)]
pub struct DepthCamera {
    cfg: DepthCameraConfig,
    rays: Vec<([f32; 3], f32)>,
}

impl DepthCamera {
    /// The camera of `cfg` (validated).
    pub fn new(cfg: DepthCameraConfig) -> Result<Self> {
        cfg.validate()?;
        let (w, h) = (cfg.width_px, cfg.height_px);
        let f = (w as f64 / 2.0) / (cfg.horizontal_fov_deg.to_radians() / 2.0).tan();
        let mut rays = Vec::with_capacity(w * h);
        for i in 0..h {
            for j in 0..w {
                let l = (w as f64 / 2.0 - (j as f64 + 0.5)) / f;
                let u = (h as f64 / 2.0 - (i as f64 + 0.5)) / f;
                let n = (1.0 + l * l + u * u).sqrt();
                rays.push((
                    [(1.0 / n) as f32, (l / n) as f32, (u / n) as f32],
                    (1.0 / n) as f32,
                ));
            }
        }
        Ok(Self { cfg, rays })
    }

    /// The settings.
    pub fn config(&self) -> &DepthCameraConfig {
        &self.cfg
    }

    /// Vertical field of view, degrees (square pixels).
    pub fn vertical_fov_deg(&self) -> f64 {
        let f = (self.cfg.width_px as f64 / 2.0)
            / (self.cfg.horizontal_fov_deg.to_radians() / 2.0).tan();
        2.0 * (self.cfg.height_px as f64 / 2.0 / f).atan().to_degrees()
    }

    /// World direction (unit) of pixel `k` from `pose`.
    pub fn ray_world(&self, pose: &CameraPose, k: usize) -> [f32; 3] {
        let ([a, b, c], _) = self.rays[k];
        std::array::from_fn(|i| a * pose.forward[i] + b * pose.left[i] + c * pose.up[i])
    }

    /// Planar depths of every pixel into `out` (height x width, m): the
    /// nearest of the terrain and `robot`'s geoms, the far plane where
    /// neither is hit within it.
    pub fn render(
        &self,
        grid: &RayGrid,
        robot: Option<&RobotGeoms>,
        pose: &CameraPose,
        out: &mut [f32],
    ) {
        let far = self.cfg.far_m;
        // The legs that can enter this frame (usually none or one or two).
        let (w, h) = (self.cfg.width_px as f32, self.cfg.height_px as f32);
        let tan_h = (self.cfg.horizontal_fov_deg.to_radians() / 2.0).tan() as f32;
        let tan_v = tan_h * h / w;
        let seen = robot.map(|g| {
            let axes = [pose.forward, pose.left, pose.up];
            (g, g.in_view(pose.pos, axes, far, tan_h, tan_v))
        });
        for (k, o) in out.iter_mut().enumerate() {
            let (_, cos) = self.rays[k];
            let dir = self.ray_world(pose, k);
            let max_t = far / cos;
            let mut t = grid.ray(pose.pos, dir, max_t);
            if let Some((g, prims)) = &seen
                && !prims.is_empty()
                && let Some(r) = g.ray_among(prims, pose.pos, dir, t.unwrap_or(max_t))
            {
                t = Some(r);
            }
            *o = t.map_or(far, |t| (t * cos).min(far));
        }
    }

    /// Length of pixel `k`'s ray to its first hit within the far plane, m.
    pub fn ray_length(
        &self,
        grid: &RayGrid,
        robot: Option<&RobotGeoms>,
        pose: &CameraPose,
        k: usize,
    ) -> Option<f32> {
        let dir = self.ray_world(pose, k);
        let max_t = self.cfg.far_m / self.rays[k].1;
        let t = grid.ray(pose.pos, dir, max_t);
        match robot.and_then(|g| g.ray(pose.pos, dir, t.unwrap_or(max_t))) {
            Some(r) => Some(r),
            None => t,
        }
    }

    /// Pixels of a raw frame.
    pub fn raw_len(&self) -> usize {
        self.cfg.width_px * self.cfg.height_px
    }

    /// Pixels of a processed frame.
    pub fn output_len(&self) -> usize {
        self.cfg.output_px[0] * self.cfg.output_px[1]
    }
}
