//! The `[clips]` table of an experiment file: the size and frame rate of the
//! report's clips. Rendering is most of a small experiment's report time
//! (MuJoCo's renderer, in software on a machine without a GPU), and it grows
//! with the pixels and frames drawn.

use serde::{Deserialize, Serialize};

use crate::error::{ExperimentError, Result};

/// Size and frame rate of the report's clips.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClipConfig {
    /// Frame width, pixels: even, in [32, 1920]. Default 480.
    pub width_px: usize,
    /// Frame height, pixels: even, in [32, 1080]. Default 360.
    pub height_px: usize,
    /// Frames a second, in [1, 50]. Default 25.
    pub fps: f64,
}

impl Default for ClipConfig {
    fn default() -> Self {
        Self {
            width_px: 480,
            height_px: 360,
            fps: 25.0,
        }
    }
}

impl ClipConfig {
    /// Checks every field against its range; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v, max) in [
            ("clips.width_px", self.width_px, 1920),
            ("clips.height_px", self.height_px, 1080),
        ] {
            if !(32..=max).contains(&v) || v % 2 == 1 {
                return Err(ExperimentError::config(
                    field,
                    format!("{v} is out of range; the range is even sizes in [32, {max}] px"),
                ));
            }
        }
        if !(self.fps.is_finite() && (1.0..=50.0).contains(&self.fps)) {
            return Err(ExperimentError::config(
                "clips.fps",
                format!("{} is out of range; the range is [1, 50]", self.fps),
            ));
        }
        Ok(())
    }
}
