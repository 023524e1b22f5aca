#!/usr/bin/env python3
"""Alternates `tacl bench train` between settings and reports each side's
median over the rounds (end-to-end env steps/s and seconds per phase), so that
a speedup is measured in one run against the settings it replaces.

Each --side is "LABEL: [VAR=VALUE ...] BINARY [tacl bench train arguments]";
the arguments after `--` are given to every side. Example (the OpenMP wait of
before against the program's default, same binary and configuration):

  python3 bench/train_speedup.py --rounds 3 --json docs/bench/train-flat.json \\
    --side "passive: OMP_WAIT_POLICY=PASSIVE target/release/tacl --config configs/go2-flat-cpu-noest.toml" \\
    --side "default: target/release/tacl --config configs/go2-flat-cpu-noest.toml" \\
    -- --iterations 20 --warmup 3
"""

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile

PHASES = ["rollout_s", "update_s", "curriculum_s", "other_s", "total_s"]


def parse_side(text):
    label, _, rest = text.partition(":")
    if not rest.strip():
        sys.exit(f"error: --side {text!r}: expected 'LABEL: [VAR=VALUE ...] BINARY [ARGS]'")
    words = shlex.split(rest)
    env = {}
    while words and "=" in words[0] and not words[0].startswith("-"):
        k, _, v = words.pop(0).partition("=")
        env[k] = v
    if not words:
        sys.exit(f"error: --side {text!r}: no binary")
    return {"label": label.strip(), "env": env, "cmd": words}


def run_once(side, common, json_path):
    env = dict(os.environ)
    env.update(side["env"])
    cmd = side["cmd"][:1] + ["bench", "train"] + side["cmd"][1:]
    cmd += ["--repeats", "1", "--json", json_path] + common
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"error: {side['label']}: {' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
    with open(json_path) as f:
        return json.load(f)["results"][0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--side", action="append", required=True, help="LABEL: [VAR=VALUE ...] BINARY [ARGS]")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of all sides (default 3)")
    ap.add_argument("--json", help="write every run and the medians here")
    ap.add_argument("common", nargs="*", help="arguments of every side's `tacl bench train`")
    a = ap.parse_args()
    if not 1 <= a.rounds <= 100:
        sys.exit(f"error: --rounds {a.rounds} is outside [1, 100]")
    sides = [parse_side(s) for s in a.side]
    runs = {s["label"]: [] for s in sides}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for s in sides:
                res = run_once(s, a.common, os.path.join(tmp, "bench.json"))
                runs[s["label"]].append(res)
                ph = res["seconds_per_iteration"]
                print(
                    f"round {r + 1} {s['label']:>12}: {res['env_steps_per_s']:8.0f} env steps/s  "
                    + "  ".join(f"{k[:-2]} {ph[k]:.3f}" for k in PHASES),
                    flush=True,
                )
    base = sides[0]["label"]
    summary = {}
    for s in sides:
        rs = runs[s["label"]]
        summary[s["label"]] = {
            "env_steps_per_s": statistics.median(x["env_steps_per_s"] for x in rs),
            "env_steps_per_s_runs": [x["env_steps_per_s"] for x in rs],
            "seconds_per_iteration": {
                k: statistics.median(x["seconds_per_iteration"][k] for x in rs) for k in PHASES
            },
            "sim_limit_policy_steps_per_s": statistics.median(x["sim_limit_policy_steps_per_s"] for x in rs),
        }
    print(f"\n| side | env steps/s (median of {a.rounds}) | x {base} | " + " | ".join(PHASES) + " |")
    print("|---|---|---|" + "---|" * len(PHASES))
    for s in sides:
        m = summary[s["label"]]
        ratio = m["env_steps_per_s"] / summary[base]["env_steps_per_s"]
        m["speedup"] = ratio
        print(
            f"| {s['label']} | {m['env_steps_per_s']:.0f} | {ratio:.2f} | "
            + " | ".join(f"{m['seconds_per_iteration'][k]:.3f}" for k in PHASES)
            + " |"
        )
    if a.json:
        out = {"sides": a.side, "common": a.common, "rounds": a.rounds, "summary": summary, "runs": runs}
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
