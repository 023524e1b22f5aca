//! Extreme Parkour's depth-image pipeline after the render: crop, one noise
//! offset for the whole image, clip to [near, far], bicubic resize (PyTorch's
//! `interpolate(mode="bicubic", align_corners=False)`, A = -0.75, borders
//! clamped, no re-clip afterwards, as the reference), then
//! `(d - near) / (far - near) - 0.5`.

use super::DepthCameraConfig;

/// Cubic convolution weights of PyTorch's bicubic for fraction `t`.
fn cubic_weights(t: f32) -> [f32; 4] {
    const A: f32 = -0.75;
    let near = |x: f32| ((A + 2.0) * x - (A + 3.0)) * x * x + 1.0;
    let far = |x: f32| ((A * x - 5.0 * A) * x + 8.0 * A) * x - 4.0 * A;
    [far(t + 1.0), near(t), near(1.0 - t), far(2.0 - t)]
}

/// Source indices and weights of each output index along one axis.
pub(super) fn resize_taps(n_in: usize, n_out: usize) -> Vec<([usize; 4], [f32; 4])> {
    let scale = n_in as f32 / n_out as f32;
    (0..n_out)
        .map(|o| {
            let src = (o as f32 + 0.5) * scale - 0.5;
            let i0 = src.floor();
            let w = cubic_weights(src - i0);
            let idx = [-1, 0, 1, 2].map(|k| (i0 as isize + k).clamp(0, n_in as isize - 1) as usize);
            (idx, w)
        })
        .collect()
}

/// Scratch and taps of the pipeline, built once per camera.
#[derive(Clone, Debug)]
pub struct Pipeline {
    rows: Vec<([usize; 4], [f32; 4])>,
    cols: Vec<([usize; 4], [f32; 4])>,
    cropped: Vec<f32>,
    tmp: Vec<f32>,
}

impl Pipeline {
    /// The pipeline of `cfg`.
    pub fn new(cfg: &DepthCameraConfig) -> Self {
        let (ch, cw) = cfg.cropped_px();
        let [ow, oh] = cfg.output_px;
        Self {
            rows: resize_taps(ch, oh),
            cols: resize_taps(cw, ow),
            cropped: vec![0.0; ch * cw],
            tmp: vec![0.0; oh * cw],
        }
    }

    /// `raw` (height x width planar depths, m) to the normalised image
    /// `out` (output height x width), with `offset_m` added before the clip.
    pub fn run(&mut self, cfg: &DepthCameraConfig, raw: &[f32], offset_m: f32, out: &mut [f32]) {
        let w = cfg.width_px;
        let [top, _bottom, left, _right] = cfg.crop_px;
        let (ch, cw) = cfg.cropped_px();
        let (near, far) = (cfg.near_m, cfg.far_m);
        for r in 0..ch {
            let src = &raw[(top + r) * w + left..(top + r) * w + left + cw];
            for (d, &s) in self.cropped[r * cw..(r + 1) * cw].iter_mut().zip(src) {
                *d = (s + offset_m).clamp(near, far);
            }
        }
        let [ow, oh] = cfg.output_px;
        for (o, (idx, wt)) in self.rows.iter().enumerate() {
            for c in 0..cw {
                self.tmp[o * cw + c] = (0..4).map(|k| wt[k] * self.cropped[idx[k] * cw + c]).sum();
            }
        }
        let span = far - near;
        for r in 0..oh {
            for (o, (idx, wt)) in self.cols.iter().enumerate() {
                let v: f32 = (0..4).map(|k| wt[k] * self.tmp[r * cw + idx[k]]).sum();
                out[r * ow + o] = (v - near) / span - 0.5;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one_and_an_equal_size_is_the_identity() {
        for t in [0.0, 0.25, 0.5, 0.9] {
            let s: f32 = cubic_weights(t).iter().sum();
            assert!((s - 1.0).abs() < 1e-6);
        }
        for (o, (idx, w)) in resize_taps(58, 58).into_iter().enumerate() {
            let v: f32 = (0..4).map(|k| w[k] * idx[k] as f32).sum();
            assert!((v - o as f32).abs() < 1e-5);
        }
    }

    #[test]
    fn the_pipeline_crops_clips_and_normalises() {
        let cfg = DepthCameraConfig::default();
        let mut p = Pipeline::new(&cfg);
        // Constant 1 m everywhere: (1 - 0) / 2 - 0.5 = 0 after any resize.
        let raw = vec![1.0; cfg.width_px * cfg.height_px];
        let [ow, oh] = cfg.output_px;
        let mut out = vec![9.0; ow * oh];
        p.run(&cfg, &raw, 0.0, &mut out);
        assert!(out.iter().all(|v| v.abs() < 1e-6));
        // Beyond the far plane clips to +0.5; the cropped-off bottom rows
        // never show.
        let mut raw = vec![5.0; cfg.width_px * cfg.height_px];
        for v in raw[(cfg.height_px - 2) * cfg.width_px..].iter_mut() {
            *v = 0.0;
        }
        p.run(&cfg, &raw, 0.0, &mut out);
        assert!(out.iter().all(|v| (v - 0.5).abs() < 1e-6));
    }
}
