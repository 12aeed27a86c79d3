"""Argument types of the `robot-envs` command: comma-separated lists and seed lists (with first-last ranges)."""

from __future__ import annotations

import argparse


def _csv(kind):
    def parse(text: str) -> tuple:
        try:
            return tuple(kind(x) for x in text.split(",") if x)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated {kind.__name__} values, got {text!r}") from None

    parse.__name__ = f"comma-separated {kind.__name__} list"
    return parse


def _seeds(text: str) -> tuple[int, ...]:
    """Seeds: comma-separated ints, each item an int or a range first-last (both included), e.g. 100-104,110."""
    seeds = []
    for item in (x.strip() for x in text.split(",") if x.strip()):
        first, dash, last = item.partition("-")
        try:
            seeds.extend(range(int(first), int(last) + 1) if dash else [int(item)])
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated ints or first-last ranges (e.g. 100-104,110), got {text!r}") from None
        if dash and int(last) < int(first):
            raise argparse.ArgumentTypeError(f"a seed range first-last needs first <= last, got {item!r}")
    return tuple(seeds)


_seeds.__name__ = "seed list"
#: The seed-list parser for scripts (`python scripts/…  --seeds 0-9,20`), the CLI's own.
seed_list = _seeds


def _bench_gains(args, controller) -> dict:
    """The bench's controller_kwargs: a tune study's gains.json (--gains, checked to be this controller's), then
    --controller-kwargs (JSON) over it."""
    import json

    gains = {}
    if args.gains:
        from robot_envs.tools.tune import load_gains

        gains.update(load_gains(args.gains, controller))
    if args.controller_kwargs:
        extra = json.loads(args.controller_kwargs)
        if not isinstance(extra, dict):
            raise ValueError(f"--controller-kwargs must be a JSON object, got {args.controller_kwargs!r}")
        gains.update(extra)
    if gains and controller is None:
        raise ValueError("--gains/--controller-kwargs need a controller; --controller none has no gains")
    return gains
