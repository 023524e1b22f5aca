#!/usr/bin/env python3
"""tacl's environment side by side with a peer: EnvPool's C++ batched port of
MuJoCo Playground's Go1 joystick task on a height field
(`Go1JoystickRoughTerrain-v1`, 5 physics steps per policy step, feet-only
collisions), against `tacl bench sim` on the same threads and environment
count, random actions, interleaved in rounds. tacl runs twice per round: with
its default contacts (every robot geom against the terrain) and with
`[physics] terrain_contacts = "feet"`, the closest our configuration comes to
EnvPool's.

EnvPool needs its own Python environment (it pulls gymnasium, dm-env and its
MuJoCo assets):

  python3 -m venv .venv-envpool && .venv-envpool/bin/pip install envpool==1.2.5
  python3 bench/envpool_vs_tacl.py --envpool-python .venv-envpool/bin/python \\
      --envs 256 --threads 2 --seconds 10 --rounds 3 --json docs/bench/envpool.json
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

TASK = "Go1JoystickRoughTerrain-v1"

# Runs inside EnvPool's Python: steps the pool with uniform random actions for
# about `seconds` after a warm-up and prints policy steps/s as JSON.
ENVPOOL_SIDE = r"""
import json, sys, time
import numpy as np
import envpool
task, envs, threads, seconds, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
spec = envpool.make_spec(task).config
substeps = round(spec.ctrl_dt / spec.sim_dt)
env = envpool.make(task, env_type="gymnasium", num_envs=envs, batch_size=envs, num_threads=threads, seed=seed)
space = env.action_space
rng = np.random.default_rng(seed)
lo, hi = np.broadcast_to(space.low, space.shape), np.broadcast_to(space.high, space.shape)
env.reset()
def actions():
    return rng.uniform(lo, hi, size=(envs,) + space.shape).astype(space.dtype)
for _ in range(20):
    env.step(actions())
steps, t0 = 0, time.perf_counter()
while time.perf_counter() - t0 < seconds:
    env.step(actions())
    steps += envs
dt = time.perf_counter() - t0
print(json.dumps({"policy_steps_per_s": steps / dt, "seconds": dt, "action_dim": int(np.prod(space.shape)), "physics_per_policy_step": substeps}))
"""


def envpool_run(py, envs, threads, seconds, seed):
    p = subprocess.run(
        [py, "-c", ENVPOOL_SIDE, TASK, str(envs), str(threads), str(seconds), str(seed)],
        capture_output=True,
        text=True,
    )
    if p.returncode != 0:
        sys.exit(f"error: EnvPool side failed ({py}):\n{p.stderr[-2000:]}")
    r = json.loads(p.stdout.strip().splitlines()[-1])
    # The task's own ctrl_dt / sim_dt (0.02 / 0.004 s: 5 physics steps per policy step).
    r["physics_steps_per_s"] = r["policy_steps_per_s"] * r["physics_per_policy_step"]
    return r


def tacl_run(tacl, envs, threads, seconds, seed, config, tmp):
    out = os.path.join(tmp, "sim.json")
    cmd = [tacl, "bench", "sim", "--envs", str(envs), "--threads", str(threads)]
    cmd += ["--seconds", str(seconds), "--seed", str(seed), "--json", out]
    if config:
        cmd += ["--config", config]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"error: {' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
    with open(out) as f:
        return json.load(f)["results"][0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envpool-python", default=".venv-envpool/bin/python")
    ap.add_argument("--tacl", default="target/release/tacl")
    ap.add_argument("--envs", type=int, default=256)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json")
    a = ap.parse_args()
    for name, v, lo, hi in [("--envs", a.envs, 1, 65536), ("--threads", a.threads, 1, 1024), ("--rounds", a.rounds, 1, 100)]:
        if not lo <= v <= hi:
            sys.exit(f"error: {name} {v} is outside [{lo}, {hi}]")
    if not 0 < a.seconds <= 3600:
        sys.exit(f"error: --seconds {a.seconds} is outside (0, 3600]")
    if not os.access(a.envpool_python, os.X_OK):
        sys.exit(f"error: --envpool-python {a.envpool_python} is not an executable (see this script's header)")
    sides = ["envpool", "tacl", "tacl-feet"]
    runs = {s: [] for s in sides}
    with tempfile.TemporaryDirectory() as tmp:
        feet = os.path.join(tmp, "feet.toml")
        with open(feet, "w") as f:
            f.write('[physics]\nterrain_contacts = "feet"\n')
        for r in range(a.rounds):
            for s in sides:
                if s == "envpool":
                    res = envpool_run(a.envpool_python, a.envs, a.threads, a.seconds, a.seed)
                else:
                    res = tacl_run(a.tacl, a.envs, a.threads, a.seconds, a.seed, feet if s == "tacl-feet" else None, tmp)
                runs[s].append(res)
                print(
                    f"round {r + 1} {s:>10}: {res['policy_steps_per_s']:8.0f} policy steps/s  "
                    f"{res['physics_steps_per_s']:8.0f} physics steps/s",
                    flush=True,
                )
    summary = {
        s: {
            k: statistics.median(x[k] for x in runs[s])
            for k in ["policy_steps_per_s", "physics_steps_per_s"]
        }
        for s in sides
    }
    desc = {
        "envpool": f"EnvPool 1.2.5 {TASK} (Go1, feet-only collisions, 5 physics steps per policy step)",
        "tacl": "tacl bench sim (Go2 on map-a, every robot geom collides, 4 physics steps per policy step)",
        "tacl-feet": 'tacl bench sim, [physics] terrain_contacts = "feet"',
    }
    print(f"\n{a.envs} environments, {a.threads} threads, {a.seconds} s per run, {a.rounds} rounds interleaved\n")
    print("| side | policy steps/s (runs) | median | physics steps/s (median) |")
    print("|---|---|---|---|")
    for s in sides:
        pr = ", ".join(f"{x['policy_steps_per_s']:.0f}" for x in runs[s])
        m = summary[s]
        print(f"| {desc[s]} | {pr} | {m['policy_steps_per_s']:.0f} | {m['physics_steps_per_s']:.0f} |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"args": vars(a), "summary": summary, "runs": runs}, f, indent=1)


if __name__ == "__main__":
    main()
