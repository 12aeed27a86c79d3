"""How much faster can `ibvs_mean` converge in the residual bar's case than at its tuned gain? The same law at
larger constant gains λ (the default's per-frame cap λ·dt ≤ 0.4 lifted by passing the gain; the law needs
λ·dt < 1, so λ < 25 s⁻¹ at 25 Hz), every other setting the env's: eye_in_hand, medium, 10 % focal and 2° hand–eye
error, image features, the twist bounded at 0.25 m/s and 1 rad/s.

    python scripts/visual_gain_ceiling.py [--seeds 100-199] [--gains 10,15,20,24]

Prints per gain the success rate and the mean frames to converge (a failure counted at the episode's length),
and the paired difference to λ = the first gain; writes runs/visual_gain_ceiling/results.json. It bounds what a
residual on the twist can gain by speed alone: the twist is at its bound for most of an episode.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

CASE = {"mount": "eye_in_hand", "difficulty": "medium", "focal_error": 0.1, "extrinsic_rotation_error": 2.0}


def frames_to_converge(gain: float, seeds, features: str) -> list[tuple[bool, int]]:
    import gymnasium

    import robot_envs  # noqa: F401

    env = gymnasium.make("robot_envs/VisualServo-v0", controller="ibvs_mean", controller_kwargs={"gain": gain},
                         features=features, **CASE)
    out = []
    try:
        for seed in seeds:
            env.reset(seed=seed)
            n = 0
            while True:
                _, _, terminated, truncated, info = env.step(np.zeros(6, np.float32))
                n += 1
                if terminated or truncated:
                    break
            out.append((bool(info["is_success"]), n if info["is_success"] else env.unwrapped.episode_steps))
    finally:
        env.close()
    return out


def main(argv=None) -> int:
    from robot_envs.evaluation import grid

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default="100-199")
    parser.add_argument("--gains", default="10,15,20,24")
    parser.add_argument("--features", default="image", choices=("image", "exact"))
    parser.add_argument("--out", default="runs/visual_gain_ceiling")
    args = parser.parse_args(argv)
    lo, hi = map(int, args.seeds.split("-"))
    seeds = list(range(lo, hi + 1))
    gains = [float(g) for g in args.gains.split(",")]
    results, first = [], None
    for gain in gains:
        runs = frames_to_converge(gain, seeds, args.features)
        frames = np.array([n for _, n in runs], float)
        first = frames if first is None else first
        mean, ci = grid.mean_ci(frames)
        diff, diff_ci = grid.mean_ci(frames - first)
        results.append({"gain": gain, "successes": sum(s for s, _ in runs), "episodes": len(runs), "frames": mean, "frames_ci95": ci,
                        "paired_difference": diff, "paired_difference_ci95": diff_ci})
        print(f"λ = {gain:g} s⁻¹: {results[-1]['successes']}/{len(runs)} converged, {mean:.2f} ± {ci:.2f} frames; "
              f"paired against λ = {gains[0]:g}: {diff:+.2f} ± {diff_ci:.2f}", flush=True)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"case": CASE, "features": args.features, "seeds": seeds, "results": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
