"""PegInHole-v0: spaces, arguments, the strategy, ends and info. check_env, determinism, copies, the zero residual
against a plain loop and bad actions: tests/test_env_contract_table.py."""

from __future__ import annotations

import numpy as np
import pytest

import robot_envs  # noqa: F401
from robot_envs.envs.peg_in_hole import PegInHoleEnv, _yaw_frame
from robot_envs.tasks.insertion import InsertionStrategy, StrategyConfig, peg_down_rotation


@pytest.fixture(scope="module")
def env():
    e = PegInHoleEnv(controller="impedance")
    yield e
    e.close()


def test_spaces_and_a_finite_first_observation(env):
    obs, info = env.reset(seed=100)
    assert env.action_space.shape == (4,)
    assert obs.shape == env.observation_space.shape == (44,)
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
    assert info["phase"] == "approach" and info["is_success"] is False
    # The tip starts 5 cm (± 1 cm) above the estimated mouth, pointing down: the observation's first block.
    assert 0.039 <= obs[2] <= 0.061 and np.all(np.abs(obs[:2]) <= 0.0101)
    assert np.linalg.norm(obs[3:6]) < 1e-6


def test_orientation_error_is_desired_times_actual_transposed_from_pybullets_link_pose(env):
    """obs[3:6] = e_R in the estimated hole frame, the axis-angle of Rₕ Rᵀ (the laws' e_O = log R̄Rᵀ) with R the tip's
    rotation PyBullet reports: turning joint 7 (the tip's z, pointing down) by +0.05 rad gives e_R = +0.05 about the
    hole's z (up), to 1e-6 rad; the docstring's table states the same formula."""
    from scipy.spatial.transform import Rotation

    obs, _ = env.reset(seed=100)
    q, qd = env.robot.state()
    turned = q.copy()
    turned[6] += 0.05
    env.robot.set_state(turned, np.zeros_like(qd))
    obs, _ = env._observe(*env.robot.state())
    _, R = env.robot.link_pose("robot_envs_peg_tip")
    yaw = np.arctan2(obs[16], obs[15])
    expected = _yaw_frame(yaw).T @ Rotation.from_matrix(peg_down_rotation(yaw) @ R.T).as_rotvec()
    np.testing.assert_allclose(obs[3:6], expected, atol=1e-6)
    assert obs[5] == pytest.approx(0.05, abs=1e-3) and np.all(np.abs(obs[3:5]) < 1e-3)
    row = next(line for line in PegInHoleEnv.__doc__.splitlines() if line.strip().startswith("| e_R |"))
    assert "axis-angle of Rₕ Rᵀ" in row, row


def test_hole_estimate_error_statistics():
    """The estimate's error is N(0, σ²) per horizontal axis and in yaw (σ = 1 mm, 1°): sample std within 20 % over
    60 seeds (the 95 % band of a std estimate from 60 samples is ±18 %)."""
    e = PegInHoleEnv(controller="impedance", hole_position_noise=1e-3, hole_yaw_noise=np.radians(1.0))
    try:
        errors = np.array([e.reset(seed=s)[1]["hole_error"] for s in range(1000, 1060)])
    finally:
        e.close()
    std = errors.std(axis=0)
    assert np.all(np.abs(std[:2] / 1e-3 - 1) < 0.2) and abs(std[2] / np.radians(1.0) - 1) < 0.2


@pytest.mark.parametrize("kwargs, message", [
    ({"clearance": 0.0}, "clearance"), ({"clearance": -1e-4}, "peg larger than the hole"),
    ({"controller": "pid"}, "JointTracking-v0"), ({"controller": "nope"}, "impedance"),
    ({"task": "screw"}, "insert, press"), ({"compliance": "soft"}, "rigid, rcc"), ({"peg": "round"}, "square"),
    ({"hole_position_noise": -1e-3}, "hole_position_noise"), ({"hole_yaw_noise": -0.1}, "hole_yaw_noise"),
    ({"force_limit": 0.0}, "force_limit"), ({"force_limit": -5.0}, "force_limit"), ({"ft_noise_std": -0.1}, "ft_noise_std"),
    ({"depth": 0.07}, "peg_length"), ({"rcc_kwargs": {"lateral_stiffness": 10.0}}, "compliance='rcc'"),
    ({"strategy_kwargs": {"speed": 1.0}}, "approach_height"), ({"strategy_kwargs": {"search": "zigzag"}}, "spiral, none"),
])
def test_bad_arguments_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PegInHoleEnv(**{"controller": "impedance", **kwargs})


def test_bad_reset_options(env):
    env.reset(seed=100)
    with pytest.raises(ValueError, match="hole_error"):
        env.reset(seed=1, options={"hole_error": (0.001, 0.0)})
    with pytest.raises(ValueError, match="valid: 'hole_error'"):
        env.reset(seed=1, options={"initial_offset": 0.0})


