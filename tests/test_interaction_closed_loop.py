"""The interaction laws in closed loop on the real plant (PyBullet, plain Panda, ee frame panda_grasptarget), short runs.

The controller is fed what the PegInHole env feeds it: the wrench across panda_hand_joint minus the hand's own load
(RobotModel.subtree_load at the step's q, q̇ and the q̈ PyBullet integrated), moment moved to the ee — the notes' γ,
one step late. Bars of the issue: free-space impedance displaced by an external force step settles at F/K_d (5 %) with
ω_n = √(K_d/M_d) (10 %); the force laws pressing on a static box hold 10 ± 0.5 N (the box's own contact wrench).
"""

from __future__ import annotations

import numpy as np
import pytest

import baselines
from robot_envs.core.control import InteractionReference, InteractionState
from robot_envs.core.robots import robot_spec
from robot_envs.model import RobotModel
from robot_envs.sim import Box, Robot, World

HAND_JOINT, HAND_LINKS = "panda_hand_joint", ["panda_hand", "panda_leftfinger", "panda_rightfinger"]
PRESS = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
Z_FORCE = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def _run(name, seconds, push=None, box=False, selection=np.zeros(6), wrench=np.zeros(6)):
    """(t, tip displacement from the start (m), measured γ_f, the box's contact force) at every physics step."""
    world = World()
    try:
        robot = Robot(world, robot_spec("panda").urdf_path)
        robot.enable_wrench_sensor(HAND_JOINT)
        model = RobotModel.from_urdf("panda", inertials=robot.inertials())
        robot.set_state(model.home, np.zeros(model.nq))
        p0, R0 = model.forward_kinematics(model.home)
        block = None
        if box:
            block = Box(world, (p0[0], p0[1], 0.0), (0.1, 0.1, 0.1))
            block.move((p0[0], p0[1], block.clearance(robot)))  # its top touching the fingertips
        ref = InteractionReference(p0, R0, np.zeros(6), np.zeros(6), wrench, selection, np.eye(3), np.ones(6))
        ctrl = baselines.make(name, model, world.dt)
        gamma, log = np.zeros(6), []
        q, qd = robot.state()
        for k in range(int(round(seconds / world.dt))):
            robot.apply_torque(ctrl(InteractionState(q, qd, k * world.dt, gamma), ref))
            p, _ = model.forward_kinematics(q)
            if push is not None:
                robot.apply_external_force("panda_hand", push, p)
            world.step()
            q1, qd1 = robot.state()
            f, mu = robot.wrench(HAND_JOINT)
            load_f, load_mu = model.subtree_load(q, qd, (qd1 - qd) / world.dt, HAND_JOINT)
            origin, _ = robot.link_pose("panda_hand")
            gamma = np.r_[f - load_f, mu - load_mu + np.cross(origin - p, f - load_f)]
            contact = block.contact_wrench(robot, p, HAND_LINKS)[0] if block else np.zeros(3)
            log.append(np.r_[(k + 1) * world.dt, p - p0, gamma[:3], contact])
            q, qd = q1, qd1
        return np.array(log)
    finally:
        world.close()


def _apparent_impedance(x, force, dt):
    """(m, d, k): the least-squares fit of F = m ẍ + d ẋ + k x to a displacement record x (finite differences)."""
    v = np.diff(x) / dt
    a = np.diff(v) / dt
    return np.linalg.lstsq(np.c_[a, v[:-1], x[:-2]], np.full(len(a), force), rcond=None)[0]


def test_impedance_gives_way_to_a_force_step_by_f_over_k_at_sqrt_k_over_m():
    """A 10 N push along world x from t = 0: x̃ settles at F/K_d = 5 mm (measured: 5.000 mm, the other axes < 1e-12 m);
    the apparent impedance fitted to the response, F = m ẍ + d ẋ + k x, is m = 5.000 kg, d = 202 N·s/m, k = 2000 N/m:
    ω_n = 20.00 rad/s against √(K_d/M_d) = 20 rad/s, ζ = 1.01 against 1 (the one-step-late γ)."""
    push = 10.0
    ctrl = baselines.make("impedance", RobotModel.from_urdf("panda"), 1e-3)
    k, m, zeta = ctrl.stiffness[0], ctrl.mass[0], ctrl.zeta
    log = _run("impedance", 1.0, push=np.array([push, 0.0, 0.0]))
    t, x = log[:, 0], log[:, 1]
    assert x[-1] == pytest.approx(push / k, rel=0.05)
    assert np.abs(log[-1, 2:4]).max() < 1e-2 * push / k
    m_fit, d_fit, k_fit = _apparent_impedance(x, push, t[1] - t[0])
    assert np.sqrt(k_fit / m_fit) == pytest.approx(np.sqrt(k / m), rel=0.10)
    assert m_fit == pytest.approx(m, rel=0.05) and k_fit == pytest.approx(k, rel=0.05)
    assert d_fit / (2 * np.sqrt(k_fit * m_fit)) == pytest.approx(zeta, rel=0.05)


@pytest.mark.parametrize("name, settle", [("force_explicit", 0.2), ("force_implicit", 0.5), ("hybrid", 0.05)])
@pytest.mark.bars
def test_force_laws_press_a_box_at_10_newtons(name, settle):
    """Σ = z, γ_d = −10 N (pressing down) from first contact: the box's contact force settles within ±0.5 N of 10 N
    (measured settling: explicit 0.13 s, implicit 0.38 s, hybrid 0.005 s — its γ_d feed-forward) and holds it
    to 0.03 N over the last 0.5 s; the measured γ agrees with it to 0.08 N (the hand's load compensated)."""
    log = _run(name, 1.5, box=True, selection=Z_FORCE, wrench=PRESS)
    t, true_f, measured_f = log[:, 0], log[:, 7:10], log[:, 4:7]
    outside = np.nonzero(np.abs(true_f[:, 2] - PRESS[2]) > 0.5)[0]
    settled = t[outside[-1]] if len(outside) else 0.0
    assert settled < settle, f"{name} settles at {settled:.3f} s"
    last = t > t[-1] - 0.5
    np.testing.assert_allclose(true_f[last, 2], PRESS[2], atol=0.05)
    np.testing.assert_allclose(measured_f[last], true_f[last], atol=0.1)
