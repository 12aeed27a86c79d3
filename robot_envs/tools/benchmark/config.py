"""What every bench shares: its configuration and where its result is written."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field


@dataclass
class BenchConfig:
    env_id: str = "robot_envs/JointTracking-v0"
    robot: str = "panda"
    controller: str | None = "computed_torque"
    steps: int = 250
    repeats: int = 10
    control_dt: float = 0.02
    peer: bool = True
    out_dir: str = "runs/bench"
    #: PegInHole-v0 only: "rigid" or "rcc".
    compliance: str = "rigid"
    #: JointTracking: drive trains ("rigid", "elastic") timed in turns beside the default (direct) env, as ratios
    #: (a list: bench.json holds the config as it is).
    drives: list[str] = field(default_factory=list)
    #: The controller's gains (controller_kwargs of every env the bench makes; e.g. a tune study's gains.json's).
    controller_kwargs: dict = field(default_factory=dict)

    def gains(self) -> dict:
        """The gym.make keywords that hand the controller its kwargs (none when there are none)."""
        return {"controller_kwargs": dict(self.controller_kwargs)} if self.controller_kwargs else {}


def write_result(config: BenchConfig, result: dict) -> dict:
    """result as bench.json in config.out_dir; returns it."""
    os.makedirs(config.out_dir, exist_ok=True)
    with open(os.path.join(config.out_dir, "bench.json"), "w") as f:
        json.dump(result, f, indent=1)
    return result
