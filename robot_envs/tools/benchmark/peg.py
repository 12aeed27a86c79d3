"""PegInHole-v0's bench (`bench_peg`): the env (impedance controller under the insertion strategy, zero residual, 50 physics
steps per env step) runs N steps in episodes from reset(seed 0, 1, …); each env step counts as `contact` if the peg
touched the block in it (info["contact_force"] ≠ 0), else `free`. The bare world is built as the env builds its
own (make_plant with the env's peg tool, PEG_WORLD, the same HoleBlock, the F/T joint sensor on) and replays each
episode from the env's reset state (restoreState, the block moved to the episode's hole); with compliance="rcc" it
also sends the passive joints' spring-damper torques, as the env does. The call floor replays the same torques with
what any env of this task must call per physics step besides them: the arm's joint states read (getJointStates),
the F/T joint's reaction read (getJointState of the sensor joint) and the contact query (getContactPoints of the
arm), then the torques and the step — the sensor frame's pose, the Jacobians and the law are the env's choice of
how to use what it read, so they are not in the floor. Reported per class: µs per physics step of env, bare and
floor, env steps/s, env / bare and env / floor; and what contact costs the physics: bare contact / bare free.
Where robosuite is installed (and config.peer), its TwoArmPegInHole (robot_envs.tools.benchmark.robosuite_peer) runs
the same number of env steps in the same turns, split by contact too; reported: its env steps/s and ours / robosuite
in env steps/s and per simulated second, over all steps, free and in contact.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from robot_envs.tools.benchmark import robosuite_peer
from robot_envs.tools.benchmark.config import BenchConfig, write_result
from robot_envs.tools.progress import Progress

PEG_ENV = "robot_envs/PegInHole-v0"

CLASSES = ("free", "contact")
#: The strategy's phases of free motion; the others (search, insert, done) are at or in the hole.
FREE_PHASES = ("approach", "descend")
#: Two ways to split the env steps: by the strategy's phase, and by whether the peg touched the block in the step.
SPLITS = {"phase": lambda phase, touched: "free" if phase in FREE_PHASES else "contact",
          "touch": lambda phase, touched: "contact" if touched else "free"}


def _run_peg(env, steps: int) -> list[dict]:
    """`steps` zero-action env steps in episodes from reset(seed=0, 1, …): per episode its start state, hole pose,
    end q, and per env step (torques, phase, touched, seconds)."""
    base = env.unwrapped
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    episodes, done, seed = [], True, 0
    clock = time.perf_counter
    for _ in range(steps):
        if done:
            env.reset(seed=seed)
            seed += 1
            episode = {"state": base.robot.state(), "hole": (base.block.position.copy(), base.block.yaw), "steps": []}
            episodes.append(episode)
        t0 = clock()
        _, _, terminated, truncated, info = env.step(zero)
        elapsed = clock() - t0
        episode["steps"].append((base.step_torques, info["phase"], bool(np.any(info["contact_force"] != 0.0)), elapsed))
        episode["end"] = base.robot.state()[0]
        done = terminated or truncated
    return episodes


class _BarePegReplay:
    """The env's world rebuilt with nothing but PyBullet in the loop: the same plant (robot, peg, RCC), the same
    HoleBlock, the same contact settings; one setJointMotorControlArray + stepSimulation per physics step."""

    def __init__(self, env, robot: str):
        import dataclasses

        from robot_envs.core.urdf import FT_JOINT
        from robot_envs.envs.plant import make_plant
        from robot_envs.sim import PEG_WORLD, HoleBlock, World

        base = env.unwrapped
        self.world = World(dataclasses.replace(PEG_WORLD, dt=base.physics_dt))
        self.robot = make_plant(self.world, robot, tool=base.tool).robot
        b = base.block
        self.block = HoleBlock(self.world, b.position, b.yaw, hole_size=b.hole_size, depth=b.depth, outer_size=b.outer_size,
                               chamfer=b.chamfer, floor=b.floor)
        # The sensor makes the solver report the joint's reaction: part of the env's physics, so part of the bare one.
        self.robot.enable_wrench_sensor(FT_JOINT)
        self._initial = self.world.save_state()

    def time(self, episodes, floor: bool = False) -> tuple[list[list[float]], float]:
        """Seconds per env step of every episode's replay, and the largest end-of-episode joint difference to the env (rad);
        floor: the call floor (the arm's joint states, the F/T joint's reaction and the contact query read at every
        physics step too)."""
        from robot_envs.core.urdf import FT_JOINT
        from robot_envs.sim.bullet import pb

        cid, robot = self.world.client, self.robot
        body, joints = robot.body, robot.joint_indices + robot.passive_indices
        arm, ft = robot.joint_indices, robot.joint_index[FT_JOINT]
        states, state, contacts = pb.getJointStates, pb.getJointState, pb.getContactPoints
        passive = bool(robot.passive_indices)
        seconds, error = [], 0.0
        clock = time.perf_counter
        for episode in episodes:
            self.world.restore_state(self._initial)
            self.block.move(*episode["hole"])
            robot.set_state(*episode["state"])
            these = []
            for torques, *_ in episode["steps"]:
                rows = [list(map(float, tau)) for tau in torques]
                t0 = clock()
                for tau in rows:
                    if floor:
                        states(body, arm, physicsClientId=cid)
                    # The env sends the passive joints' spring-damper torque with the motors' (Robot.apply_torque).
                    forces = tau + robot.passive_torque().tolist() if passive else tau
                    pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=forces, physicsClientId=cid)
                    pb.stepSimulation(physicsClientId=cid)
                    if floor:
                        state(body, ft, physicsClientId=cid)
                        contacts(body, physicsClientId=cid)
                these.append(clock() - t0)
            seconds.append(these)
            error = max(error, float(np.max(np.abs(robot.state()[0] - episode["end"]))))
        return seconds, error

    def close(self):
        self.world.close()


def _split_totals(episodes, bare_seconds, floor_seconds, split) -> dict:
    """Per class of `split`: env steps, physics steps, env seconds, bare seconds, floor seconds."""
    totals = {kind: [0, 0, 0.0, 0.0, 0.0] for kind in CLASSES}
    for episode, bare, floor in zip(episodes, bare_seconds, floor_seconds):
        for (torques, phase, touched, elapsed), b, f in zip(episode["steps"], bare, floor):
            t = totals[split(phase, touched)]
            t[0] += 1
            t[1] += len(torques)
            t[2] += elapsed
            t[3] += b
            t[4] += f
    return totals


def _time_peer(peer, steps: int, best: dict, counts: dict | None) -> dict:
    """One turn of robosuite's TwoArmPegInHole: its best seconds per class (and all) updated in `best`; its step counts."""
    these, seconds = dict.fromkeys(CLASSES, 0), dict.fromkeys(CLASSES, 0.0)
    for touched, elapsed in robosuite_peer.run_peer(peer, steps):
        kind = "contact" if touched else "free"
        these[kind] += 1
        seconds[kind] += elapsed
    if counts is not None and these != counts:
        raise RuntimeError(f"robosuite's runs differ between repeats ({counts} then {these}): not deterministic")
    for kind in CLASSES:
        best[kind] = min(best[kind], seconds[kind])
    best["all"] = min(best["all"], sum(seconds.values()))
    return these


