//! The clipped surrogate and the clipped value loss of one minibatch.

use tch::{Kind, Tensor};

/// What the losses of one minibatch read (all of shape `[n]`).
#[derive(Clone, Copy)]
pub struct LossBatch<'a> {
    /// Log-probabilities under the current policy.
    pub log_prob: &'a Tensor,
    /// Log-probabilities at rollout time.
    pub old_log_prob: &'a Tensor,
    /// Normalised advantages.
    pub advantages: &'a Tensor,
    /// Current values.
    pub values: &'a Tensor,
    /// Values at rollout time.
    pub old_values: &'a Tensor,
    /// Returns.
    pub returns: &'a Tensor,
}

/// The clipped PPO losses of one minibatch (means over the batch):
/// `max(-A r, -A clip(r, 1 - c, 1 + c))` with `r = exp(logp - logp_old)`, and
/// the value loss `max((V - R)^2, (V_old + clip(V - V_old, -c, c) - R)^2)`
/// (or the plain `(V - R)^2`).
pub fn clipped_losses(b: &LossBatch, clip: f64, clipped_value: bool) -> (Tensor, Tensor) {
    let LossBatch {
        log_prob,
        old_log_prob,
        advantages,
        values,
        old_values,
        returns,
    } = *b;
    let ratio = (log_prob - old_log_prob).exp();
    let surrogate = -advantages * &ratio;
    let surrogate_clipped = -advantages * ratio.clamp(1.0 - clip, 1.0 + clip);
    let surrogate_loss = surrogate.max_other(&surrogate_clipped).mean(Kind::Float);
    let value_loss = if clipped_value {
        let v_clipped = old_values + (values - old_values).clamp(-clip, clip);
        let a = (values - returns).square();
        let b = (v_clipped - returns).square();
        a.max_other(&b).mean(Kind::Float)
    } else {
        (values - returns).square().mean(Kind::Float)
    };
    (surrogate_loss, value_loss)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(v: &[f32]) -> Tensor {
        Tensor::from_slice(v)
    }

    fn losses(
        lp: &[f32],
        adv: &[f32],
        v: &[f32],
        ov: &[f32],
        r: &[f32],
        clipped: bool,
    ) -> (f64, f64) {
        let (lp, old, adv, v, ov, r) = (t(lp), t(&vec![0.0; lp.len()]), t(adv), t(v), t(ov), t(r));
        let b = LossBatch {
            log_prob: &lp,
            old_log_prob: &old,
            advantages: &adv,
            values: &v,
            old_values: &ov,
            returns: &r,
        };
        let (s, vl) = clipped_losses(&b, 0.2, clipped);
        (s.double_value(&[]), vl.double_value(&[]))
    }

    #[test]
    fn clipped_losses_on_a_known_batch() {
        // Ratios e^0.5 = 1.6487 (clipped to 1.2 for A > 0, kept for A < 0),
        // e^-0.5 = 0.6065 (clipped to 0.8 for A < 0), 1.
        let (s, _) = losses(
            &[0.5, -0.5, 0.0, 0.5],
            &[1.0, -1.0, 2.0, -1.0],
            &[0.0; 4],
            &[0.0; 4],
            &[0.0; 4],
            true,
        );
        let want = (-1.2 + 0.8 - 2.0 + 0.5f64.exp()) / 4.0;
        assert!((s - want).abs() < 1e-5, "{s}");
        // V 1.0, V_old 0.5, R 0 -> clipped V 0.7: max(1, 0.49) = 1;
        // V 0.0, V_old 0.5, R 1 -> clipped 0.3: max(1, 0.49) = 1;
        // V 0.6, V_old 0.5, R 0.6 -> 0 either way.
        let (_, v) = losses(
            &[0.0; 3],
            &[0.0; 3],
            &[1.0, 0.0, 0.6],
            &[0.5; 3],
            &[0.0, 1.0, 0.6],
            true,
        );
        assert!((v - 2.0 / 3.0).abs() < 1e-5, "{v}");
        // Clipping raises the loss: V 0.9, V_old 0, R 0.5: 0.16 vs 0.09 -> 0.16;
        // V -0.1, V_old 0.5, R -0.1: 0 vs (0.3 + 0.1)^2 = 0.16.
        let (_, v) = losses(
            &[0.0; 2],
            &[0.0; 2],
            &[0.9, -0.1],
            &[0.0, 0.5],
            &[0.5, -0.1],
            true,
        );
        assert!((v - 0.16).abs() < 1e-5, "{v}");
        let (_, v) = losses(
            &[0.0; 2],
            &[0.0; 2],
            &[0.9, -0.1],
            &[0.0, 0.5],
            &[0.5, -0.1],
            false,
        );
        assert!((v - 0.08).abs() < 1e-5, "{v}");
    }
}
