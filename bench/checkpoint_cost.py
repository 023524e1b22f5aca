#!/usr/bin/env python3
"""A training checkpoint's size and write time, with the environments' state
(every run since checkpoints keep it) and without (a run begun before, which
restarts its environments at every checkpoint instead).

  python3 bench/checkpoint_cost.py --tacl target/release/tacl \\
      --config configs/go2-flat-cpu-noest.toml --iterations 12

Both sides save at every iteration. The "without" side is the same run
resumed from a checkpoint whose env/ folder was removed, which is how tacl
treats a checkpoint of an older run. The write time is the wall time between
two metrics lines less the iteration itself (the checkpoint is written after
an iteration's line and before the next iteration starts); the first two
intervals are left out (warm-up).
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile


def tree_bytes(path):
    return sum(os.path.getsize(os.path.join(r, f)) for r, _, fs in os.walk(path) for f in fs)


def measure(run, iterations):
    lines = [json.loads(l) for l in open(os.path.join(run, "metrics.jsonl"))]
    steps = lines[1]["env_steps"] - lines[0]["env_steps"]
    write_s = [
        (lines[i]["wall_s"] - lines[i - 1]["wall_s"]) - steps / lines[i]["perf"]["steps_per_s"]
        for i in range(3, len(lines))
    ]
    ckpt = os.path.join(run, "checkpoints", f"ckpt_{iterations:08d}")
    env = os.path.join(ckpt, "env")
    return {
        "checkpoint_mb": tree_bytes(ckpt) / 1e6,
        "env_state_mb": tree_bytes(env) / 1e6 if os.path.isdir(env) else 0.0,
        "write_ms_median": 1000 * statistics.median(write_s),
        "write_ms_min": 1000 * min(write_s),
        "write_ms_max": 1000 * max(write_s),
        "writes": len(write_s),
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--tacl", default="target/release/tacl")
    p.add_argument("--config", default="configs/go2-flat-cpu-noest.toml")
    p.add_argument("--iterations", type=int, default=12)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", help="write the figures here")
    a = p.parse_args()
    if a.iterations < 6:
        sys.exit("--iterations: at least 6 (two warm-up intervals, then the timed ones)")
    with tempfile.TemporaryDirectory() as d:
        with open(a.config) as f:
            text = f.read()
        cfg = os.path.join(d, "every.toml")
        with open(cfg, "w") as f:
            # The configuration's own table, saving at every iteration.
            f.write(text.replace("[runner]", "[runner]\nsave_interval = 1", 1)
                    if "save_interval" not in text else
                    "\n".join("save_interval = 1" if l.startswith("save_interval") else l
                              for l in text.splitlines()))
        base = [a.tacl, "train", "--threads", str(a.threads)]
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "check": True}
        new, old = os.path.join(d, "with-env"), os.path.join(d, "without-env")
        subprocess.run(base + ["--config", cfg, "--out", new,
                               "--max-iterations", str(a.iterations)], **quiet)
        subprocess.run(base + ["--config", cfg, "--out", old, "--max-iterations", "2"], **quiet)
        shutil.rmtree(os.path.join(old, "checkpoints", "ckpt_00000002", "env"))
        subprocess.run([a.tacl, "train", "--resume", "--out", old,
                        "--max-iterations", str(a.iterations)], **quiet)
        res = {"with environment state": measure(new, a.iterations),
               "without (older runs)": measure(old, a.iterations)}
    for name, r in res.items():
        print(f"{name}: checkpoint {r['checkpoint_mb']:.2f} MB (environment state "
              f"{r['env_state_mb']:.2f} MB), write {r['write_ms_median']:.0f} ms median of "
              f"{r['writes']} ({r['write_ms_min']:.0f}-{r['write_ms_max']:.0f})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    sys.exit(main())
