//! The symmetric proposals: a Gaussian move of one waypoint, or of the whole
//! trajectory, with a decaying scale.

use rand::Rng;

use super::McmcConfig;

/// One chain's proposal: the segments whose patches change (`lo..hi`) and
/// where their new patches start among the iteration's jobs. The segments to
/// score are `lo..hi` and, when it exists, `hi` (its previous patch and yaw
/// change).
#[derive(Clone, Copy)]
pub(super) struct Move {
    pub(super) lo: usize,
    pub(super) hi: usize,
    pub(super) job: usize,
}

/// A standard normal draw (Box-Muller, one of the pair).
pub(super) fn gauss(rng: &mut impl Rng) -> f32 {
    let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-12), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Writes the proposal for `w` into `out` and returns the range of segments
/// whose patches change. Every kind is symmetric (the reverse move has the
/// same density), so the MH ratio is the energy ratio alone.
pub(super) fn propose(
    w: &[[f32; 2]],
    out: &mut Vec<[f32; 2]>,
    cfg: &McmcConfig,
    sigma: f32,
    rot_std: f32,
    rng: &mut impl Rng,
) -> (usize, usize) {
    out.clear();
    out.extend_from_slice(w);
    let nseg = w.len() - 1;
    let u: f32 = rng.random();
    if u < cfg.translate_prob {
        let (dx, dy) = (sigma * gauss(rng), sigma * gauss(rng));
        for p in out.iter_mut() {
            p[0] += dx;
            p[1] += dy;
        }
        (0, nseg)
    } else if u < cfg.translate_prob + cfg.rotate_prob {
        let pivot = w[rng.random_range(0..w.len())];
        let a = rot_std * gauss(rng);
        let (sn, cs) = a.sin_cos();
        for p in out.iter_mut() {
            let (x, y) = (p[0] - pivot[0], p[1] - pivot[1]);
            *p = [pivot[0] + cs * x - sn * y, pivot[1] + sn * x + cs * y];
        }
        (0, nseg)
    } else {
        let k = rng.random_range(0..w.len());
        let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-12), rng.random());
        let r = sigma * (-2.0 * u1.ln()).sqrt();
        out[k][0] += r * (std::f32::consts::TAU * u2).cos();
        out[k][1] += r * (std::f32::consts::TAU * u2).sin();
        (k.saturating_sub(1), k.min(nseg - 1) + 1)
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn lengths(w: &[[f32; 2]]) -> Vec<f32> {
        w.windows(2)
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .collect()
    }

    #[test]
    fn whole_trajectory_moves_keep_the_shape_and_waypoint_moves_change_one_point() {
        let w = vec![[1.0, 1.0], [2.0, 1.5], [2.5, 2.7], [4.0, 3.0], [4.2, 4.5]];
        let mut out = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for (t, r, whole) in [(1.0, 0.0, true), (0.0, 1.0, true), (0.0, 0.0, false)] {
            let cfg = McmcConfig {
                translate_prob: t,
                rotate_prob: r,
                ..Default::default()
            };
            for _ in 0..50 {
                let (lo, hi) = propose(&w, &mut out, &cfg, 0.5, 0.5, &mut rng);
                let moved: Vec<usize> = (0..w.len()).filter(|&i| out[i] != w[i]).collect();
                if whole {
                    assert_eq!((lo, hi), (0, w.len() - 1));
                    for (a, b) in lengths(&w).iter().zip(lengths(&out)) {
                        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
                    }
                    assert!(moved.len() >= w.len() - 1, "{moved:?}");
                } else {
                    assert_eq!(moved.len(), 1, "{moved:?}");
                    let k = moved[0];
                    // The changed patches: the segments that end or start at k.
                    assert_eq!(lo, k.saturating_sub(1));
                    assert_eq!(hi, (k + 1).min(w.len() - 1));
                }
            }
        }
    }
}
