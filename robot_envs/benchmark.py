"""`robot-envs bench`: env speed as ratios measured in one run.

1. The env (default JointTracking-v0 + computed_torque, 20 physics steps per env step) runs N steps with
   zero actions, recording every torque it sends to PyBullet.
2. Bare physics: the same world (same URDF, velocity motors disabled, damping zeroed, same start state)
   replays those torques with one setJointMotorControlArray + stepSimulation per physics step.
3. Where panda-gym is installed, PandaReach-v3 (20 physics steps per env step, no model-based control)
   runs N steps with random actions, as the nearest peer.
Reported: env steps/s, µs per physics step, ratio env / bare, ratio ours / panda-gym (steps/s).
Each measurement is the best of `repeats` (the machines are noisy; the minimum is the least disturbed).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class BenchConfig:
    env_id: str = "robot_envs/JointTracking-v0"
    robot: str = "panda"
    controller: str | None = "computed_torque"
    steps: int = 500
    repeats: int = 3
    control_dt: float = 0.02
    peer: bool = True
    out_dir: str = "runs/bench"


def _time_env(config: BenchConfig):
    import gymnasium as gym

    import robot_envs  # noqa: F401

    env = gym.make(config.env_id, robot=config.robot, controller=config.controller, control_dt=config.control_dt,
                   episode_seconds=config.steps * config.control_dt, disable_env_checker=True)
    base = env.unwrapped
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    best, log = np.inf, None
    for _ in range(config.repeats):
        env.reset(seed=0)
        start_q, start_qd = base.robot.state()
        base.torque_log = []
        t0 = time.perf_counter()
        for _ in range(config.steps):
            env.step(zero)
        elapsed = time.perf_counter() - t0
        if elapsed < best:
            best, log = elapsed, (start_q, start_qd, np.array(base.torque_log))
        base.torque_log = None
    env.close()
    return best, log, base.frame_skip


def _time_bare(config: BenchConfig, start_q, start_qd, torques) -> float:
    import pybullet as pb

    from robot_envs.envs.plant import make_plant
    from robot_envs.sim import World, WorldConfig

    world = World(WorldConfig())
    robot = make_plant(world, config.robot).robot
    cid, body, joints = world.client, robot.body, robot.joint_indices
    rows = [list(map(float, tau)) for tau in torques]
    best = np.inf
    for _ in range(config.repeats):
        robot.set_state(start_q, start_qd)
        t0 = time.perf_counter()
        for tau in rows:
            pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
        best = min(best, time.perf_counter() - t0)
    world.close()
    return best


def _time_panda_gym(config: BenchConfig) -> float | None:
    try:
        import gymnasium as gym
        import panda_gym  # noqa: F401
    except ImportError:
        return None
    env = gym.make("PandaReach-v3")
    env.action_space.seed(0)
    best = np.inf
    for _ in range(config.repeats):
        env.reset(seed=0)
        actions = [env.action_space.sample() for _ in range(config.steps)]
        t0 = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        best = min(best, time.perf_counter() - t0)
    env.close()
    return best


def bench(config: BenchConfig = BenchConfig(), echo=print) -> dict:
    env_time, (q0, qd0, torques), frame_skip = _time_env(config)
    bare_time = _time_bare(config, q0, qd0, torques)
    peer_time = _time_panda_gym(config) if config.peer else None
    physics_steps = len(torques)
    result = {
        "config": asdict(config),
        "env_steps_per_s": config.steps / env_time,
        "physics_steps_per_env_step": frame_skip,
        "env_us_per_physics_step": 1e6 * env_time / physics_steps,
        "bare_us_per_physics_step": 1e6 * bare_time / physics_steps,
        "ratio_env_to_bare": env_time / bare_time,
        "panda_gym_steps_per_s": None if peer_time is None else config.steps / peer_time,
        "ratio_ours_to_panda_gym": None if peer_time is None else peer_time / env_time,
    }
    echo(f"{config.env_id} robot={config.robot} controller={config.controller}, {frame_skip} physics steps per env step, "
         f"best of {config.repeats} × {config.steps} env steps")
    echo(f"  env:        {result['env_steps_per_s']:8.0f} env steps/s   {result['env_us_per_physics_step']:6.1f} µs per physics step")
    echo(f"  bare:       {'':8s}                {result['bare_us_per_physics_step']:6.1f} µs per physics step (replayed torques)")
    echo(f"  ratio env / bare physics: {result['ratio_env_to_bare']:.2f}×")
    if peer_time is None:
        echo("  panda-gym: not installed (pip install panda-gym) — peer comparison skipped")
    else:
        echo(f"  panda-gym PandaReach-v3: {result['panda_gym_steps_per_s']:8.0f} env steps/s;  ours / panda-gym = {result['ratio_ours_to_panda_gym']:.2f}×")
    os.makedirs(config.out_dir, exist_ok=True)
    with open(os.path.join(config.out_dir, "bench.json"), "w") as f:
        json.dump(result, f, indent=1)
    return result
