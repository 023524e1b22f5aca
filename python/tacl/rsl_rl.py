"""``tacl.Env`` as an rsl_rl ``VecEnv`` (rsl-rl-lib 5.x), so that rsl_rl's
``OnPolicyRunner`` trains the Go2 on any tacl task source.

Observation groups: ``policy`` is the teacher's actor input without its
history (proprioception, height scan, privileged explicit and latent
parts), ``critic`` the same; ``history`` the proprioceptive history.
Episode statistics (waypoint completion and return over the last
``episode_window`` episodes, as `tacl train` logs them) go to
``extras["log"]`` under ``/tacl/``; the task
source's own scalars (a curriculum's) too. A curriculum updates after every
rollout (``learn`` calls ``step`` ``num_steps_per_env`` times an iteration):
set ``steps_per_iteration`` to the runner's ``num_steps_per_env``.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from ._tacl import Env


class RslRlEnv(VecEnv):
    def __init__(
        self,
        config=None,
        run_dir=None,
        steps_per_iteration: int = 24,
        episode_window: int = 100,
        device="cpu",
    ):
        self.env = Env(config, run_dir)
        self.num_envs = self.env.num_envs
        self.num_actions = self.env.num_actions
        self.max_episode_length = self.env.max_episode_steps
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self.device = device
        self.cfg = {"tacl": self.env.config}
        lay = self.env.obs_layout
        self._actor_end = lay["history"][0]
        self._steps_per_iteration = steps_per_iteration
        self._steps = 0
        self.iteration = 0
        self.completion = deque(maxlen=episode_window)
        self.returns = deque(maxlen=episode_window)
        self.env_steps = 0
        self._obs = torch.from_numpy(self.env.observations)

    def _groups(self, obs: torch.Tensor) -> TensorDict:
        actor = obs[:, : self._actor_end]
        return TensorDict(
            {"policy": actor, "critic": actor, "history": obs[:, self._actor_end :]},
            batch_size=[self.num_envs],
            device=self.device,
        )

    def get_observations(self) -> TensorDict:
        # torch.from_numpy shares memory with tacl's buffer: clone so that the
        # learner's stored observations are not overwritten by the next step.
        return self._groups(self._obs.clone())

    def step(self, actions: torch.Tensor):
        a = actions.detach().to("cpu", torch.float32).numpy()
        obs, rew, dones, time_outs = self.env.step(a)
        self.env_steps += self.num_envs
        self.episode_length_buf += 1
        d = torch.from_numpy(dones.copy())
        self.episode_length_buf[d] = 0
        ep = self.env.finished_episodes()
        for c, r in zip(ep["waypoint_completion"], ep["episode_return"]):
            self.completion.append(float(c))
            self.returns.append(r)
        log = {}
        if self.completion:
            log["/tacl/waypoint_completion"] = float(np.mean(self.completion))
            log["/tacl/episode_return"] = float(np.mean(self.returns))
        self._steps += 1
        if self._steps % self._steps_per_iteration == 0:
            self.iteration += 1
            self.env.end_iteration(self.iteration)
            for k, v in self.env.task_scalars().items():
                log[f"/tacl/{k}"] = v
        extras = {"time_outs": torch.from_numpy(time_outs.copy()), "log": log}
        return (
            self._groups(torch.from_numpy(obs.copy())),
            torch.from_numpy(rew.copy()),
            d,
            extras,
        )