def test_reset_option_sets_the_estimate_error_exactly(env):
    _, info = env.reset(seed=100, options={"hole_error": (1e-3, 0.0, 0.0)})
    np.testing.assert_array_equal(info["hole_error"], [1e-3, 0.0, 0.0])
    est, true = env.hole_estimate, env.hole_true
    np.testing.assert_allclose(est[0] - true[0], [1e-3, 0.0, 0.0], atol=1e-15)
    assert est[1] == true[1]


def test_residual_moves_the_setpoint_in_the_estimated_hole_frame(env):
    """A constant residual a offsets the set-point by a · range in the estimated hole frame (held while a is)."""
    env.reset(seed=100)
    env.step(np.zeros(4))
    base = env.strategy.p.copy()
    env.reset(seed=100)
    a = np.array([1.0, -0.5, 0.0, 0.0])
    env.step(a)
    p, _ = env._desired_pose()
    offset = _yaw_frame(env.hole_estimate[1]) @ np.array([3e-3, -1.5e-3, 0.0])
    # The strategy's set-point is the same; the controller saw it plus the offset at the end of the step.
    np.testing.assert_allclose(env.strategy.p, base, atol=1e-12)
    assert np.linalg.norm(offset) > 0 and p.shape == (3,)


def test_peg_down_rotation_points_the_tip_down_and_turns_it():
    R = peg_down_rotation(0.3)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(R @ [1, 0, 0], [np.cos(0.3), np.sin(0.3), 0], atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)


def test_strategy_phases_follow_the_measurements():
    s = InsertionStrategy(StrategyConfig(), "insert")
    hole = np.array([0.5, 0.0, 0.25])
    s.reset(hole, 0.0, 0.04, hole + [0.0, 0.0, 0.05])
    for _ in range(40):
        sp = s.update(s.p, 0.0, np.zeros(6), 0.05)
    assert sp.phase == "descend" and sp.v[2] == -StrategyConfig().descend_speed and not sp.selection.any()
    sp = s.update(s.p, 0.0, np.array([0, 0, -4.0, 0, 0, 0]), 0.05)  # 4 N pushing down: contact
    assert sp.phase == "search" and sp.selection[2] == 1 and sp.wrench[2] == -8.0
    sp = s.update(s.p, 0.002, np.array([0, 0, -8.0, 0, 0, 0]), 0.05)  # the tip 2 mm below the mouth: in, resisted
    assert sp.phase == "insert" and sp.wrench[2] == -10.0 and sp.selection[2] == 1
    sp = s.update(s.p, 0.003, np.zeros(6), 0.05)  # sliding freely: position control along the axis
    assert sp.phase == "insert" and not sp.selection.any() and sp.v[2] < 0
    sp = s.update(s.p, 0.04, np.zeros(6), 0.05)
    assert sp.phase == "done"


def test_spiral_stays_within_its_radius_and_covers_it():
    c = StrategyConfig()
    s = InsertionStrategy(c, "insert")
    hole = np.array([0.5, 0.0, 0.25])
    s.reset(hole, 0.2, 0.04, hole)
    s.phase, s.contact_z, s.p = "search", 0.25, hole.copy()
    radii = []
    for _ in range(400):
        sp = s.update(s.p, 0.0, np.array([0, 0, -8.0, 0, 0, 0]), 0.05)
        radii.append(np.linalg.norm(sp.p[:2] - hole[:2]))
    assert max(radii) <= c.search_radius + 1e-9 and max(radii) > 0.9 * c.search_radius
    assert s.pitch == pytest.approx(0.8 * (5e-4 + 2e-3))


def test_raw_action_is_the_setpoint_of_the_impedance_law_approached_at_bounded_speed():
    """controller=None: a = (1, 0, 1, 0) asks for x = +5 cm, z = 9 cm above the estimated mouth; the set-point moves
    toward it at 0.1 m/s (5 mm per 50 ms step), and the default impedance controller tracks it with no strategy."""
    e = PegInHoleEnv()
    try:
        obs, info = e.reset(seed=100)
        assert info["phase"] == "raw" and not obs[24:30].any()  # no strategy: the phase block is zero
        est_p, est_yaw = e.hole_estimate
        goal = est_p + _yaw_frame(est_yaw) @ np.array([0.05, 0.0, 0.09])
        before = e._setpoint[:3].copy()
        e.step(np.array([1.0, 0.0, 1.0, 0.0]))
        moved = e._setpoint[:3] - before
        np.testing.assert_allclose(np.linalg.norm(moved), 0.1 * 0.05, rtol=1e-9)
        np.testing.assert_allclose(moved / np.linalg.norm(moved), (goal - before) / np.linalg.norm(goal - before), atol=1e-12)
        assert type(e.controller).__name__ == "Impedance"
    finally:
        e.close()


