#!/usr/bin/env python3
"""Copies an unfinished `tacl experiment` folder into a small snapshot that a
later machine can resume from (copy it back, rerun the same command).

A study that takes longer than one machine session must survive the machine:
this keeps what resuming and the report need and drops what they do not.

Kept: experiment.toml, evals/, and for every run its config.toml,
metrics.jsonl, curriculum/, the newest checkpoint, and every checkpoint at
`eval_every_iterations` that still lacks an evaluation of some protocol.
Dropped: tb/ (a resumed run starts a new event file), report and figures (the
experiment rewrites them), checkpoints already evaluated, runs without a
checkpoint (they start over).

    python3 scripts/experiment-snapshot.py out/study docs/results/wip/study
"""

import shutil
import sys
import tomllib
from pathlib import Path


def protocols_and_every(exp: Path):
    path = exp / "experiment.toml"
    try:
        cfg = tomllib.loads(path.read_text())
        return cfg["protocols"], int(cfg["eval_every_iterations"])
    except (tomllib.TOMLDecodeError, KeyError, ValueError) as e:
        sys.exit(f"error: {path}: {e!r} (expected the experiment.toml that `tacl experiment` writes)")


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    exp, dst = Path(sys.argv[1]), Path(sys.argv[2])
    if not (exp / "experiment.toml").is_file():
        sys.exit(f"error: {exp}: not an experiment folder (no experiment.toml)")
    protocols, every = protocols_and_every(exp)
    tmp = dst.with_name(dst.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    shutil.copy2(exp / "experiment.toml", tmp / "experiment.toml")
    if (exp / "evals").is_dir():
        shutil.copytree(exp / "evals", tmp / "evals")
    for run in sorted((exp / "runs").glob("*")):
        ckpts = sorted(
            (int(c.name.split("_")[1]), c)
            for c in (run / "checkpoints").glob("ckpt_*")
            if (c / "state.json").is_file()
        )
        if not ckpts:
            # Nothing to resume from: the experiment starts such a run over.
            print(f"{run.name}: no checkpoint yet, left out")
            continue
        out = tmp / "runs" / run.name
        out.mkdir(parents=True)
        for f in ("config.toml", "metrics.jsonl"):
            if (run / f).is_file():
                shutil.copy2(run / f, out / f)
        if (run / "curriculum").is_dir():
            shutil.copytree(run / "curriculum", out / "curriculum")
        for i, (it, c) in enumerate(ckpts):
            pending = it % every == 0 and any(
                not (exp / "evals" / run.name / f"{p}-{it:08}.json").is_file() for p in protocols
            )
            if i == len(ckpts) - 1 or pending:
                shutil.copytree(c, out / "checkpoints" / c.name)
                print(f"{run.name}: checkpoint {it}{' (not yet evaluated)' if pending else ''}")
    shutil.rmtree(dst, ignore_errors=True)
    tmp.rename(dst)


if __name__ == "__main__":
    main()
