"""How an env's cost grows (issue 20): with the number of joints, with the contact solver's iterations, with n_envs.

    python scripts/scaling.py joints   [--rounds 2]   # JointTracking, computed_torque: planar 2-link, UR5, Panda, iiwa
    python scripts/scaling.py solver   [--rounds 2]   # PegInHole, impedance, in contact: numSolverIterations 10–100
    python scripts/scaling.py vec      [--rounds 2]   # JointTracking: SB3 SubprocVecEnv and gymnasium AsyncVectorEnv
    python scripts/scaling.py all

Each part takes its cases in turns, `--rounds` times, and keeps each case's best (the machines are noisy: the least
disturbed run; taking turns exposes every case to the same load). The result tables are printed and written to
runs/scaling/<part>.json. `joints` runs `robot-envs bench` per robot (env against its call floor, replayed torques);
the planar 2-link arm is the notes' two-link arm in a vertical plane (links 0.5 m, 5 and 3 kg), written to
runs/scaling/planar_2link.urdf. `vec` is only meaningful on idle cores: the machine's load is printed with it.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

OUT = os.path.join("runs", "scaling")

PLANAR_2LINK = """<?xml version="1.0"?>
<robot name="planar_2link">
  <link name="base"><inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="link_1"><inertial><origin xyz="0.25 0 0"/><mass value="5.0"/>
      <inertia ixx="0.005" iyy="0.1067" izz="0.1067" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.05 0.05"/></geometry></visual>
    <collision><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.05 0.05"/></geometry></collision></link>
  <link name="link_2"><inertial><origin xyz="0.25 0 0"/><mass value="3.0"/>
      <inertia ixx="0.003" iyy="0.064" izz="0.064" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.04 0.04"/></geometry></visual>
    <collision><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.04 0.04"/></geometry></collision></link>
  <link name="tip"><inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="joint_1" type="revolute"><parent link="base"/><child link="link_1"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 1 0"/><limit effort="200" lower="-3.0" upper="3.0" velocity="3.0"/></joint>
  <joint name="joint_2" type="revolute"><parent link="link_1"/><child link="link_2"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 1 0"/><limit effort="100" lower="-3.0" upper="3.0" velocity="3.0"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="link_2"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
