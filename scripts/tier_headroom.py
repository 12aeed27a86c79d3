"""Headroom of a tier: every baseline's metric on the default env and on the tier, on the same seeds, and the ratio;
with `--gains`, the tuned baseline on the tier beside its default gains.

    python scripts/tier_headroom.py --env joint --tier hard --seeds 0-4       # tuning seeds: to set the tier's severity
    python scripts/tier_headroom.py --env joint --tier hard --seeds 100-102   # evaluation seeds: the figure quoted
    python scripts/tier_headroom.py --env joint --seeds 0-5 --controllers adaptive --runs tier,tuned --causes \\
        --gains runs/leaderboard/joint_hard/tune/gains.json   # which cause makes the error: each of the tier's kwargs alone
    python scripts/tier_headroom.py --env visual --seeds 100-199 --controllers ibvs_mean --runs tier,tuned \\
        --gains runs/tune/visual_hard_ibvs_mean/gains.json --workers 2 --out docs/results/tiers/visual_eval.json

The tier's kwargs come from its row of the env table (robot_envs.core.env_table.register_tier), the metric from the
env's row (a tracking error: its mean over seeds; a success rate: the % of seeds, with its 95 % Wilson interval and
the mean second metric). `--gains` takes gains.json files of `robot-envs tune` (each names its controller): that
controller's row gets a `<tier>_tuned` column. `--causes`: also a `cause:<kwarg>` column per kwarg of the tier, that kwarg
alone on the default env (with the tuned gains where --gains has the controller's): where the headroom comes from. A line per controller as it ends; `--out` keeps every episode.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robot_envs.tools.cli_args import seed_list  # noqa: E402


def _episode(job):
    from robot_envs.core.env_table import ENVS
    from robot_envs.tools.tune import run_episode

    key, controller, gains, seed, *extra = job
    spec = ENVS[key]
    return run_episode(spec, controller, gains, {**spec.kwargs, **(extra[0] if extra else {})}, seed)[0]


def _summary(base, episodes: list[dict]) -> dict:
    """The metric over a set of episodes (a success rate with its Wilson interval, or a mean error)."""
    from robot_envs.tools.evaluation.grid import wilson_ci

    if not base.success:
        return {"value": float(np.mean([e[base.metric.name] for e in episodes]))}
    k, n = sum(bool(e["success"]) for e in episodes), len(episodes)
    low, high = wilson_ci(k, n)
    second = base.second_metric.name if base.second_metric else None
    values = [e[second] for e in episodes if second and math.isfinite(e.get(second, math.nan))]
    return {"value": 100.0 * k / n, "successes": k, "episodes": n, "low": 100.0 * low, "high": 100.0 * high,
            **({second: float(np.mean(values))} if values else {})}


def main(argv=None) -> int:
    import robot_envs  # noqa: F401  (registers the tiers)
    from robot_envs.core.env_table import ENVS, env_spec
    from robot_envs.tools.tune import read_gains

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True)
    parser.add_argument("--tier", default="hard")
    parser.add_argument("--seeds", type=lambda text: list(seed_list(text)), required=True)
    parser.add_argument("--controllers", help="comma-separated (default: every controller of the env)")
    parser.add_argument("--gains", action="append", default=[], help="a gains.json of robot-envs tune (repeatable)")
    parser.add_argument("--runs", default="default,tier,tuned", help="which of default (the default env), tier "
                        "(the tier, default gains) and tuned (the tier, --gains) to run (default: all)")
    parser.add_argument("--causes", action="store_true", help="also each of the tier's kwargs alone on the default env")
    parser.add_argument("--workers", type=int, default=1, help="episodes in parallel (processes)")
    parser.add_argument("--out", help="a JSON file for the figures")
    args = parser.parse_args(argv)
    base = env_spec(args.env)
    tier = ENVS[f"{base.key}_{args.tier}"]
    tuned = {}
    for path in args.gains:
        data = read_gains(path)
        if data["env"] != tier.key:
            raise ValueError(f"{path} holds gains tuned on {data['env']!r}, not on the tier {tier.key!r}")
        tuned[data["controller"]] = dict(data["gains"])
    controllers = args.controllers.split(",") if args.controllers else list(base.controllers)
    which = set(args.runs.split(","))
    if not which <= {"default", "tier", "tuned"}:
        raise ValueError(f"--runs {args.runs!r}: choose among default, tier, tuned")
    runs = [("default", base.key, {})] * ("default" in which) + [(args.tier, tier.key, {})] * ("tier" in which)
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for name in controllers:
            row = {"controller": name}
            extra = [(f"{args.tier}_tuned", tier.key, tuned[name], {})] if name in tuned and "tuned" in which else []
            if args.causes:
                extra += [(f"cause:{k}", base.key, tuned.get(name, {}), {k: v}) for k, v in tier.kwargs.items()]
            for label, key, gains, kwargs in [(*r, {}) for r in runs] + extra:
                episodes = list(pool.map(_episode, [(key, name, gains, seed, kwargs) for seed in args.seeds]))
                row[label] = _summary(base, episodes)
                row[f"{label}_gains"] = gains
                row[f"{label}_episodes"] = [{"seed": s, **e} for s, e in zip(args.seeds, episodes)]
            if {"default", args.tier} <= set(row) and row["default"]["value"] and math.isfinite(row["default"]["value"]):
                row["ratio"] = row[args.tier]["value"] / row["default"]["value"]
            rows.append(row)
            unit = "%" if base.success else base.metric.unit
            parts = [f"{label} {row[label]['value']:.4g} {unit}" + (f" [{row[label]['low']:.0f}, {row[label]['high']:.0f}]"
                     if "low" in row[label] else "") for label in row if isinstance(row[label], dict) and "value" in row[label]]
            print(f"{name:22s} " + "   ".join(parts), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"env": base.key, "tier": args.tier, "seeds": args.seeds, "kwargs": tier.kwargs, "rows": rows,
                       "command": "python scripts/tier_headroom.py " + " ".join(argv if argv is not None else sys.argv[1:])},
                      f, indent=1, default=str)
    return 0


if __name__ == "__main__":
    sys.exit(main())
