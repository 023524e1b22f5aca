#!/usr/bin/env python3
"""Evaluates the checkpoints of a running `tacl experiment` beside its training.

The experiment evaluates a run's checkpoints only after the run is trained;
on a machine with a spare core this does it while the training goes on, so
the evaluations are done when the training is. It writes exactly the files the
experiment would (`evals/<run>/<protocol>-<iteration>.json`, with the
experiment's protocol sizes, `eval_envs` and `eval_seed`), so the experiment
then skips them.

    python3 scripts/eval-beside.py <experiment> [--tacl <binary>] [--threads 1] [--watch 60]

Without --watch it evaluates what is there and exits; with --watch N it looks
again every N seconds until killed. Only checkpoints at multiples of
`eval_every_iterations` are taken (the last one of a run is the
experiment's). Run it at low priority (`nice -n 19`) beside the training.
"""

import argparse
import subprocess
import sys
import time
import tomllib
from pathlib import Path


def load(exp: Path):
    path = exp / "experiment.toml"
    try:
        cfg = tomllib.loads(path.read_text())
        return (
            cfg["protocols"],
            int(cfg["eval_every_iterations"]),
            int(cfg["eval_envs"]),
            int(cfg["eval_seed"]),
            cfg.get("protocol", {}),
        )
    except (OSError, tomllib.TOMLDecodeError, KeyError, ValueError) as e:
        sys.exit(f"error: {path}: {e!r} (expected the experiment.toml that `tacl experiment` writes)")


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    sys.exit(f"error: [protocol] value {v!r} is not a number, string or list")


def pending(exp: Path, protocols, every):
    """(run, iteration, protocol) still lacking an evaluation, oldest first."""
    out = []
    for run in sorted((exp / "runs").glob("*")):
        for c in sorted((run / "checkpoints").glob("ckpt_*")):
            if not (c / "state.json").is_file():
                continue  # still being written
            it = int(c.name.split("_")[1])
            if it == 0 or it % every:
                continue
            for p in protocols:
                if not (exp / "evals" / run.name / f"{p}-{it:08}.json").is_file():
                    out.append((run, it, p))
    return sorted(out, key=lambda t: (t[1], t[0].name))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("experiment", type=Path)
    ap.add_argument("--tacl", default="target/release/tacl", help="the tacl binary")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--watch", type=float, default=0.0, help="look again every N seconds")
    a = ap.parse_args()
    exp = a.experiment
    if not (exp / "experiment.toml").is_file():
        sys.exit(f"error: {exp}: not an experiment folder (no experiment.toml)")
    protocols, every, envs, seed, sizes = load(exp)
    sizes_path = exp / "eval-beside-protocol.toml"
    sizes_path.write_text("".join(f"{k} = {toml_value(v)}\n" for k, v in sizes.items()))
    while True:
        for run, it, p in pending(exp, protocols, every):
            dst = exp / "evals" / run.name / f"{p}-{it:08}.json"
            dst.parent.mkdir(parents=True, exist_ok=True)
            cmd = [a.tacl, "eval", "--run", str(run), "--checkpoint", str(it), "--protocol", p,
                   "--json", str(dst), "--protocol-config", str(sizes_path), "--envs", str(envs),
                   "--threads", str(a.threads), "--seed", str(seed)]
            print(" ".join(cmd), flush=True)
            r = subprocess.run(cmd, stdout=subprocess.DEVNULL)
            if r.returncode != 0:
                sys.exit(f"error: {' '.join(cmd)} exited with {r.returncode}")
        if a.watch <= 0:
            return
        time.sleep(a.watch)


if __name__ == "__main__":
    main()
