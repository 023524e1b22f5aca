#!/usr/bin/env python3
"""Compares two trees written by scripts/same-behaviour.sh, leaving out timings.

JSON (and JSON lines) are compared as values without the keys that hold a
time or a rate (wall_s, seconds, *_seconds, *_per_s, collect_s, learn_s);
TOML files as values (a table's key order is not behaviour); other text files
with every "<number> s", "<number> steps/s" and "ETA h:mm:ss" masked;
everything else byte for byte. Prints one line per file and a verdict; exit 1 on any
difference."""
import json
import re
import sys
import tomllib
from pathlib import Path

TIMING = {"wall_s", "seconds", "collect_s", "learn_s", "perf", "sampler_seconds_runs"}
SKIP = {"MUJOCO_LOG.TXT"}


def timing(key):
    return key in TIMING or key.endswith("_seconds") or key.endswith("_per_s")


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not timing(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


MASKS = [
    (re.compile(r"-?[0-9][0-9.]* s\b"), "<t> s"),
    (re.compile(r"[0-9][0-9.]* steps/s"), "<r> steps/s"),
    (re.compile(r"ETA [0-9]+:[0-9]{2}:[0-9]{2}"), "ETA <t>"),
]


def text(p):
    t = p.read_text(errors="replace")
    for r, s in MASKS:
        t = r.sub(s, t)
    return t


def load(p):
    if p.suffix == ".json":
        return strip(json.loads(p.read_text()))
    if p.suffix == ".jsonl":
        return [strip(json.loads(l)) for l in p.read_text().splitlines() if l.strip()]
    if p.suffix == ".toml":
        return tomllib.loads(p.read_text())
    if p.suffix in (".txt", ".md", ".log"):
        return text(p)
    return p.read_bytes()


def main(a, b):
    a, b = Path(a), Path(b)
    fa = {p.relative_to(a) for p in a.rglob("*") if p.is_file() and p.name not in SKIP}
    fb = {p.relative_to(b) for p in b.rglob("*") if p.is_file() and p.name not in SKIP}
    bad = 0
    for p in sorted(fa ^ fb):
        print(f"only in {'first' if p in fa else 'second'}: {p}")
        bad += 1
    same = 0
    for p in sorted(fa & fb):
        if load(a / p) == load(b / p):
            same += 1
        else:
            print(f"differs: {p}")
            bad += 1
    print(f"{same} files equal, {bad} differ or are missing")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: compare.py DIR_A DIR_B")
    sys.exit(main(sys.argv[1], sys.argv[2]))
