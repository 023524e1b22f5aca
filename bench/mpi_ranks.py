#!/usr/bin/env python3
"""1 rank x T threads against R ranks x T/R threads (`mpirun`), same total
environments: end-to-end env steps/s of `tacl train` (median over the timed
iterations of each run, from metrics.jsonl) and the update's all-reduce
seconds per iteration (`perf.allreduce_s`). Rounds alternate the sides, as
the host's speed drifts; the medians of the rounds are printed.

  python3 bench/mpi_ranks.py --tacl target/release/tacl --config configs/go2-flat-cpu.toml \\
      --threads 2 --ranks 2 --iterations 8 --warmup 2 --rounds 3
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run(tacl, config, threads, ranks, iterations, warmup):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "run")
        cmd = [tacl, "train", "--config", config, "--out", out, "--threads", str(threads),
               "--max-iterations", str(iterations), "--max-wall-s", "0"]
        if ranks > 1:
            cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none",
                   "-np", str(ranks)] + cmd
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        lines = [json.loads(l) for l in open(os.path.join(out, "metrics.jsonl"))]
        timed = lines[warmup:]
        sps = statistics.median(l["perf"]["steps_per_s"] for l in timed)
        ar = [l["perf"].get("allreduce_s") for l in timed]
        ar = statistics.median(ar) if ar[0] is not None else None
        learn = statistics.median(l["perf"]["learn_s"] for l in timed)
        return sps, ar, learn


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--tacl", default="target/release/tacl")
    p.add_argument("--config", default="configs/go2-flat-cpu.toml")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--ranks", type=int, default=2)
    p.add_argument("--iterations", type=int, default=8)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    sides = {
        f"1 rank x {a.threads} threads": (1, a.threads),
        f"{a.ranks} ranks x {a.threads // a.ranks} threads": (a.ranks, max(1, a.threads // a.ranks)),
    }
    res = {k: [] for k in sides}
    for r in range(a.rounds):
        order = list(sides.items()) if r % 2 == 0 else list(reversed(sides.items()))
        for name, (ranks, threads) in order:
            sps, ar, learn = run(a.tacl, a.config, threads, ranks, a.iterations, a.warmup)
            res[name].append((sps, ar, learn))
            print(f"round {r + 1}: {name}: {sps:.0f} env steps/s, learn {learn:.3f} s/it"
                  + (f", all-reduce {ar * 1000:.1f} ms/it" if ar is not None else ""), flush=True)
    print("medians:")
    for name, v in res.items():
        sps = statistics.median(x[0] for x in v)
        learn = statistics.median(x[2] for x in v)
        ar = [x[1] for x in v if x[1] is not None]
        print(f"  {name}: {sps:.0f} env steps/s, learn {learn:.3f} s/it"
              + (f", all-reduce {statistics.median(ar) * 1000:.1f} ms/it" if ar else ""))


if __name__ == "__main__":
    sys.exit(main())
