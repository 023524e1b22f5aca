//! One frame at a time of a compiled tacl model: MuJoCo's renderer on an
//! offscreen EGL context, a camera that tracks the robot's base, and sphere
//! markers (waypoints, coloured by the caller).

use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel, MjtGeom, MjvCamera, MjvScene};
use mujoco_rs::renderer::MjRenderer;

use crate::error::{RenderError, Result};

/// Where the camera looks from: around the tracked base, or around a fixed
/// point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Follow the tracked body (else look at `lookat_m`).
    pub track: bool,
    /// The point looked at when not tracking, world m.
    pub lookat_m: [f64; 3],
    /// Distance from the base (or the point), m.
    pub distance_m: f64,
    /// Heading of the camera around the base, degrees (MuJoCo's azimuth).
    pub azimuth_deg: f64,
    /// Elevation, degrees (negative: from above).
    pub elevation_deg: f64,
}

impl Default for View {
    fn default() -> Self {
        Self {
            track: true,
            lookat_m: [0.0; 3],
            distance_m: 2.5,
            azimuth_deg: 135.0,
            elevation_deg: -25.0,
        }
    }
}

/// A sphere drawn in the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// Centre, world m.
    pub pos_m: [f64; 3],
    /// Radius, m.
    pub radius_m: f64,
    /// Colour, RGBA in [0, 1].
    pub rgba: [f32; 4],
}

/// Most markers a frame holds.
pub const MAX_MARKERS: usize = 256;

/// Replaces the geoms of a user scene (of [`MAX_MARKERS`] geoms) with
/// `markers` (the first [`MAX_MARKERS`] of them).
pub(crate) fn draw_markers(scene: &mut MjvScene, markers: &[Marker]) -> Result<()> {
    scene.clear_geom();
    for m in markers.iter().take(MAX_MARKERS) {
        // SAFETY: at most MAX_MARKERS geoms, the scene's capacity.
        unsafe {
            scene
                .try_create_geom(
                    MjtGeom::mjGEOM_SPHERE,
                    Some([m.radius_m; 3]),
                    Some(m.pos_m),
                    None,
                    Some(m.rgba),
                )
                .map_err(|e| RenderError::Frame(e.to_string()))?;
        }
    }
    Ok(())
}

/// Renders frames of one model.
pub struct FrameRenderer {
    renderer: MjRenderer,
    width: usize,
    height: usize,
}

impl FrameRenderer {
    /// A renderer of `model` at `width` x `height` (at most the model's
    /// offscreen buffer, 640 x 480 unless its MJCF says more), the camera on
    /// body `track_body`.
    pub fn new(
        model: &MjModel,
        width: usize,
        height: usize,
        track_body: usize,
        view: View,
    ) -> Result<Self> {
        let g = &model.ffi().vis.global;
        let (max_w, max_h) = (g.offwidth as usize, g.offheight as usize);
        if !(16..=max_w).contains(&width) || !(16..=max_h).contains(&height) {
            return Err(RenderError::Config {
                field: "--width/--height".into(),
                reason: format!(
                    "{width} x {height} is outside [16, {max_w}] x [16, {max_h}] (the model's \
                     offscreen buffer, <visual><global offwidth offheight>)"
                ),
            });
        }
        let mut camera = if view.track {
            MjvCamera::new_tracking(track_body)
        } else {
            let mut c = MjvCamera::new_free(model);
            c.lookat = view.lookat_m;
            c
        };
        camera.distance = view.distance_m;
        camera.azimuth = view.azimuth_deg;
        camera.elevation = view.elevation_deg;
        let renderer = MjRenderer::builder()
            .width(width as u32)
            .height(height as u32)
            .num_visual_user_geom(MAX_MARKERS as u32)
            .camera(camera)
            .build(model)
            .map_err(|e| RenderError::Gl {
                reason: e.to_string(),
            })?;
        Ok(Self {
            renderer,
            width,
            height,
        })
    }

    /// Frame size, pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Renders `data` with `markers`; returns the RGB rows, top row first.
    pub fn render(&mut self, data: &mut MjData<Arc<MjModel>>, markers: &[Marker]) -> Result<&[u8]> {
        draw_markers(self.renderer.user_scene_mut(), markers)?;
        self.renderer
            .sync_data(data)
            .map_err(|e| RenderError::Frame(e.to_string()))?;
        self.renderer
            .render()
            .map_err(|e| RenderError::Frame(e.to_string()))?;
        let rgb = self
            .renderer
            .rgb_flat()
            .ok_or_else(|| RenderError::Frame("no RGB buffer".into()))?;
        Ok(rgb)
    }
}
