"""Computed torque with an exact model: the tracking error is the time discretization alone.

Usage: python scripts/dt_sweep.py   (Panda, multisine seed 0, 10 s; prints RMS error per physics dt)
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import robot_envs  # noqa: F401


def rms_error(physics_dt: float, seed: int = 0, seconds: float = 10.0) -> float:
    env = gym.make("robot_envs/JointTracking-v0", controller="computed_torque", physics_dt=physics_dt,
                   episode_seconds=seconds, disable_env_checker=True)
    env.reset(seed=seed)
    errors = []
    while True:
        _, _, _, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        errors.append(info["tracking_error"])
        if truncated:
            break
    env.close()
    return float(np.sqrt(np.mean(np.square(errors))))


if __name__ == "__main__":
    print("| physics dt (s) | computed_torque RMS error (rad) |\n|---|---|")
    for dt in (2e-3, 1e-3, 5e-4, 2e-4, 1e-4):
        print(f"| {dt:g} | {rms_error(dt):.3e} |")
