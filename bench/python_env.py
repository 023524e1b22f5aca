"""Per-step overhead of the Python environment: `tacl.Env.step` from Python
against `tacl bench sim` (the same environments stepped from Rust), on the
same threads, interleaved, with uniform random actions in [-1, 1].

Both step the default Go2 on the default map-a with RandST tasks (the
configuration `tacl bench sim` uses). Prints JSON on stdout: policy steps/s
of each round and the medians.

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


def python_round(envs: int, threads: int, seconds: float) -> float:
    env = tacl.Env({"seed": 1, "map": {"preset": "map-a"}, "tasks": {"source": "randst"},
                    "runner": {"num_envs": envs, "num_threads": threads}})
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1, 1, (envs, 12)).astype(np.float32) for _ in range(16)]
    for k in range(20):  # warm-up
        env.step(actions[k % 16])
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(actions[steps % 16])
        steps += 1
    return steps * envs / (time.perf_counter() - t0)


def rust_round(tacl_bin: str, envs: int, threads: int, seconds: float) -> float:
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
    py, rs = [], []
    for _ in range(a.rounds):
        rs.append(rust_round(a.tacl, a.envs, a.threads, a.seconds))
        py.append(python_round(a.envs, a.threads, a.seconds))
    out = {
        "envs": a.envs,
        "threads": a.threads,
        "seconds": a.seconds,
        "rust_policy_steps_per_s": rs,
        "python_policy_steps_per_s": py,
        "rust_median": statistics.median(rs),
        "python_median": statistics.median(py),
        "python_over_rust": statistics.median(py) / statistics.median(rs),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
