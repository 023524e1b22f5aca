"""Train the Go2 on flat ground with rsl_rl's PPO on the tacl environment.

    .venv/bin/pip install ./python rsl-rl-lib==5.5.1
    .venv/bin/python examples/rsl_rl_flat.py --iterations 250 --out out/rsl-rl-flat

`--seed S` seeds the environment (the configuration's `seed`) and torch;
`tacl bench learn --reference rsl_rl=DIR` reads DIR/seed-<S>/curve.jsonl of
runs made with `--out DIR/seed-<S>`.

The environment is `configs/go2-flat-cpu-noest.toml`'s (256 Go2s, RandST
trajectories on flat ground, 24 steps per environment an iteration: tacl's
own flat-ground run B of docs/learning.md), the learner rsl_rl's PPO with
tacl's PPO hyper-parameters and network sizes. Every iteration appends one
JSON line to <out>/curve.jsonl: env steps, wall seconds, and the waypoint
completion and return of the last 100 finished episodes (the figures tacl's
metrics.jsonl logs as episode.waypoint_completion and episode.return).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time
import tomllib

import torch

import tacl
from rsl_rl.runners import OnPolicyRunner
from tacl.rsl_rl import RslRlEnv

ROOT = pathlib.Path(__file__).resolve().parent.parent


def train_cfg(steps_per_env: int) -> dict:
    hidden = [256, 128, 64]
    return {
        "num_steps_per_env": steps_per_env,
        "save_interval": 10**9,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "multi_gpu": None,
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": 5,
            "num_mini_batches": 4,
            "clip_param": 0.2,
            "gamma": 0.99,
            "lam": 0.95,
            "value_loss_coef": 1.0,
            "entropy_coef": 0.01,
            "learning_rate": 2e-4,
            "max_grad_norm": 1.0,
            "schedule": "adaptive",
            "desired_kl": 0.01,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": hidden,
            "activation": "elu",
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 1.0},
        },
        "critic": {"class_name": "MLPModel", "hidden_dims": hidden, "activation": "elu"},
        "logger": "tensorboard",
    }


class CurveEnv(RslRlEnv):
    """Appends one curve line at the end of every iteration's rollout: the
    completion and return of the last finished episodes, which the update
    that follows does not change."""

    def __init__(self, cfg, curve, iterations, **kw):
        super().__init__(cfg, **kw)
        self.curve, self.iterations, self.t0 = curve, iterations, time.time()

    def step(self, actions):
        before = self.iteration
        out = super().step(actions)
        if self.iteration != before:
            c = sum(self.completion) / max(len(self.completion), 1)
            r = sum(self.returns) / max(len(self.returns), 1)
            rec = {
                "iteration": self.iteration,
                "env_steps": self.env_steps,
                "wall_s": time.time() - self.t0,
                "waypoint_completion": c,
                "return": r,
            }
            self.curve.write(json.dumps(rec) + "\n")
            self.curve.flush()
            it = self.iteration
            if it % 10 == 0 or it == self.iterations:
                print(
                    f"iteration {it}/{self.iterations}  {self.env_steps} env steps  "
                    f"completion {100 * c:.1f} %  return {r:.2f}  wall {rec['wall_s']:.0f} s",
                    flush=True,
                )
        return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=pathlib.Path, default=ROOT / "configs/go2-flat-cpu-noest.toml")
    p.add_argument("--iterations", type=int, default=250)
    p.add_argument("--out", type=pathlib.Path, default=ROOT / "out/rsl-rl-flat")
    p.add_argument("--threads", type=int, default=2, help="torch's and the environment's threads")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    cfg = tomllib.loads(args.config.read_text())
    cfg["seed"] = args.seed
    # One count for both pools, as `tacl train --threads` sets it.
    cfg.setdefault("runner", {})["num_threads"] = args.threads
    with open(args.out / "curve.jsonl", "w") as f:
        env = CurveEnv(cfg, f, args.iterations, run_dir=args.out / "tasks", steps_per_iteration=24)
        runner = OnPolicyRunner(env, train_cfg(24), log_dir=str(args.out / "tb"), device="cpu")
        # One call for the whole run: rsl_rl's logger then counts iterations
        # (a call per iteration would start its TensorBoard steps at 0 each time).
        runner.learn(num_learning_iterations=args.iterations)
    torch.save(runner.alg.actor.state_dict(), args.out / "actor.pt")


if __name__ == "__main__":
    main()
