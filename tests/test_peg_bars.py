"""PegInHole-v0's bars, in the env itself (real PyBullet contact, the env's F/T pipeline), on evaluation seeds.

CI runs a few seeds per bar; the README's figures over 50 seeds come from `robot-envs evaluate --env peg`.
"""

from __future__ import annotations

import numpy as np
import pytest

from robot_envs.core.control import InteractionReference, InteractionState
from robot_envs.core.seeds import PEG_EVALUATION_SEEDS
from robot_envs.core.urdf import FT_JOINT, PEG_LINK
from robot_envs.envs.peg_in_hole import PegInHoleEnv

#: Every test here is a closed-loop bar: left out of the default run, run by CI after it.
pytestmark = pytest.mark.bars


def _episode(env, seed, options=None):
    """Run zero-action steps to the end; (last info, every info)."""
    env.reset(seed=seed, options=options)
    infos = []
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        infos.append(info)
        if terminated or truncated:
            return info, infos


@pytest.mark.parametrize("sensor_kwargs, mass_band", [({"ft_noise_std": 0.0, "ft_cutoff_hz": float("inf")}, (4.75, 5.25)),
                                               ({}, (1.5, 2.3))])
def test_impedance_answers_a_force_step_with_its_mass_spring_damper(sensor_kwargs, mass_band):
    """Free space, the env's peg and F/T pipeline: a 10 N push on the peg tip along world x from rest displaces the tip
    by F/K_d (5 %). With an ideal sensor (no noise, no filter) the fitted F = m ẍ + d ẋ + k x is the law's own
    impedance, √(k/m) within 10 % of √(K_d/M_d) = 20 rad/s (measured m = 5.00 kg, k = 2000 N/m, 20.00 rad/s, ζ = 1.01).
    With the env's default sensor (0.1 N noise, 100 Hz low-pass) the filter's 1.6 ms lag lets the arm's own inertia
    through at the step: the fitted mass drops to 1.7 kg (ω_n 34 rad/s, ζ 1.6), the steady displacement stays F/K_d."""
    env = PegInHoleEnv(controller="impedance", **sensor_kwargs)
    try:
        env.reset(seed=PEG_EVALUATION_SEEDS[0])
        robot, model, ctrl, sensor, world = env.robot, env.model, env.controller, env.sensor, env.world
        q, qd = robot.state()
        p0, R0 = model.forward_kinematics(q)
        ref = InteractionReference(p0, R0, np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.eye(3), np.ones(6))
        push, k, m = 10.0, ctrl.stiffness[0], ctrl.mass[0]
        gamma, x = env._gamma, []
        for step in range(1500):
            tau = ctrl(InteractionState(q, qd, step * 1e-3, gamma), ref, None)
            robot.apply_torque(tau)
            tip, _ = model.forward_kinematics(q)
            if step >= 500:
                robot.apply_external_force(PEG_LINK, [push, 0.0, 0.0], tip)
            world.step()
            q1, qd1 = robot.state()
            gamma = sensor.update(*robot.wrench(FT_JOINT), q, qd, (qd1 - qd) / 1e-3)
            q, qd = q1, qd1
            x.append(model.forward_kinematics(q)[0][0] - p0[0])
        x = np.array(x[500:])
        assert x[-1] == pytest.approx(push / k, rel=0.05)
        v = np.diff(x) / 1e-3
        a = np.diff(v) / 1e-3
        m_fit, d_fit, k_fit = np.linalg.lstsq(np.c_[a, v[:-1], x[:-2]], np.full(len(a), push), rcond=None)[0]
        assert mass_band[0] <= m_fit <= mass_band[1] and k_fit == pytest.approx(k, rel=0.05)
        if sensor_kwargs:
            assert np.sqrt(k_fit / m_fit) == pytest.approx(np.sqrt(k / m), rel=0.10)
    finally:
        env.close()


@pytest.mark.parametrize("controller", ["force_explicit", "force_implicit", "hybrid"])
def test_press_holds_ten_newtons(controller):
    """task="press" at 10 N: the true normal force (the contact's, not the sensor's) over the last second is 10 ± 0.5 N
    (measured 10.01-10.04 N, std < 0.05 N), on two evaluation seeds; penetration stays under 20 % of the clearance."""
    env = PegInHoleEnv(controller=controller, task="press", force_setpoint=10.0)
    try:
        for seed in PEG_EVALUATION_SEEDS[:2]:
            info, infos = _episode(env, seed)
            t = np.array([i["time"] for i in infos])
            normal = np.array([-i["contact_force"][2] for i in infos])
            assert np.mean(normal[t > t[-1] - 1.0]) == pytest.approx(10.0, abs=0.5)
            assert info["max_penetration"] < 0.2 * env.clearance
    finally:
        env.close()


def test_impedance_inserts_with_perfect_hole_knowledge():
    """No hole-pose error, 0.5 mm: impedance inserts within 10 s under 50 N with penetration < 20 % of the clearance
    (CI: three evaluation seeds; the README's rate over 50 from robot-envs evaluate --env peg)."""
    clearance = 5e-4
    env = PegInHoleEnv(controller="impedance", clearance=clearance, hole_position_noise=0.0, hole_yaw_noise=0.0)
    try:
        for seed in PEG_EVALUATION_SEEDS[:3]:
            info, _ = _episode(env, seed)
            assert info["is_success"] and info["time"] <= 10.0 and info["max_force"] < 50.0
            assert info["max_penetration"] < 0.2 * clearance
    finally:
        env.close()


def test_rcc_inserts_where_rigid_position_control_jams():
    """0.5 mm, a 1 mm lateral error, exact yaw, no search and a fixed program (strategy follow=False): the stiff
    position controller jams (force limit) on the rigid peg and inserts on the RCC (tuning seeds 0–9: rigid 1/10 at
    50-55 N, RCC 10/10 at 3.4-4.7 N). CI: four evaluation seeds, at most one rigid insertion; the README's rates over
    20 from robot-envs evaluate --env peg --cases rcc_bar_rigid,rcc_bar_rcc."""
    kwargs = dict(controller="position", hole_position_noise=0.0, hole_yaw_noise=0.0, strategy_kwargs={"search": "none", "follow": False})
    rigid, rcc = PegInHoleEnv(compliance="rigid", **kwargs), PegInHoleEnv(compliance="rcc", **kwargs)
    try:
        jams = 0
        for seed in PEG_EVALUATION_SEEDS[:4]:
            options = {"hole_error": (1e-3, 0.0, 0.0)}
            stiff, _ = _episode(rigid, seed, options)
            jams += (not stiff["is_success"]) and stiff["force_limit_exceeded"]
            inserted, _ = _episode(rcc, seed, options)
            assert inserted["is_success"] and inserted["max_force"] < 10.0
            assert inserted["max_penetration"] < 0.2 * rcc.clearance
        assert jams >= 3
    finally:
        rigid.close()
        rcc.close()
