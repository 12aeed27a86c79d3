"""The tracking envs' bench (`bench_tracking`, any torque-controlled ArmEnv):

1. The env (default JointTracking-v0 + computed_torque, or CartesianTracking-v0 + clik_pinv, 20 physics
   steps per env step) runs N steps with zero actions; every torque it sent to PyBullet is read back from `step_torques` after each step.
2. Bare physics: the same world (same URDF, velocity motors disabled, damping zeroed, same start state)
   replays those torques with one setJointMotorControlArray + stepSimulation per physics step; and the call floor,
   what any torque-controlled env must do per physics step: getJointStates, setJointMotorControlArray, stepSimulation
   (its end state is checked equal to the env's: the same torques, the same motion).
3. With `drives` (--drive rigid,elastic): the same env with each drive train (robot_envs.sim.drive) in the same turns;
   reported as the time ratio to the direct env (the drive layer's cost: its per-physics-step update, for "rigid" one
   Pinocchio ABA, the motor-side observation block, and for "elastic" the env's inner loop with the motor encoders).
4. Where panda-gym is installed, PandaReach-v3 (20 physics steps per env step, no model-based control)
   runs N steps with random actions, as the nearest peer.
Reported: env steps/s, µs per physics step, ratio env / bare and env / floor, ratio ours / panda-gym in env steps/s
and in simulated seconds per second (our env step is control_dt of simulated time, panda-gym's its sim's dt).
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from robot_envs.tools.benchmark.config import BenchConfig, write_result
from robot_envs.tools.progress import Progress


def _make_env(config: BenchConfig, drive: str = "direct"):
    import math

    import gymnasium as gym

    import robot_envs  # noqa: F401

    seconds = config.steps * config.control_dt
    if config.env_id == "robot_envs/CartesianTracking-v0":
        # Its episode is a whole number of laps (default 0.25 laps/s): enough laps to hold the steps.
        length = {"cycles": max(1, math.ceil(seconds * 0.25 - 1e-9))}
    else:
        length = {"episode_seconds": seconds}
    drive_kw = {} if drive == "direct" else {"drive": drive}
    return gym.make(config.env_id, robot=config.robot, controller=config.controller, control_dt=config.control_dt,
                    disable_env_checker=True, **length, **drive_kw, **config.gains())


def _time_env(env, steps: int):
    """Seconds for `steps` zero-action env steps, and (start q, start q̇, every torque sent)."""
    base = env.unwrapped
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=0)
    start_q, start_qd = base.robot.state()
    torques = []
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(zero)
        torques.append(base.step_torques)
    elapsed = time.perf_counter() - t0
    return elapsed, (start_q, start_qd, np.concatenate(torques))


class _BareReplay:
    """The same world with nothing but PyBullet: one setJointMotorControlArray + stepSimulation per step."""

    def __init__(self, config: BenchConfig):
        from robot_envs.envs.plant import make_plant
        from robot_envs.sim import World, WorldConfig

        self.world = World(WorldConfig())
        self.robot = make_plant(self.world, config.robot).robot

    def time(self, start_q, start_qd, torques, read_state: bool = False) -> float:
        """Seconds to replay the torques (read_state: the call floor, reading the joint states each step too)."""
        from robot_envs.sim.bullet import pb

        cid, body, joints = self.world.client, self.robot.body, self.robot.joint_indices
        rows = [list(map(float, tau)) for tau in torques]
        self.robot.set_state(start_q, start_qd)
        set_motors, step, states = pb.setJointMotorControlArray, pb.stepSimulation, pb.getJointStates
        t0 = time.perf_counter()
        if read_state:
            for tau in rows:
                states(body, joints, physicsClientId=cid)
                set_motors(body, joints, pb.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
                step(physicsClientId=cid)
        else:
            for tau in rows:
                set_motors(body, joints, pb.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
                step(physicsClientId=cid)
        return time.perf_counter() - t0

    def end_state(self) -> np.ndarray:
        return np.concatenate(self.robot.state())

    def close(self):
        self.world.close()


def _make_peer():
    try:
        import gymnasium as gym
        import panda_gym  # noqa: F401
    except ImportError:
        return None
    env = gym.make("PandaReach-v3")
    env.action_space.seed(0)
    return env


def _peer_step_seconds(env) -> float:
    """Simulated seconds of one panda-gym env step: its PyBullet wrapper's dt (timestep × substeps)."""
    return float(env.unwrapped.sim.dt)


def _time_peer(env, steps: int) -> float:
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - t0


