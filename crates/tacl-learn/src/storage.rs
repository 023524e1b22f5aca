//! Rollout storage and the return computation (rsl_rl's `RolloutStorage`, as
//! Extreme Parkour uses it): plain `f32` arrays, one row per step, one column
//! per environment.

/// One PPO iteration's transitions: `steps x envs`.
#[derive(Clone, Debug)]
pub struct RolloutStorage {
    /// Steps per environment per iteration.
    pub steps: usize,
    /// Environments.
    pub envs: usize,
    /// Observation size.
    pub obs_dim: usize,
    /// Action size.
    pub act_dim: usize,
    /// Observations, `[step][env][obs_dim]`.
    pub obs: Vec<f32>,
    /// Actions taken, `[step][env][act_dim]`.
    pub actions: Vec<f32>,
    /// Rewards (time-out bootstrap already added), `[step][env]`.
    pub rewards: Vec<f32>,
    /// Episode ended after this step, `[step][env]`.
    pub dones: Vec<f32>,
    /// Value estimates at the step, `[step][env]`.
    pub values: Vec<f32>,
    /// Log-probabilities of the actions, `[step][env]`.
    pub log_probs: Vec<f32>,
    /// Action means, `[step][env][act_dim]`.
    pub mu: Vec<f32>,
    /// Action standard deviations, `[step][env][act_dim]`.
    pub sigma: Vec<f32>,
    /// Returns (GAE + value), filled by [`Self::compute_returns`].
    pub returns: Vec<f32>,
    /// Advantages, filled by [`Self::compute_returns`].
    pub advantages: Vec<f32>,
    step: usize,
}

/// What the runner records for one step of all environments.
pub struct Transition<'a> {
    /// Observations the actions were taken in, `envs x obs_dim`.
    pub obs: &'a [f32],
    /// Actions, `envs x act_dim`.
    pub actions: &'a [f32],
    /// Rewards received, `envs`.
    pub rewards: &'a [f32],
    /// Episode ended, `envs`.
    pub dones: &'a [bool],
    /// Of those, ended by a time-out (bootstrapped), `envs`.
    pub time_outs: &'a [bool],
    /// Values of `obs`, `envs`.
    pub values: &'a [f32],
    /// Log-probabilities of the actions, `envs`.
    pub log_probs: &'a [f32],
    /// Action means, `envs x act_dim`.
    pub mu: &'a [f32],
    /// Action standard deviations, `envs x act_dim`.
    pub sigma: &'a [f32],
}

impl RolloutStorage {
    /// Storage for `steps` steps of `envs` environments.
    pub fn new(steps: usize, envs: usize, obs_dim: usize, act_dim: usize) -> Self {
        let n = steps * envs;
        Self {
            steps,
            envs,
            obs_dim,
            act_dim,
            obs: vec![0.0; n * obs_dim],
            actions: vec![0.0; n * act_dim],
            rewards: vec![0.0; n],
            dones: vec![0.0; n],
            values: vec![0.0; n],
            log_probs: vec![0.0; n],
            mu: vec![0.0; n * act_dim],
            sigma: vec![0.0; n * act_dim],
            returns: vec![0.0; n],
            advantages: vec![0.0; n],
            step: 0,
        }
    }

    /// Transitions stored so far in this iteration.
    pub fn len(&self) -> usize {
        self.step
    }

    /// Whether nothing is stored yet.
    pub fn is_empty(&self) -> bool {
        self.step == 0
    }

    /// Starts a new iteration.
    pub fn clear(&mut self) {
        self.step = 0;
    }

    /// Appends one step. A time-out adds `gamma * V(s_t)` to its reward (the
    /// reference's bootstrap: the episode was cut, not ended).
    pub fn add(&mut self, t: &Transition, gamma: f32) {
        assert!(
            self.step < self.steps,
            "rollout storage is full ({} steps)",
            self.steps
        );
        let (e, k) = (self.envs, self.step);
        self.obs[k * e * self.obs_dim..(k + 1) * e * self.obs_dim].copy_from_slice(t.obs);
        self.actions[k * e * self.act_dim..(k + 1) * e * self.act_dim].copy_from_slice(t.actions);
        self.mu[k * e * self.act_dim..(k + 1) * e * self.act_dim].copy_from_slice(t.mu);
        self.sigma[k * e * self.act_dim..(k + 1) * e * self.act_dim].copy_from_slice(t.sigma);
        for i in 0..e {
            let j = k * e + i;
            self.rewards[j] = t.rewards[i]
                + if t.time_outs[i] {
                    gamma * t.values[i]
                } else {
                    0.0
                };
            self.dones[j] = t.dones[i] as u8 as f32;
            self.values[j] = t.values[i];
            self.log_probs[j] = t.log_probs[i];
        }
        self.step += 1;
    }

    /// Generalised advantage estimation with `last_values` = V(s_T).
    pub fn compute_returns(&mut self, last_values: &[f32], gamma: f32, lambda: f32) {
        let e = self.envs;
        for (i, &last) in last_values.iter().enumerate().take(e) {
            let mut adv = 0.0f32;
            for k in (0..self.steps).rev() {
                let j = k * e + i;
                let next_v = if k + 1 == self.steps {
                    last
                } else {
                    self.values[j + e]
                };
                let not_done = 1.0 - self.dones[j];
                let delta = self.rewards[j] + not_done * gamma * next_v - self.values[j];
                adv = delta + not_done * gamma * lambda * adv;
                self.returns[j] = adv + self.values[j];
                self.advantages[j] = adv;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_and_time_out_bootstrap_match_a_hand_computed_case() {
        // One env, 3 steps; the episode times out after step 1.
        let mut s = RolloutStorage::new(3, 1, 1, 1);
        let (gamma, lam) = (0.9f32, 0.8f32);
        let step = |s: &mut RolloutStorage, r: f32, v: f32, done: bool, to: bool| {
            s.add(
                &Transition {
                    obs: &[0.0],
                    actions: &[0.0],
                    rewards: &[r],
                    dones: &[done],
                    time_outs: &[to],
                    values: &[v],
                    log_probs: &[0.0],
                    mu: &[0.0],
                    sigma: &[1.0],
                },
                gamma,
            )
        };
        step(&mut s, 1.0, 0.5, false, false);
        step(&mut s, 2.0, 1.0, true, true);
        step(&mut s, 0.5, 2.0, false, false);
        s.compute_returns(&[3.0], gamma, lam);
        // Step 1's reward becomes 2 + 0.9 * 1.0 = 2.9.
        assert!((s.rewards[1] - 2.9).abs() < 1e-6);
        // delta2 = 0.5 + 0.9*3 - 2 = 1.2; A2 = 1.2
        // delta1 = 2.9 - 1.0 = 1.9 (done); A1 = 1.9
        // delta0 = 1 + 0.9*1.0 - 0.5 = 1.4; A0 = 1.4 + 0.9*0.8*1.9 = 2.768
        let want = [2.768f32, 1.9, 1.2];
        for (k, w) in want.iter().enumerate() {
            assert!(
                (s.advantages[k] - w).abs() < 1e-5,
                "A{k} = {}",
                s.advantages[k]
            );
            assert!((s.returns[k] - (w + s.values[k])).abs() < 1e-5, "R{k}");
        }
    }
}
