"""The CLIK reference windup in contact, per episode: max ‖q_r − q‖∞ (the controller's tracking_gap), max |q̇_i|/limit_i,
max saturation, contact steps, RMS position error after the first lap.

    PYTHONPATH=$PWD python scripts/clik_windup.py clik_dls,clik_pinv 0,100,101,102
    PYTHONPATH=$PWD python scripts/clik_windup.py clik_dls,clik_pinv 0 '{"obstacle": true, "cycles": 2}' '{"tracking_gap_bound": 1e3}'

Arguments: controllers (clik_nullspace:<objective> for an objective), seeds, env kwargs (JSON; default the windup case:
obstacle, 2 laps), controller kwargs (JSON; tracking_gap_bound 1e3 switches the anti-windup off). Values are sampled at
the env steps (50 Hz).
"""

import json
import sys

import gymnasium as gym
import numpy as np

import robot_envs  # noqa: F401  (registers the envs)


def episode(controller: str, seed: int, kwargs: dict | None, **env_kwargs) -> dict:
    env = gym.make("robot_envs/CartesianTracking-v0", controller=controller, controller_kwargs=kwargs, disable_env_checker=True, **env_kwargs)
    try:
        u = env.unwrapped
        env.reset(seed=seed)
        vmax = u.robot.limits.velocity
        lap = int(round(u.path_config.lap_seconds / u.control_dt))
        gap, t_gap, speed, saturation, contacts, errors = 0.0, 0.0, 0.0, 0.0, 0, []
        for k in range(1, u.episode_steps + 1):
            *_, truncated, info = env.step(np.zeros(env.action_space.shape))
            if info["controller"]["tracking_gap"] > gap:
                gap, t_gap = info["controller"]["tracking_gap"], info["time"]
            speed = max(speed, float(np.max(np.abs(info["qd"]) / vmax)))
            saturation = max(saturation, info["saturation"])
            contacts += bool(info["collision"])
            if k > lap:
                errors.append(info["position_error"])
            if truncated:
                break
    finally:
        env.close()
    return {"controller": controller, "kwargs": kwargs, "seed": seed, "max_gap": gap, "t_max_gap": t_gap, "max_speed_ratio": speed,
            "max_saturation": saturation, "contact_steps": contacts, "unstable": bool(info["unstable"]),
            "rms_position_after_lap1": float(np.sqrt(np.mean(np.square(errors)))) if errors else None}


if __name__ == "__main__":
    seeds = [int(s) for s in sys.argv[2].split(",")] if len(sys.argv) > 2 else [0]
    env_kwargs = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {"obstacle": True, "cycles": 2}
    extra = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
    for label in sys.argv[1].split(","):
        name, _, objective = label.partition(":")
        kwargs = {**extra, **({"objective": objective} if objective else {})}
        for seed in seeds:
            print(json.dumps(episode(name, seed, kwargs or None, **env_kwargs)), flush=True)
