//! Rendered rollouts. [`FrameRenderer`] draws a compiled tacl model (robot on
//! terrain) with MuJoCo's own renderer, offscreen through EGL, with a camera
//! that follows the robot's base and coloured sphere markers (waypoints),
//! the terrain coloured by height ([`shaded_model`]);
//! [`Mp4Writer`] encodes its frames to H.264 MP4 by piping them to `ffmpeg`.
//! Where the GL libraries or the encoder are missing, the error says which
//! Debian packages to install; nothing else in tacl depends on them.

pub mod error;
pub mod frame;
#[cfg(feature = "viewer")]
pub mod live;
pub mod markers;
pub mod overlay;
pub mod pick;
pub mod replay;
pub mod shade;
pub mod trial;
pub mod video;

pub use error::{RenderError, Result};
pub use frame::{FrameRenderer, Marker, View};
pub use shade::shaded_model;
pub use video::Mp4Writer;