def _peer_result(result: dict, control_dt: float, info: dict, best: dict, counts: dict) -> dict:
    """robosuite's env steps/s per class, and ours / robosuite in env steps/s and per simulated second (ours by touch)."""
    steps = sum(counts.values())
    rates = {"all": steps / best["all"]}
    ours = {"all": result["env_steps_per_s"]}
    for kind in CLASSES:
        rates[kind] = counts[kind] / best[kind] if counts[kind] else None
        ours[kind] = result["by_touch"][kind]["env_steps_per_s"]
    ratio = {k: ours[k] / rates[k] if ours[k] and rates[k] else None for k in rates}
    sim = control_dt / info["control_dt"]
    return {**info, "env_steps": counts, "env_steps_per_s": rates, "ratio_ours_to_robosuite": ratio,
            "ratio_ours_to_robosuite_per_simulated_second": {k: None if r is None else r * sim for k, r in ratio.items()}}


def _echo_peer(peer: dict | None, asked: bool, echo) -> None:
    if peer is None:
        echo("  robosuite: skipped (--no-peer)" if not asked else
             f"  robosuite: not installed ({robosuite_peer.INSTALL}) — peer comparison skipped")
        return
    rates, ratio, n = peer["env_steps_per_s"], peer["ratio_ours_to_robosuite"], peer["env_steps"]
    echo(f"  robosuite {peer['robosuite']} {peer['env']} ({' + '.join(peer['robots'])}, {peer['controller']}, "
         f"{1 / peer['control_dt']:.0f} Hz, {peer['physics_steps_per_env_step']} MuJoCo steps of {1e3 * peer['physics_dt']:.0f} ms "
         f"per env step; the peg pushed onto the plate, episodes of {peer['episode_steps']} steps): {rates['all']:.1f} env steps/s; "
         + ", ".join(f"{kind} {n[kind]} steps {rates[kind]:.1f} env steps/s" if n[kind] else f"{kind} none of the steps"
                     for kind in CLASSES))
    cells = ", ".join(f"{k} {ratio[k]:.2f}×" for k in ("all", *CLASSES) if ratio[k] is not None)
    sim = peer["ratio_ours_to_robosuite_per_simulated_second"]["all"]
    echo(f"  ours / robosuite, env steps/s (ours by touch): {cells}; per simulated second, all: {sim:.2f}×")
    for k, what in (("all", "all steps"), ("contact", "in contact, both")):
        if ratio[k] is not None:
            echo(f"  bar: ours / robosuite env steps/s ≥ 1.5, {what}: {ratio[k]:.2f}× — {'met' if ratio[k] >= 1.5 else 'NOT met'}")


