"""PegInHole success rates for the benchmark page (docs/benchmark.md): one env configuration, a few controllers,
a range of seeds, zero residual; prints successes with the 95 % Wilson interval and the outcomes, and writes the
episodes to --out (JSON).

    python scripts/peg_benchmark.py --strategy twist --clearance 0.1 --exact --seeds 100-149
    python scripts/peg_benchmark.py --tier hard --seeds 0-49 --controllers impedance hybrid

--tier takes robot_envs.tasks.tiers.PEG_TIERS' kwargs (its clearance, noise and strategy unless given here);
--set adds env kwargs as JSON ('{"friction": 0.5}'). Tuning seeds are 0–49, evaluation seeds 100–149
(robot_envs.core.seeds); the script says which it ran.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robot_envs.core.seeds import PEG_EVALUATION_SEEDS, PEG_TUNING_SEEDS  # noqa: E402
from robot_envs.tools.evaluation.grid import wilson_ci  # noqa: E402


def seeds_from(text: str) -> list[int]:
    """'0-49' → 0, …, 49; '100,103' → 100, 103."""
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def run(job) -> dict:
    import gymnasium as gym

    import robot_envs  # noqa: F401

    controller, seed, kwargs = job
    start = time.perf_counter()
    env = gym.make("robot_envs/PegInHole-v0", controller=controller, disable_env_checker=True, **kwargs)
    try:
        env.reset(seed=seed)
        zero = np.zeros(env.action_space.shape, np.float32)
        while True:
            _, _, terminated, truncated, info = env.step(zero)
            if terminated or truncated:
                break
    finally:
        env.close()
    outcome = ("inserted" if info["is_success"] else "force_limit" if info["force_limit_exceeded"]
               else "unstable" if info["unstable"] else "time_up")
    return {"controller": controller, "seed": seed, "success": bool(info["is_success"]), "outcome": outcome,
            "phase": info["phase"], "time": float(info["time"]), "max_force": float(info["max_force"]),
            "depth": float(info["insertion_depth"]), "seconds": time.perf_counter() - start}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", nargs="+", default=["impedance"])
    parser.add_argument("--tier", default=None, help="a key of robot_envs.tasks.tiers.PEG_TIERS")
    parser.add_argument("--strategy", default=None, help="legacy or twist (robot_envs.tasks.insertion; default: the tier's, else the env's)")
    parser.add_argument("--clearance", type=float, default=None, help="total clearance (mm)")
    parser.add_argument("--exact", action="store_true", help="the hole's pose known (σ 0)")
    parser.add_argument("--set", default="{}", help="more env kwargs, JSON")
    parser.add_argument("--seeds", default="0-49")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    kwargs = {}
    if args.tier is not None:
        from robot_envs.tasks.tiers import PEG_TIERS

        if args.tier not in PEG_TIERS:
            parser.error(f"unknown tier '{args.tier}'; choose one of: {', '.join(PEG_TIERS)}")
        kwargs.update(PEG_TIERS[args.tier])
    if args.strategy is not None:
        kwargs["strategy"] = args.strategy
    if args.clearance is not None:
        kwargs["clearance"] = args.clearance * 1e-3
    if args.exact:
        kwargs.update(hole_position_noise=0.0, hole_yaw_noise=0.0)
    kwargs.update(json.loads(args.set))
    seeds = seeds_from(args.seeds)
    kind = ("tuning" if set(seeds) <= set(PEG_TUNING_SEEDS) else "evaluation" if set(seeds) <= set(PEG_EVALUATION_SEEDS)
            else "mixed/other")
    print(f"PegInHole {kwargs} | seeds {seeds[0]}–{seeds[-1]} ({len(seeds)}, {kind} seeds) | {args.controllers}", flush=True)
    jobs = [(c, s, kwargs) for c in args.controllers for s in seeds]
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            episodes = list(pool.map(run, jobs))
    else:
        episodes = [run(j) for j in jobs]
    rows = []
    for c in args.controllers:
        group = [e for e in episodes if e["controller"] == c]
        k, n = sum(e["success"] for e in group), len(group)
        low, high = wilson_ci(k, n)
        outcomes = {o: sum(e["outcome"] == o for e in group) for o in ("inserted", "time_up", "force_limit", "unstable")}
        times = [e["time"] for e in group if e["success"]]
        row = {"controller": c, "successes": k, "episodes": n, "success_rate": 100.0 * k / n, "low": 100.0 * low,
               "high": 100.0 * high, "outcomes": outcomes, "insert_time": float(np.mean(times)) if times else math.nan,
               "failed_seeds": [e["seed"] for e in group if not e["success"]]}
        rows.append(row)
        print(f"{c:16s} {k}/{n} = {row['success_rate']:.0f} % [{row['low']:.0f}, {row['high']:.0f}]  t̄ {row['insert_time']:.2f} s  "
              f"{outcomes}  failed {row['failed_seeds']}", flush=True)
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as f:
            json.dump({"argv": sys.argv[1:] if argv is None else argv, "env_kwargs": kwargs, "seeds": seeds,
                       "seed_kind": kind, "rows": rows, "episodes": episodes}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