</robot>
"""


def _write(name: str, result) -> None:
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, f"{name}.json"), "w") as f:
        json.dump(result, f, indent=1)


def joints(rounds: int) -> list[dict]:
    from robot_envs.core.robots import ROBOT_NAMES
    from robot_envs.tools.benchmark import BenchConfig, bench

    os.makedirs(OUT, exist_ok=True)
    planar = os.path.abspath(os.path.join(OUT, "planar_2link.urdf"))
    with open(planar, "w") as f:
        f.write(PLANAR_2LINK)
    robots = [("planar 2-link", planar, 2)] + [(r, r, n) for r, n in (("ur5", 6), ("panda", 7), ("kuka_iiwa", 7))
                                               if r in ROBOT_NAMES]
    best: dict[str, dict] = {}
    for k in range(rounds):
        for name, robot, n in robots:
            r = bench(BenchConfig(robot=robot, steps=150, repeats=3, peer=False, out_dir=os.path.join(OUT, f"bench_{name.replace(' ', '_')}")),
                      echo=lambda *_: None)
            row = {"robot": name, "joints": n, "env_steps_per_s": r["env_steps_per_s"], "env_us": r["env_us_per_physics_step"],
                   "floor_us": r["floor_us_per_physics_step"], "bare_us": r["bare_us_per_physics_step"]}
            if name not in best or row["env_us"] < best[name]["env_us"]:
                best[name] = row
            print(f"round {k + 1}: {name}: {row['env_us']:.1f} µs per physics step", flush=True)
    rows = [best[name] for name, _, _ in robots]
    print("\n| robot | joints | env steps/s | env µs / physics step | call floor µs | bare stepSimulation µs | env / floor |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['robot']} | {r['joints']} | {r['env_steps_per_s']:.0f} | {r['env_us']:.1f} | {r['floor_us']:.1f} | "
              f"{r['bare_us']:.1f} | {r['env_us'] / r['floor_us']:.2f} |")
    _write("joints", rows)
    return rows


def solver(rounds: int, iterations=(10, 25, 50, 100), episodes: int = 3) -> list[dict]:
    """PegInHole (impedance), the env steps in contact (the peg touching the block), per numSolverIterations."""
    import gymnasium as gym

    import robot_envs  # noqa: F401

    best: dict[int, dict] = {}
    for k in range(rounds):
        for it in iterations:
            env = gym.make("robot_envs/PegInHole-v0", controller="impedance", disable_env_checker=True)
            zero = np.zeros(env.action_space.shape, np.float32)
            spent, steps, inserted = 0.0, 0, 0
            for seed in range(100, 100 + episodes):
                env.reset(seed=seed)
                env.unwrapped.world.set_contact_parameters(solver_iterations=it)
                while True:
                    t = time.perf_counter()
                    _, _, terminated, truncated, info = env.step(zero)
                    dt = time.perf_counter() - t
                    if np.any(np.asarray(info["contact_force"]) != 0):  # the peg touched the block in the step
                        spent, steps = spent + dt, steps + 1
                    if terminated or truncated:
                        inserted += bool(info["is_success"])
                        break
            env.close()
            row = {"solver_iterations": it, "contact_steps": steps, "env_steps_per_s_in_contact": steps / spent if spent else None,
                   "inserted": inserted, "episodes": episodes}
            if it not in best or (row["env_steps_per_s_in_contact"] or 0) > (best[it]["env_steps_per_s_in_contact"] or 0):
                best[it] = row
            print(f"round {k + 1}: {it} iterations: {row['env_steps_per_s_in_contact']} env steps/s in contact", flush=True)
    rows = [best[it] for it in iterations]
    base = next(r for r in rows if r["solver_iterations"] == 50)["env_steps_per_s_in_contact"]
    print("\n| numSolverIterations | env steps/s in contact | relative to 50 (PyBullet's default) | inserted |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['solver_iterations']} | {r['env_steps_per_s_in_contact']:.1f} | {r['env_steps_per_s_in_contact'] / base:.2f} | "
              f"{r['inserted']}/{r['episodes']} |")
    _write("solver", rows)
    return rows


def _make_joint():
    """One JointTracking env (computed_torque): a module-level function, so that a worker process imports robot_envs."""
    import gymnasium as gym

    import robot_envs  # noqa: F401

    return gym.make("robot_envs/JointTracking-v0", controller="computed_torque", disable_env_checker=True)


def _vec_rate(kind: str, n: int, steps: int) -> float:
    """Total env steps/s of n JointTracking envs (computed_torque, zero residual) behind `kind`."""
    import gymnasium as gym

    make = _make_joint
    if kind == "single":
        env = make()
        env.reset(seed=0)
        zero = np.zeros(env.action_space.shape, np.float32)
        t = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                env.reset()
        rate = steps / (time.perf_counter() - t)
        env.close()
        return rate
    if kind == "SubprocVecEnv":
        from stable_baselines3.common.vec_env import SubprocVecEnv

        venv = SubprocVecEnv([make] * n)
        venv.reset()
        action_shape = venv.action_space.shape
    else:
        venv = gym.vector.AsyncVectorEnv([make] * n)
        venv.reset(seed=0)
        action_shape = venv.single_action_space.shape
    zero = np.zeros((n, *action_shape), np.float32)
    venv.step(zero)
    t = time.perf_counter()
    for _ in range(steps):
        venv.step(zero)
    rate = n * steps / (time.perf_counter() - t)
    venv.close()
    return rate


def vec(rounds: int, counts=(1, 2, 4), steps: int = 300) -> list[dict]:
    cases = [("single", 1)] + [(kind, n) for kind in ("SubprocVecEnv", "AsyncVectorEnv") for n in counts]
    best: dict[tuple, float] = {}
    for k in range(rounds):
        for kind, n in cases:
            rate = _vec_rate(kind, n, steps)
            best[(kind, n)] = max(best.get((kind, n), 0.0), rate)
            print(f"round {k + 1}: {kind} × {n}: {rate:.0f} env steps/s", flush=True)
    single = best[("single", 1)]
    load = os.getloadavg()
    print(f"\nload average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {os.cpu_count()} cores")
    print("| wrapper | envs | env steps/s (all envs) | relative to one plain env |")
    print("|---|---|---|---|")
    rows = []
    for kind, n in cases:
        rows.append({"wrapper": kind, "n_envs": n, "env_steps_per_s": best[(kind, n)], "relative": best[(kind, n)] / single})
        print(f"| {kind if kind != 'single' else 'none (one env)'} | {n} | {best[(kind, n)]:.0f} | {best[(kind, n)] / single:.2f} |")
    _write("vec", {"rows": rows, "load_average": load, "cores": os.cpu_count()})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=("joints", "solver", "vec", "all"))
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    for part, run in (("joints", joints), ("solver", solver), ("vec", vec)):
        if args.part in (part, "all"):
            run(args.rounds)


if __name__ == "__main__":
    main()
