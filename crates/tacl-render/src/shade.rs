//! The terrain as drawn: the height map coloured by height (viridis from the
//! lowest to the highest cell, hill-shaded, as `tacl map` previews it,
//! lifted towards white) as a texture on MuJoCo's height field, so that a platform's height can
//! be read off a frame.

use mujoco_rs::prelude::{MjModel, MjtObjBase};
use tacl_sim::RobotSpec;
use tacl_sim::robot::{Layout, TERRAIN_SHADE, render_model};
use tacl_terrain::HeightMap;
use tacl_terrain::preview::{Overlay, render};

use crate::error::{RenderError, Result};

/// Longest side of the terrain texture, pixels (a map of more cells is
/// drawn downsampled; a small one enlarged up to 4 times).
pub const MAX_TEXTURE_PX: u32 = 2048;

/// `robot` on `map` with the height field shaded by height: same `qpos`
/// layout as the simulation's model, for drawing its states; and the layout.
pub fn shaded_model(robot: &RobotSpec, map: &HeightMap) -> Result<(MjModel, Layout)> {
    let mut img = render(map, &Overlay::default(), MAX_TEXTURE_PX);
    // Lifted towards white: viridis' low end is too dark under GL lighting.
    for v in img.iter_mut() {
        *v = (0.65 * *v as f32 + 0.35 * 235.0) as u8;
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (mut model, layout) = render_model(robot, map, w, h)?;
    let t = model
        .name_to_id(MjtObjBase::mjOBJ_TEXTURE, TERRAIN_SHADE)
        .ok_or_else(|| RenderError::Frame(format!("the model has no texture `{TERRAIN_SHADE}`")))?;
    let adr = model.tex_adr()[t];
    if adr < 0 || model.tex_nchannel()[t] != 3 {
        return Err(RenderError::Frame(format!(
            "texture `{TERRAIN_SHADE}` is not an embedded RGB texture"
        )));
    }
    let adr = adr as usize;
    // Row 0 of the preview is the map's +y edge, as MuJoCo maps the texture.
    model.tex_data_mut()[adr..adr + w * h * 3].copy_from_slice(img.as_raw());
    Ok((model, layout))
}
