"""What a residual's exploration alone does to a tracking baseline: episodes of the baseline with random residual
actions (tanh of N(0, σ²) per action, per env step: σ ≈ 0.09 is SAC's noise at its entropy target, 1 SB3's
default start), at several residual
scales, against the zero residual — the tracking error and, for `adaptive`, how far the parameter estimate moved.

    python scripts/residual_exploration.py                       # JointTracking-hard, the leaderboard's tuned adaptive
    python scripts/residual_exploration.py --scales 0.001,0.01,0.05 --std 0.3 --seeds 0-9

The gains default to the committed leaderboard report's tuned gains (docs/results/leaderboard/<env>.json). Seeds are
tuning seeds: nothing here is quoted as a benchmark figure.
"""

from __future__ import annotations

import argparse
import json
import os

import gymnasium as gym
import numpy as np

import robot_envs  # noqa: F401  (registers the envs)
from agents.evaluation import run_episode
from robot_envs.core.env_table import ENVS
from robot_envs.tools.cli_args import seed_list


def explore(env_key: str, controller: str, gains: dict, scale: float, std: float, seeds, rng_seed: int = 0) -> dict:
    """Median and worst RMS error, unstable count and the estimate's relative move over the seeds."""
    env = gym.make(ENVS[env_key].id, controller=controller, controller_kwargs=gains, residual_scale=scale,
                   disable_env_checker=True)
    rng = np.random.default_rng(rng_seed)
    errors, unstable, moved = [], 0, []
    try:
        for s in seeds:
            act = (lambda o: np.tanh(rng.normal(0.0, std, env.action_space.shape)).astype(np.float32)) if std > 0 else None
            episode = run_episode(env, act, s, env_key)
            errors.append(episode["rms_error"])
            unstable += bool(episode["unstable"])
            ctrl = env.unwrapped.controller
            if hasattr(ctrl, "pi_hat"):
                moved.append(float(np.linalg.norm(ctrl.pi_hat - ctrl.pi0) / np.linalg.norm(ctrl.pi0)))
    finally:
        env.close()
    return {"scale": scale, "std": std, "median_rms": float(np.median(errors)), "max_rms": float(np.max(errors)),
            "unstable": unstable, "episodes": len(errors), "estimate_moved": float(np.median(moved)) if moved else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="joint_hard")
    parser.add_argument("--controller", default="adaptive")
    parser.add_argument("--scales", default="0.001,0.003,0.01", help="residual_scale values, comma-separated")
    parser.add_argument("--std", type=float, default=1.0, help="std σ of the Gaussian before tanh (default 1: SB3's initial log-std 0; SAC at its entropy target for 7 actions: ≈ 0.09)")
    parser.add_argument("--seeds", default="0-9", help="a range of tuning seeds, e.g. 0-9")
    args = parser.parse_args()
    report = os.path.join("docs", "results", "leaderboard", f"{args.env}.json")
    gains = {}
    if os.path.exists(report):
        with open(report) as f:
            gains = json.load(f)["tune"]["gains"]
    seeds = list(seed_list(args.seeds))
    rows = [explore(args.env, args.controller, gains, 1.0, 0.0, seeds)]
    rows += [explore(args.env, args.controller, gains, float(s), args.std, seeds) for s in args.scales.split(",")]
    print(f"{args.env}, {args.controller} ({'gains of ' + report if gains else 'default gains'}), seeds {seeds[0]}–{seeds[-1]}")
    print("| residual | median RMS error (mrad) | worst (mrad) | unstable | π̂ moved, median (‖π̂ − π₀‖/‖π₀‖) |")
    print("|---|---|---|---|---|")
    for r in rows:
        what = "zero" if r["std"] == 0 else f"tanh N(0, {r['std']:g}²) × residual_scale {r['scale']:g}"
        moved = "–" if r["estimate_moved"] is None else f"{r['estimate_moved']:.3f}"
        print(f"| {what} | {r['median_rms'] * 1e3:.3f} | {r['max_rms'] * 1e3:.3f} | {r['unstable']}/{r['episodes']} | {moved} |")


if __name__ == "__main__":
    main()
