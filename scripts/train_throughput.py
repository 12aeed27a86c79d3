"""Training throughput: env steps per second of `robot-envs train` (SAC, the packaged config of each env, learner and
env together, the periodic evaluation left out) with --n-envs 1 and 2, read from each run's train.json.

    python scripts/train_throughput.py [--timesteps 3000] [--envs joint,cartesian,peg,visual] [--out runs/train_throughput]

Writes <out>/throughput.json and prints a markdown table (the one docs/agents.md quotes). Run it on an otherwise idle
machine: the number is a wall-clock rate.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "scripts"))


def steps_per_second(run_dir: str) -> float:
    """The run's env steps per second of training, its periodic evaluations left out (train.json)."""
    with open(os.path.join(run_dir, "train.json")) as f:
        return float(json.load(f)["steps_per_second_without_eval"])


def main(argv=None) -> int:
    from agents.train import TrainConfig, train

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--timesteps", type=int, default=3000)
    parser.add_argument("--envs", default="joint,cartesian,peg,visual")
    parser.add_argument("--out", default="runs/train_throughput")
    args = parser.parse_args(argv)
    rows = []
    for env in args.envs.split(","):
        for n_envs in (1, 2):
            out = os.path.join(args.out, f"{env}_n{n_envs}")
            start = time.perf_counter()
            run = train(TrainConfig(env=env, algo="sac", timesteps=args.timesteps, seed=0, n_envs=n_envs, out=out, progress="off"),
                        echo=lambda _: None)
            wall = time.perf_counter() - start
            rows.append({"env": env, "n_envs": n_envs, "timesteps": args.timesteps, "fps": steps_per_second(run), "wall_s": wall})
            print(f"{env} n-envs {n_envs}: {rows[-1]['fps']:.0f} env steps/s ({wall:.0f} s wall for {args.timesteps} steps)",
                  file=sys.stderr, flush=True)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "throughput.json"), "w") as f:
        json.dump({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "rows": rows}, f, indent=1)
    from readme_tables import throughput_table

    print(throughput_table({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
