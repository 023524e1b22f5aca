"""The rsl_rl example's learning curve beside tacl's own PPO on the same
environments: waypoint completion of recent episodes against environment
steps. Reads tacl's metrics.jsonl (episode.waypoint_completion, over the
runner's episode window) and the example's curve.jsonl (the same window,
100 episodes); writes a PNG and prints the steps at which each first reaches
the given completions.

    .venv/bin/pip install matplotlib
    .venv/bin/python bench/python_curves.py --tacl runs/flat/metrics.jsonl \
        --rsl-rl out/rsl-rl-flat/curve.jsonl --out docs/learning/python-rsl-rl.png
"""

import argparse
import json
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path, steps_key, value):
    xs, ys, walls = [], [], []
    for line in pathlib.Path(path).read_text().splitlines():
        r = json.loads(line)
        v = value(r)
        if v is not None:
            xs.append(r[steps_key])
            ys.append(v)
            walls.append(r["wall_s"])
    return xs, ys, walls


def first(xs, ys, level):
    return next((x for x, y in zip(xs, ys) if y >= level), None)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tacl", required=True)
    p.add_argument("--rsl-rl", required=True)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    t = read(a.tacl, "env_steps", lambda r: (r.get("episode") or {}).get("waypoint_completion"))
    r = read(a.rsl_rl, "env_steps", lambda r: r["waypoint_completion"])
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    ax.plot([x / 1e6 for x in t[0]], [100 * y for y in t[1]], label="tacl PPO (Rust)")
    ax.plot([x / 1e6 for x in r[0]], [100 * y for y in r[1]], label="rsl_rl PPO on tacl.Env (Python)")
    ax.set_xlabel("environment steps (M)")
    ax.set_ylabel("waypoint completion, recent episodes (%)")
    ax.set_title("Go2 on flat ground, RandST trajectories, 256 environments")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.out)
    out = {"png": a.out}
    for name, (xs, ys, walls) in {"tacl": t, "rsl_rl": r}.items():
        out[name] = {
            "env_steps": xs[-1],
            "wall_s": walls[-1],
            "final_completion": ys[-1],
            "max_completion": max(ys),
            "steps_to": {str(l): first(xs, ys, l) for l in (0.2, 0.4, 0.6, 0.8)},
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
