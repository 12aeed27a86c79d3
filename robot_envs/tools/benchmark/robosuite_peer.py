"""PegInHole's peer in `bench --env peg`: robosuite's TwoArmPegInHole (MuJoCo), where robosuite is installed.

robosuite has no single-arm peg-in-hole: its single-arm assembly tasks (NutAssembly, ToolHang) grasp a part with a
gripper and place it, while TwoArmPegInHole, like ours, holds the peg rigidly on a Panda's flange (no gripper) and
presses it against the hole's part; the second Panda holds the plate with the hole. Both arms run robosuite's
OSC_POSE part controller (its BASIC composite config for the Panda, `load_composite_controller_config`), at
control_freq 20 Hz (our PegInHole's 50 ms agent step), 25 MuJoCo steps of 2 ms per env step, no renderer, no
camera observations, no initialization noise and a fixed peg radius (so every episode is the same and the repeats
time the same motion).

Scripted action (computed outside the clock, like our zero residual): the peg arm's OSC position delta points the
peg's body at the hole's centre, `clip((p_hole − p_peg) / 5 cm, −1, 1)` in its base frame, orientation held; the
hole arm holds its pose (zero action). The peg's axis starts across the hole's (robosuite's `angle` ≈ 0), so it
does not enter the hole: it lands on the plate at the 5th step, slides off it (steps 11–37), then stays pressed on it,
the delta saturated, to the episode's end — 69 of the 100 steps in contact. A step counts as `contact` if a peg geom
touches a plate geom after the step's last MuJoCo step (robosuite's `check_contact`); ours counts a step in which the
peg touched the block at any of its physics steps, so robosuite's count is, if anything, low.
"""

from __future__ import annotations

import time

import numpy as np

ENV_NAME = "TwoArmPegInHole"
ROBOTS = ("Panda", "Panda")
CONTROL_FREQ = 20
#: Env steps per robosuite episode (reset outside the clock): 5 s of simulated time, the push held throughout.
EPISODE_STEPS = 100
#: The peg arm's OSC position delta at full scale (the BASIC config's output_max, m).
FULL_SCALE = 0.05
INSTALL = "pip install -e '.[bench]' from the repository root"


def make_peer():
    """TwoArmPegInHole with OSC_POSE on both Pandas, or None if robosuite is not installed."""
    try:
        import robosuite
        from robosuite.controllers import load_composite_controller_config
    except ImportError:
        return None
    config = load_composite_controller_config(controller="BASIC", robot=ROBOTS[0])
    if config["body_parts"]["right"]["type"] != "OSC_POSE":
        raise RuntimeError(f"robosuite's BASIC config for the Panda arm is {config['body_parts']['right']['type']}, not OSC_POSE")
    return robosuite.make(ENV_NAME, robots=list(ROBOTS), controller_configs=config, has_renderer=False,
                          has_offscreen_renderer=False, use_camera_obs=False, control_freq=CONTROL_FREQ,
                          horizon=EPISODE_STEPS, ignore_done=True, hard_reset=False, initialization_noise=None,
                          peg_radius=(0.015, 0.015))


def peer_info(env) -> dict:
    """What the peer is: its version, controller and time steps."""
    import robosuite

    arms = {robot.composite_controller.part_controllers["right"].name for robot in env.robots}
    return {"env": ENV_NAME, "robots": list(ROBOTS), "robosuite": robosuite.__version__, "controller": "/".join(sorted(arms)),
            "control_dt": float(env.control_timestep), "physics_dt": float(env.model_timestep),
            "physics_steps_per_env_step": int(round(env.control_timestep / env.model_timestep)), "episode_steps": EPISODE_STEPS}


def run_peer(env, steps: int) -> list[tuple[bool, float]]:
    """`steps` scripted env steps in episodes of EPISODE_STEPS: per step (peg touching the plate after it, seconds)."""
    data = env.sim.data
    peg, hole = env.peg_body_id, env.hole_body_id
    controller = env.robots[0].composite_controller
    action = np.zeros(env.action_spec[0].shape)
    clock = time.perf_counter
    out = []
    for k in range(steps):
        if k % EPISODE_STEPS == 0:
            env.reset()
        _, base = controller.get_controller_base_pose("right")
        action[:3] = np.clip(base.T @ (data.body_xpos[hole] - data.body_xpos[peg]) / FULL_SCALE, -1.0, 1.0)
        t0 = clock()
        env.step(action)
        elapsed = clock() - t0
        out.append((bool(env.check_contact(env.peg, env.hole)), elapsed))
    return out