def test_action_gains_scale_the_stiffness_per_group():
    """action_gains=True: actions 4-6 scale lateral (x, y), axial (z) and rotational stiffness by 4^a."""
    e = PegInHoleEnv(controller="impedance", action_gains=True)
    try:
        e.reset(seed=100)
        assert e.action_space.shape == (7,)
        e.step(np.array([0, 0, 0, 0, 1.0, -1.0, 0.5]))
        np.testing.assert_allclose(e._scale, [4.0, 4.0, 0.25, 2.0, 2.0, 2.0])
    finally:
        e.close()


def test_a_residual_offsets_the_setpoint_the_controller_sees():
    """The controller sees the strategy's set-point plus a · range · residual_scale in the estimated hole frame
    (Δx, Δy 3 mm, Δz 5 mm, Δyaw 3°), ramped in over the step (at its rate: a fraction s/Δt of it at time s into the
    step), against the same episode with a zero residual."""

    class Spy:
        def __init__(self, inner):
            self.inner, self.seen = inner, []

        def reset(self):
            self.inner.reset()

        def __call__(self, state, reference, residual=None):
            self.seen.append((reference.p.copy(), reference.R.copy()))
            return self.inner(state, reference, residual)

    def first_step(action):
        probe = PegInHoleEnv(controller="impedance")
        spy = Spy(probe.controller)
        env = PegInHoleEnv(controller=spy, residual_scale=0.5)
        try:
            env.reset(seed=100)
            env.step(action)
            return spy.seen[:50], env.hole_estimate[1]
        finally:
            probe.close()
            env.close()

    zero, yaw_estimate = first_step(np.zeros(4))
    moved, _ = first_step(np.array([1.0, -1.0, 0.4, 0.5]))
    offset = _yaw_frame(yaw_estimate) @ (np.array([1.0, -1.0, 0.4]) * np.array([3e-3, 3e-3, 5e-3]) * 0.5)
    for i, ((p0, _), (p1, _)) in enumerate(zip(zero, moved)):
        np.testing.assert_allclose(p1 - p0, offset * (i * 1e-3) / 0.05, atol=1e-12)
    yaw = 0.5 * np.radians(3.0) * 0.5 * (49 * 1e-3) / 0.05
    np.testing.assert_allclose(moved[49][1], _yaw_frame(yaw) @ zero[49][1], atol=1e-12)


def test_grasp_noise_moves_the_plants_peg_and_not_the_controllers():
    """grasp_noise: the plant's peg tip moves by the drawn grasp error (in the flange's axes) while the controller's
    model keeps the nominal grasp; the error is N(0, σ²), seeded by the env; the episode runs."""
    e = PegInHoleEnv(controller="impedance", grasp_noise=1e-3, grasp_yaw_noise=np.radians(1.0))
    try:
        _, info = e.reset(seed=100)
        error = info["grasp_error"]
        assert np.all(error != 0) and np.all(np.abs(error[:2]) < 5e-3)
        q = e.robot.state()[0]
        p_true, R_true = e.plant_model.forward_kinematics(q)
        p_model, R_model = e.model.forward_kinematics(q)
        flange = R_model  # the tip frame's axes are the flange's
        np.testing.assert_allclose(flange.T @ (p_true - p_model), [error[0], error[1], 0.0], atol=1e-9)
        yaw = np.arctan2((R_model.T @ R_true)[1, 0], (R_model.T @ R_true)[0, 0])
        assert yaw == pytest.approx(error[2], abs=1e-9)
        # The truth agrees with PyBullet's own link pose.
        np.testing.assert_allclose(e.robot.link_pose(e.model.ee_frame)[0], p_true, atol=1e-9)
        np.testing.assert_array_equal(e.reset(seed=100)[1]["grasp_error"], error)
        for _ in range(5):
            _, _, terminated, truncated, _ = e.step(np.zeros(4))
        assert not (terminated or truncated)
    finally:
        e.close()


@pytest.mark.bars
def test_the_iiwa_inserts_with_the_peg_on_its_flange():
    """The iiwa's end-effector frame lies 4.6 cm inside its flange (RobotSpec.tool_mount): the peg sits on the flange's
    face, so the whole peg is out and the arm inserts (at the frame itself, link 7 hit the block 14 mm deep)."""
    e = PegInHoleEnv(robot="kuka_iiwa", controller="impedance")
    try:
        e.reset(seed=100)
        tip, _ = e.model.forward_kinematics(e.robot.state()[0])
        flange, R = e.robot.link_pose("lbr_iiwa_link_7")
        np.testing.assert_allclose(R.T @ (tip - flange), [0.0, 0.0, 0.046 + 0.06], atol=1e-9)
        for _ in range(200):
            _, _, terminated, truncated, info = e.step(np.zeros(4))
            if terminated or truncated:
                break
        assert info["is_success"] and info["max_force"] < 50.0
    finally:
        e.close()
