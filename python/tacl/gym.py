"""A Gymnasium vector environment over ``tacl.Env``.

Environments reset themselves in the step that ends them (Gymnasium's
``SAME_STEP`` autoreset): the observation returned for a finished
environment is its next episode's first. tacl does not keep the final
observation (legged_gym and rsl_rl bootstrap time-outs from the value of the
observation before the step, which the learner already has), so
``infos`` carries no ``final_obs``; it carries the step's finished episodes
and segment labels instead.
"""

from __future__ import annotations

import numpy as np
import gymnasium as gym
from gymnasium.vector import AutoresetMode

from ._tacl import Env


class VectorEnv(gym.vector.VectorEnv):
    """``config.runner.num_envs`` Go2 environments as one Gymnasium vector
    environment. ``config`` is what ``tacl.Env`` takes (None, a dict, TOML text
    or a path). Actions are the 12 joint targets, scaled, clipped to [-10, 10]
    by the space (the environment clips them as its configuration says)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, config=None, run_dir=None):
        self.env = Env(config, run_dir)
        self.num_envs = self.env.num_envs
        n_obs, n_act = self.env.num_obs, self.env.num_actions
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.single_action_space = gym.spaces.Box(-10.0, 10.0, (n_act,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._iteration = 0

    def reset(self, *, seed=None, options=None):
        """Restarts every environment. ``seed`` is not taken here: the
        configuration's ``seed`` fixes every draw (rebuild the environment to
        change it); ``options={"iteration": k}`` restarts as the runner does
        at iteration ``k``."""
        if seed is not None:
            raise ValueError(
                "seed: tacl environments are seeded by their configuration's `seed` field"
            )
        k = int((options or {}).get("iteration", 0))
        obs = self.env.reset(k)
        return obs, {}

    def step(self, actions):
        obs, rew, dones, time_outs = self.env.step(np.asarray(actions, dtype=np.float32))
        terminated = dones & ~time_outs
        infos = {
            "episodes": self.env.finished_episodes(),
            "segments": self.env.segment_outcomes(),
        }
        return obs, rew, terminated, time_outs.copy(), infos

    def end_iteration(self, iteration: int):
        """Call after each learner update: a curriculum task source updates
        here. Returns its update log or None."""
        return self.env.end_iteration(iteration)

    def close_extras(self, **kwargs):
        self.env = None
