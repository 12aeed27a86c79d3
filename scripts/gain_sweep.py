"""A baseline's error against its closed-loop ω_n, on several envs or tiers, the same seeds: where gain alone buys
the error away (a static offset falls as 1/ω_n²) and where something bounds it (instability, an elastic joint).

    python scripts/gain_sweep.py --envs cartesian,cartesian_hard,cartesian_elastic --controller osc_pd_gravity \\
        --omega-n 12,20,30,46,70,100,150,220 --zeta 1.0 --seeds 0-2 --workers 2 --out docs/results/tiers/cartesian_gain_sweep.json
    python scripts/gain_sweep.py ... --gains '{"scaling": "axis"}'   # osc_pd_gravity's per-axis scaling
    python scripts/gain_sweep.py --envs cartesian --controller osc_pd_gravity --omega-n 30,70 --seeds 0 \
        --metric rms_orientation_error [--gains '{"scaling": "axis"}']      # the roll axis's chatter

Seeds are tuning seeds (this is an analysis of a tier's design, not a benchmark figure). Each cell is the mean over
the seeds of the env's metric (a tracking error; an unstable episode makes it inf). A line per finished cell; `--out`
keeps every episode.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robot_envs.tools.cli_args import seed_list  # noqa: E402


def _episode(job):
    import robot_envs  # noqa: F401
    from robot_envs.core.env_table import ENVS
    from robot_envs.tools.tune import run_episode

    env, controller, omega_n, zeta, seed, extra, metric = job
    spec = ENVS[env]
    metrics, _ = run_episode(spec, controller, {"omega_n": omega_n, "zeta": zeta, **extra}, {}, seed)
    value = float(metrics[metric or spec.metric.name]) if not metrics.get("unstable") else float("inf")
    return env, omega_n, seed, value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", required=True, help="comma-separated env-table keys (an env and its tiers)")
    parser.add_argument("--controller", required=True)
    parser.add_argument("--omega-n", required=True, help="comma-separated ω_n values (rad/s)")
    parser.add_argument("--zeta", type=float, default=1.0)
    parser.add_argument("--seeds", default="0-2")
    parser.add_argument("--gains", default="{}", help="more gains as a JSON object, e.g. '{\"scaling\": \"axis\"}'")
    parser.add_argument("--metric", help="an episode metric other than the env's (e.g. rms_orientation_error)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out")
    args = parser.parse_args(argv)

    import robot_envs  # noqa: F401
    from robot_envs.core.env_table import ENVS

    envs = args.envs.split(",")
    for env in envs:
        if env not in ENVS:
            parser.error(f"unknown env {env!r}; choose from {', '.join(ENVS)}")
        if ENVS[env].success:
            parser.error(f"{env} is judged by a success rate; this sweep is for a tracking error")
    omegas, seeds = [float(w) for w in args.omega_n.split(",")], list(seed_list(args.seeds))
    extra = json.loads(args.gains)
    jobs = [(env, args.controller, w, args.zeta, s, extra, args.metric) for env in envs for w in omegas for s in seeds]
    cells: dict = {}
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        for env, w, seed, value in pool.map(_episode, jobs):
            cells.setdefault((env, w), {})[seed] = value
            if len(cells[(env, w)]) == len(seeds):
                values = list(cells[(env, w)].values())
                unit = "" if args.metric else ENVS[env].metric.unit
                print(f"{env:20s} omega_n {w:7.1f}  mean {np.mean(values):.4g} {unit}  per seed {[f'{v:.3g}' for v in values]}", flush=True)
    print(f"\n{args.metric or ENVS[envs[0]].metric.name} ({'' if args.metric else ENVS[envs[0]].metric.unit}), mean over seeds {seeds[0]}–{seeds[-1]}, "
          f"{args.controller}, zeta {args.zeta}" + (f", {extra}" if extra else ""))
    print("| ω_n (rad/s) | " + " | ".join(envs) + " |")
    print("|---|" + "---|" * len(envs))
    for w in omegas:
        print(f"| {w:g} | " + " | ".join(f"{np.mean(list(cells[(env, w)].values())):.3g}" for env in envs) + " |")
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as f:
            json.dump({"controller": args.controller, "zeta": args.zeta, "gains": extra, "metric": args.metric, "seeds": seeds, "omega_n": omegas,
                       "cells": [{"env": env, "omega_n": w, "per_seed": {str(k): v for k, v in cells[(env, w)].items()}}
                                 for env in envs for w in omegas]}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
