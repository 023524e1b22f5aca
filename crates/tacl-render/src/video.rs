//! H.264 MP4 through `ffmpeg` (Debian's package): raw RGB frames on its
//! standard input, `libx264` with `yuv420p` so that every player reads it.
//! The file is written beside its target and renamed into place when the
//! encoder has finished, so a failure leaves no half video.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use crate::error::{RenderError, Result};

/// Refuses a frame size H.264 in yuv420p cannot hold (odd sides).
pub fn check_size(width: usize, height: usize) -> Result<()> {
    if width % 2 == 1 || height % 2 == 1 {
        return Err(RenderError::Config {
            field: "--width/--height".into(),
            reason: format!("{width} x {height}: H.264 in yuv420p needs even sizes"),
        });
    }
    Ok(())
}

/// An MP4 being written.
pub struct Mp4Writer {
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    tmp: PathBuf,
    out: PathBuf,
    frame_bytes: usize,
    frames: usize,
}

impl Mp4Writer {
    /// Starts `ffmpeg` for `width` x `height` RGB frames at `fps` into `out`.
    pub fn create(out: &Path, width: usize, height: usize, fps: f64) -> Result<Self> {
        Self::create_with(Path::new("ffmpeg"), out, width, height, fps)
    }

    /// [`Self::create`] with the encoder program `encoder` (a path, or a name
    /// looked up on `PATH`).
    pub fn create_with(
        encoder: &Path,
        out: &Path,
        width: usize,
        height: usize,
        fps: f64,
    ) -> Result<Self> {
        if !(fps.is_finite() && (1.0..=240.0).contains(&fps)) {
            return Err(RenderError::Config {
                field: "--fps".into(),
                reason: format!("{fps} is outside [1, 240]"),
            });
        }
        check_size(width, height)?;
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = out.with_file_name(format!(".{name}.partial.mp4"));
        let mut child = Command::new(encoder)
            .args([
                "-y",
                "-loglevel",
                "error",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
            ])
            .args(["-s", &format!("{width}x{height}"), "-r", &format!("{fps}")])
            .args(["-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p"])
            .args(["-movflags", "+faststart", "-f", "mp4"])
            .arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                RenderError::Encoder(if e.kind() == std::io::ErrorKind::NotFound {
                    format!(
                        "{} was not found: install ffmpeg (Debian/Ubuntu: apt-get install \
                         ffmpeg; `make setup` does it as root)",
                        encoder.display()
                    )
                } else {
                    format!("cannot start ffmpeg: {e}")
                })
            })?;
        Ok(Self {
            stdin: child.stdin.take(),
            child: Some(child),
            tmp,
            out: out.to_path_buf(),
            frame_bytes: width * height * 3,
            frames: 0,
        })
    }

    /// Appends one frame (RGB rows, top row first).
    pub fn write_frame(&mut self, rgb: &[u8]) -> Result<()> {
        if rgb.len() != self.frame_bytes {
            return Err(RenderError::Frame(format!(
                "a frame of {} bytes where {} were expected",
                rgb.len(),
                self.frame_bytes
            )));
        }
        let stdin = self.stdin.as_mut().expect("open until finish");
        stdin
            .write_all(rgb)
            .map_err(|e| RenderError::Encoder(format!("ffmpeg stopped taking frames: {e}")))?;
        self.frames += 1;
        Ok(())
    }

    /// Ends the stream, waits for the encoder and moves the file into place;
    /// returns the number of frames.
    pub fn finish(mut self) -> Result<usize> {
        drop(self.stdin.take());
        let child = self.child.take().expect("running until finish");
        let out = child
            .wait_with_output()
            .map_err(|e| RenderError::Encoder(format!("ffmpeg: {e}")))?;
        if !out.status.success() {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(RenderError::Encoder(format!(
                "ffmpeg failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            )));
        }
        std::fs::rename(&self.tmp, &self.out).map_err(|e| {
            RenderError::Encoder(format!("{}: cannot write: {e}", self.out.display()))
        })?;
        Ok(self.frames)
    }
}

impl Drop for Mp4Writer {
    fn drop(&mut self) {
        // Not finished (an error part-way): stop the encoder, remove its file.
        if let Some(mut child) = self.child.take() {
            drop(self.stdin.take());
            let _ = child.kill();
            let _ = child.wait();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// An animated GIF thumbnail of an MP4 (for reports: Markdown viewers
/// animate a GIF inline, not a video): its first `seconds` at `fps`,
/// `width` pixels wide, one palette for the clip; written beside `gif` and
/// renamed into place.
pub fn gif_thumbnail(mp4: &Path, gif: &Path, width: usize, fps: f64, seconds: f64) -> Result<()> {
    if !((16..=1920).contains(&width) && fps.is_finite() && (1.0..=30.0).contains(&fps)) {
        return Err(RenderError::Config {
            field: "thumbnail".into(),
            reason: format!("{width} px at {fps} frames/s is outside [16, 1920] px, [1, 30] /s"),
        });
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(RenderError::Config {
            field: "thumbnail".into(),
            reason: format!("{seconds} s is outside (0, inf)"),
        });
    }
    let name = gif
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = gif.with_file_name(format!(".{name}.partial.gif"));
    let filter = format!(
        // No dithering and a palette of what changes: the camera moves, so
        // every frame differs, and a dithered GIF is three times larger.
        "fps={fps},scale={width}:-2:flags=lanczos,split[a][b];\
         [a]palettegen=max_colors=64:stats_mode=diff[p];[b][p]paletteuse=dither=none"
    );
    let out = Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-t",
            &format!("{seconds}"),
            "-i",
        ])
        .arg(mp4)
        .args(["-vf", &filter, "-loop", "0", "-f", "gif"])
        .arg(&tmp)
        .output()
        .map_err(|e| RenderError::Encoder(format!("cannot start ffmpeg: {e}")))?;
    if !out.status.success() {
        let _ = std::fs::remove_file(&tmp);
        return Err(RenderError::Encoder(format!(
            "ffmpeg failed on {} ({}): {}",
            mp4.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    std::fs::rename(&tmp, gif)
        .map_err(|e| RenderError::Encoder(format!("{}: cannot write: {e}", gif.display())))
}
