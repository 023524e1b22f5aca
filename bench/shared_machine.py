#!/usr/bin/env python3
"""Training on a shared machine: `tacl train` with 1 and with T threads, on
an idle machine and beside a hog (H processes that keep one core busy each,
started just before the run and stopped after it: "one other H-thread job").
Prints each side's wall seconds, env steps/s (median of the timed
iterations' `perf.steps_per_s`) and the rollout's and the update's seconds
per iteration, so that a collapse shows where it happens. Rounds alternate
the sides' order; the medians of the rounds are printed last.

  python3 bench/shared_machine.py --tacl target/release/tacl \\
      --config configs/go2-flat-cpu.toml --iterations 8 --rounds 3

`--env KEY=VALUE` (repeatable) sets a variable for the training runs only
(for example GOMP_SPINCOUNT=0 or OMP_WAIT_POLICY=passive), to compare wait
policies with the same command.
"""
import argparse
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time


def spin():
    while True:
        pass


def run(a, threads, env):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "run")
        cmd = [a.tacl, "train", "--config", a.config, "--out", out, "--threads", str(threads),
               "--max-iterations", str(a.iterations), "--max-wall-s", "0"]
        t0 = time.monotonic()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       env=env)
        wall = time.monotonic() - t0
        lines = [json.loads(l) for l in open(os.path.join(out, "metrics.jsonl"))][a.warmup:]
        med = lambda k: statistics.median(l["perf"][k] for l in lines)
        return {"wall_s": wall, "steps_per_s": med("steps_per_s"),
                "collect_s": med("collect_s"), "learn_s": med("learn_s")}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tacl", default="target/release/tacl")
    p.add_argument("--config", default="configs/go2-flat-cpu.toml")
    p.add_argument("--threads", type=int, default=2, help="the many-thread side (T)")
    p.add_argument("--hog", type=int, default=2, help="busy processes beside the run (H)")
    p.add_argument("--iterations", type=int, default=8)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--env", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--json", help="write every round's figures here")
    a = p.parse_args()
    if a.iterations <= a.warmup:
        p.error(f"--iterations {a.iterations} must exceed --warmup {a.warmup}")
    env = dict(os.environ)
    for kv in a.env:
        k, sep, v = kv.partition("=")
        if not sep or not k:
            p.error(f"--env {kv!r}: expected KEY=VALUE")
        env[k] = v
    sides = [(t, h) for h in (False, True) for t in (1, a.threads)]
    name = lambda t, h: f"{t} thread{'s' if t > 1 else ''}, {'beside the hog' if h else 'idle'}"
    res = {name(*s): [] for s in sides}
    for r in range(a.rounds):
        for t, h in sides if r % 2 == 0 else list(reversed(sides)):
            hogs = [multiprocessing.Process(target=spin, daemon=True) for _ in range(a.hog if h else 0)]
            for q in hogs:
                q.start()
            try:
                fig = run(a, t, env)
            finally:
                for q in hogs:
                    q.terminate()
                    q.join()
            res[name(t, h)].append(fig)
            print(f"round {r + 1}: {name(t, h)}: {fig['wall_s']:.1f} s, "
                  f"{fig['steps_per_s']:.0f} env steps/s, collect {fig['collect_s']:.2f} s/it, "
                  f"learn {fig['learn_s']:.2f} s/it", flush=True)
    print(f"medians of {a.rounds} rounds ({a.iterations} iterations, {a.hog} hog processes"
          + (f", {' '.join(a.env)}" if a.env else "") + "):")
    for k, v in res.items():
        m = lambda f: statistics.median(x[f] for x in v)
        print(f"  {k}: {m('wall_s'):.1f} s, {m('steps_per_s'):.0f} env steps/s, "
              f"collect {m('collect_s'):.2f} s/it, learn {m('learn_s'):.2f} s/it")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"config": a.config, "iterations": a.iterations, "hog": a.hog,
                       "env": a.env, "rounds": res}, f, indent=1)


if __name__ == "__main__":
    sys.exit(main())
