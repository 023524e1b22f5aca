"""Per-step overhead of the Python environment: `tacl.Env.step` from Python
against the same environments stepped from Rust (`tacl rollout` without
`--out`: the same configuration, the same `Environment`, only the stepping
timed), on the same threads, interleaved, with uniform random actions in
[-1, 1]; and `tacl bench sim` (which also records every physics step's
torques for its bare-`mj_step` replay) for reference.

All step the default Go2 on the default map-a with RandST tasks. Prints JSON
on stdout: policy steps/s of each round and the medians.

    .venv/bin/python bench/python_env.py --envs 256 --threads 2 --seconds 10 --rounds 3
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import numpy as np

import tacl

ROOT = pathlib.Path(__file__).resolve().parent.parent


def config(envs: int, threads: int) -> str:
    return (
        'seed = 1\n[map]\npreset = "map-a"\n[tasks]\nsource = "randst"\n'
        f"[runner]\nnum_envs = {envs}\nnum_threads = {threads}\n"
    )


def python_round(envs: int, threads: int, seconds: float) -> float:
    env = tacl.Env(config(envs, threads))
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1, 1, (envs, 12)).astype(np.float32) for _ in range(16)]
    for k in range(20):  # warm-up
        env.step(actions[k % 16])
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(actions[steps % 16])
        steps += 1
    return steps * envs / (time.perf_counter() - t0)


def rollout_round(tacl_bin: str, envs: int, threads: int, steps: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        cfg = pathlib.Path(d) / "run.toml"
        cfg.write_text(config(envs, threads))
        r = subprocess.run(
            [tacl_bin, "rollout", "--config", str(cfg), "--steps", str(steps)],
            check=True, capture_output=True, text=True,
        )
        # "rollout: N steps of M environments, X policy steps/s (stepping only)"
        return float(r.stdout.split(", ")[1].split()[0])


def bench_sim_round(tacl_bin: str, envs: int, threads: int, seconds: float) -> float:
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d) / "sim.json"
        subprocess.run(
            [tacl_bin, "bench", "sim", "--envs", str(envs), "--threads", str(threads),
             "--seconds", str(seconds), "--json", str(out)],
            check=True, capture_output=True,
        )
        return json.loads(out.read_text())["results"][0]["policy_steps_per_s"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--tacl", default=str(ROOT / "target/release/tacl"))
    a = p.parse_args()
    py, rs, sim = [], [], []
    for _ in range(a.rounds):
        py.append(python_round(a.envs, a.threads, a.seconds))
        # About the same stepping time as the Python round.
        steps = max(20, int(py[-1] * a.seconds / a.envs))
        rs.append(rollout_round(a.tacl, a.envs, a.threads, steps))
        sim.append(bench_sim_round(a.tacl, a.envs, a.threads, a.seconds))
    med = statistics.median
    out = {
        "envs": a.envs,
        "threads": a.threads,
        "seconds": a.seconds,
        "python_policy_steps_per_s": py,
        "rust_rollout_policy_steps_per_s": rs,
        "bench_sim_policy_steps_per_s": sim,
        "python_median": med(py),
        "rust_rollout_median": med(rs),
        "bench_sim_median": med(sim),
        "python_over_rust_rollout": med(py) / med(rs),
        "python_step_overhead_us": 1e6 * a.envs * (1 / med(py) - 1 / med(rs)),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