def bench_tracking(config: BenchConfig, echo=print) -> dict:
    """The tracking envs (and any torque-controlled ArmEnv): the env against its bare replay and panda-gym."""
    from robot_envs.sim.drive_params import check_kind

    drives = {d: _make_env(config, check_kind(d)) for d in config.drives if d != "direct"}
    drive_time = dict.fromkeys(drives, np.inf)
    env = _make_env(config)
    bare = _BareReplay(config)
    peer = _make_peer() if config.peer else None
    env_time = bare_time = floor_time = peer_time = np.inf
    replay_error = 0.0
    # Interleaved repeats: each contender sees the same machine weather; the best of each is kept.
    with Progress(config.repeats, "bench", unit="repeats") as progress:
        for _ in range(config.repeats):
            elapsed, (q0, qd0, torques) = _time_env(env, config.steps)
            env_time = min(env_time, elapsed)
            bare_time = min(bare_time, bare.time(q0, qd0, torques))
            floor_time = min(floor_time, bare.time(q0, qd0, torques, read_state=True))
            replay_error = max(replay_error, float(np.max(np.abs(bare.end_state() - np.concatenate(env.unwrapped.robot.state())))))
            for d, driven in drives.items():
                drive_time[d] = min(drive_time[d], _time_env(driven, config.steps)[0])
            if peer is not None:
                peer_time = min(peer_time, _time_peer(peer, config.steps))
            progress.advance(1, f"best so far: env {config.steps / env_time:.0f} steps/s, env / floor {env_time / floor_time:.2f}×")
    frame_skip = env.unwrapped.frame_skip
    peer_dt = None if peer is None else _peer_step_seconds(peer)
    env.close()
    bare.close()
    for driven in drives.values():
        driven.close()
    if peer is not None:
        peer.close()
    else:
        peer_time = None
    physics_steps = len(torques)
    result = {
        "config": asdict(config),
        "env_steps_per_s": config.steps / env_time,
        "physics_steps_per_env_step": frame_skip,
        "env_us_per_physics_step": 1e6 * env_time / physics_steps,
        "bare_us_per_physics_step": 1e6 * bare_time / physics_steps,
        "ratio_env_to_bare": env_time / bare_time,
        "floor_us_per_physics_step": 1e6 * floor_time / physics_steps,
        "ratio_env_to_floor": env_time / floor_time,
        "replay_max_state_error": replay_error,
        "panda_gym_steps_per_s": None if peer_time is None else config.steps / peer_time,
        "ratio_ours_to_panda_gym": None if peer_time is None else peer_time / env_time,
        "ratio_ours_to_panda_gym_per_simulated_second": None if peer_time is None else (peer_time / env_time) * config.control_dt / peer_dt,
        "drive_env_steps_per_s": {d: config.steps / t for d, t in drive_time.items()},
        "ratio_drive_to_direct": {d: t / env_time for d, t in drive_time.items()},
    }
    echo(f"{config.env_id} robot={config.robot} controller={config.controller}, {frame_skip} physics steps per env step, "
         f"best of {config.repeats} × {config.steps} env steps")
    echo(f"  env:        {result['env_steps_per_s']:8.0f} env steps/s   {result['env_us_per_physics_step']:6.1f} µs per physics step")
    echo(f"  bare:       {'':8s}                {result['bare_us_per_physics_step']:6.1f} µs per physics step (replayed torques)")
    echo(f"  floor:      {'':8s}                {result['floor_us_per_physics_step']:6.1f} µs per physics step (state read, torques, step)")
    echo(f"  ratio env / bare physics: {result['ratio_env_to_bare']:.2f}×;  env / call floor: {result['ratio_env_to_floor']:.2f}× "
         f"(replayed end state within {replay_error:.1e} of the env's)")
    for d in drives:
        echo(f"  drive={d!r}: {result['drive_env_steps_per_s'][d]:8.0f} env steps/s   ratio to direct {result['ratio_drive_to_direct'][d]:.3f}× "
             f"(the drive layer costs {100 * (result['ratio_drive_to_direct'][d] - 1):.0f} %)")
    if peer_time is None:
        echo("  panda-gym: skipped (--no-peer)" if not config.peer else "  panda-gym: not installed (pip install -e '.[bench]' from the repository root) — peer comparison skipped")
    else:
        echo(f"  panda-gym PandaReach-v3: {result['panda_gym_steps_per_s']:8.0f} env steps/s;  ours / panda-gym = {result['ratio_ours_to_panda_gym']:.2f}× "
             f"per env step, {result['ratio_ours_to_panda_gym_per_simulated_second']:.2f}× per simulated second")
    return write_result(config, result)
