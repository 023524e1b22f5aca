#!/usr/bin/env python3
"""Gathers the studies' summaries into docs/results/summary.json.

Each study is a `tacl experiment` output folder under docs/results/ with its
own summary.json (the headline protocol per method: success, Wilson 95 %
interval, trials, environment steps, wall time). This writes them side by side,
keyed by study, through a temporary file and a rename.

    python3 scripts/results-summary.py docs/results/study-map-a docs/results/study-map-hcl
"""

import json
import os
import sys


def study_name(folder):
    """The study's key: its folder's name, or the study's for a finished
    experiment kept under its snapshot name (`<study>/in-progress`)."""
    folder = os.path.normpath(folder)
    if os.path.basename(folder) == "in-progress":
        folder = os.path.dirname(folder)
    return os.path.basename(folder)


def main(folders):
    out = {"studies": {}}
    for f in folders:
        with open(os.path.join(f, "summary.json")) as fh:
            s = json.load(fh)
        out["studies"][study_name(f)] = s
    path = os.path.join(os.path.dirname(os.path.normpath(folders[0])), "summary.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(out, fh, indent=2)
        fh.write("\n")
    os.replace(tmp, path)
    print(path)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: results-summary.py <study folder>...")
    main(sys.argv[1:])