def bench_peg(config: BenchConfig, echo=print) -> dict:
    """PegInHole-v0 with the impedance controller (or config.controller): free motion and contact, env and bare."""
    import gymnasium as gym

    import robot_envs  # noqa: F401

    controller = config.controller
    if controller is None:
        raise ValueError("the peg bench needs a controller (its insertion strategy makes the contacts); choose one of: impedance, "
                         "impedance_no_ft, admittance, hybrid, force_explicit, force_implicit, position")
    env = gym.make(PEG_ENV, robot=config.robot, controller=controller, control_dt=config.control_dt,
                   compliance=config.compliance, disable_env_checker=True, **config.gains())
    bare = _BarePegReplay(env, config.robot)
    peer = robosuite_peer.make_peer() if config.peer else None
    best = {name: {kind: [np.inf, np.inf, np.inf] for kind in CLASSES} for name in SPLITS}  # env, bare, floor seconds
    counts, total = None, [np.inf, np.inf, np.inf]
    peer_best, peer_counts = {kind: np.inf for kind in (*CLASSES, "all")}, None
    with Progress(config.repeats, "bench peg", unit="repeats") as progress:
        for _ in range(config.repeats):
            episodes = _run_peg(env, config.steps)
            bare_seconds, replay_error = bare.time(episodes)
            floor_seconds, floor_error = bare.time(episodes, floor=True)
            replay_error = max(replay_error, floor_error)
            totals = {name: _split_totals(episodes, bare_seconds, floor_seconds, split) for name, split in SPLITS.items()}
            these = {name: {kind: tuple(t[kind][:2]) for kind in CLASSES} for name, t in totals.items()}
            if counts is not None and these != counts:
                raise RuntimeError(f"the env's runs differ between repeats ({counts} then {these}): not deterministic")
            counts = these
            for name in SPLITS:
                for kind in CLASSES:
                    b = best[name][kind]
                    for i in range(3):
                        b[i] = min(b[i], totals[name][kind][2 + i])
            total = [min(total[i], sum(t[2 + i] for t in totals["phase"].values())) for i in range(3)]
            if peer is not None:
                peer_counts = _time_peer(peer, config.steps, peer_best, peer_counts)
            line = ", ".join(f"{kind} {counts['touch'][kind][0] / best['touch'][kind][0]:.0f} steps/s "
                             f"(env / floor {best['touch'][kind][0] / best['touch'][kind][2]:.2f}×)"
                             for kind in CLASSES if counts["touch"][kind][0])
            progress.advance(1, f"best so far, by touch: {line}")
    frame_skip = env.unwrapped.frame_skip
    env.close()
    bare.close()
    peer_info = None
    if peer is not None:
        peer_info = robosuite_peer.peer_info(peer)
        peer.close()
    physics_steps = sum(len(s[0]) for e in episodes for s in e["steps"])
    result = {"config": asdict(config), "physics_steps_per_env_step": frame_skip, "episodes": len(episodes),
              "env_steps_per_s": config.steps / total[0], "env_us_per_physics_step": 1e6 * total[0] / physics_steps,
              "bare_us_per_physics_step": 1e6 * total[1] / physics_steps, "ratio_env_to_bare": total[0] / total[1],
              "floor_us_per_physics_step": 1e6 * total[2] / physics_steps, "ratio_env_to_floor": total[0] / total[2],
              "replay_max_joint_error": replay_error}
    for name, split in SPLITS.items():
        part = {}
        for kind in CLASSES:
            (n_env, n_physics), (env_s, bare_s, floor_s) = counts[name][kind], best[name][kind]
            phases = {}
            for e in episodes:
                for _, phase, touched, _ in e["steps"]:
                    if split(phase, touched) == kind:
                        phases[phase] = phases.get(phase, 0) + 1
            seen = n_env > 0
            part[kind] = {"env_steps": n_env, "physics_steps": n_physics, "phases": phases,
                          "env_steps_per_s": n_env / env_s if seen else None,
                          "env_us_per_physics_step": 1e6 * env_s / n_physics if seen else None,
                          "bare_us_per_physics_step": 1e6 * bare_s / n_physics if seen else None,
                          "ratio_env_to_bare": env_s / bare_s if seen else None,
                          "floor_us_per_physics_step": 1e6 * floor_s / n_physics if seen else None,
                          "ratio_env_to_floor": env_s / floor_s if seen else None}
        both = all(part[kind]["env_steps"] for kind in CLASSES)
        for who in ("bare", "env"):
            key = f"{who}_us_per_physics_step"
            part[f"contact_cost_{who}"] = part["contact"][key] / part["free"][key] if both else None
        result[f"by_{name}"] = part
    result["robosuite"] = None if peer_info is None else _peer_result(result, config.control_dt, peer_info, peer_best, peer_counts)
    echo(f"{PEG_ENV} robot={config.robot} controller={controller} compliance={config.compliance}, {frame_skip} physics steps "
         f"per env step, best of {config.repeats} × {config.steps} env steps ({len(episodes)} episodes from seeds 0–{len(episodes) - 1}, "
         f"zero residual)")
    titles = {"phase": f"by phase (free: {', '.join(FREE_PHASES)})", "touch": "by touch (contact: the peg touched the block in the step)"}
    for name in SPLITS:
        part = result[f"by_{name}"]
        echo(f"  {titles[name]}:")
        for kind in CLASSES:
            r = part[kind]
            if not r["env_steps"]:
                echo(f"    {kind:8s} none of the steps")
                continue
            phase_text = ", ".join(f"{p} {c}" for p, c in r["phases"].items())
            echo(f"    {kind:8s} {r['env_steps']:4d} env steps ({phase_text}): env {r['env_steps_per_s']:6.1f} env steps/s, "
                 f"{r['env_us_per_physics_step']:6.1f} µs per physics step; bare {r['bare_us_per_physics_step']:5.1f} µs, floor "
                 f"{r['floor_us_per_physics_step']:5.1f} µs; env / bare {r['ratio_env_to_bare']:.2f}×, env / floor {r['ratio_env_to_floor']:.2f}×")
        if part["contact_cost_bare"] is not None:
            echo(f"    contact / free, µs per physics step: bare {part['contact_cost_bare']:.2f}×, env {part['contact_cost_env']:.2f}×")
    contact = result["by_touch"]["contact"]["ratio_env_to_floor"]
    if contact is not None:
        echo(f"  bar: env / floor in contact (by touch) ≤ 2.5: {contact:.2f}× — {'met' if contact <= 2.5 else 'NOT met'}")
    echo(f"  all: {result['env_steps_per_s']:.1f} env steps/s, {result['env_us_per_physics_step']:.1f} µs per physics step; bare "
         f"{result['bare_us_per_physics_step']:.1f} µs, floor {result['floor_us_per_physics_step']:.1f} µs; env / bare "
         f"{result['ratio_env_to_bare']:.2f}×, env / floor {result['ratio_env_to_floor']:.2f}×; the bare and floor replays' largest "
         f"end-of-episode joint difference to the env: {replay_error:.1e} rad")
    _echo_peer(result["robosuite"], config.peer, echo)
    return write_result(config, result)
