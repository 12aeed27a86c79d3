"""The drive train (issue 21) under PegInHole and VisualServo, in PyBullet: the links move by the drive's law (the
rotors' inertia in PyBullet's own acceleration), the motor-side observation block, the motor encoders reaching the
controller and the planner, a zero residual = the baseline written out, a static contact force unchanged by the
rotors, the baselines' successes on a drive, and bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robot_envs.core.control import InteractionReference, InteractionState
from robot_envs.core.urdf import FT_JOINT
from robot_envs.envs.peg_in_hole import PegInHoleEnv
from robot_envs.envs.peg_observation import _yaw_frame
from robot_envs.envs.visual_servo import VisualServoEnv
from robot_envs.tasks.insertion import InsertionStrategy
from tests._peg import successes

DT = 1e-3


class Recorder:
    """Per physics step of the env's own loop: the link state the step starts from, the drive's mean current ī and link
    torque τ_l, the joint-side command τ_c, and the link velocity after PyBullet's step."""

    def __init__(self, env):
        self.rows, robot, world = [], env.robot, env.world
        apply, step = robot.apply_torque, world.step

        def recorded_apply(tau, *args):
            applied = apply(tau, *args)
            q, qd = robot._step_state()
            d = env.drive_train
            self.rows.append({"q": q.copy(), "qd": qd.copy(), "tau_c": applied.copy(), "i_mean": d.mean_current.copy(),
                              "tau_l": d.tau_l.copy()})
            return applied

        def recorded_step():
            step()
            self.rows[-1]["qd_next"] = robot.state()[1].copy()

        robot.apply_torque, world.step = recorded_apply, recorded_step


def drive_law_residual(env, rows):
    """Per recorded step, the law written out from the drive's parameters (notes ch. 4, rigid): with τ_d = n K ī −
    n²D_m q̇, the arm with its rotors obeys (B(q) + n²J_m) q̈ + n(q, q̇) = τ_d, and the links were sent τ_d − n²J_m q̈
    (q̈ PyBullet's, (q̇⁺ − q̇)/dt). Returns (the two residuals' largest, the largest n²J_m q̈: the rotors' share)."""
    d, m = env.drive_train, env.plant_model
    n = np.array([j.n for j in d.drives])
    K, J_m, D_m = (np.array([getattr(j, name) for j in d.drives]) for name in ("K", "J_m", "D_m"))
    worst_motion = worst_sent = share = 0.0
    for r in rows:
        qdd = (r["qd_next"] - r["qd"]) / DT
        tau_d = n * K * r["i_mean"] - n**2 * D_m * r["qd"]
        B = pin.crba(m.pin_model, m.data, r["q"])
        B = np.triu(B) + np.triu(B, 1).T
        motion = (B + np.diag(n**2 * J_m)) @ qdd + pin.nonLinearEffects(m.pin_model, m.data, r["q"], r["qd"]) - tau_d
        worst_motion = max(worst_motion, np.abs(motion).max())
        worst_sent = max(worst_sent, np.abs(r["tau_l"] - (tau_d - n**2 * J_m * qdd)).max())
        share = max(share, np.abs(n**2 * J_m * qdd).max())
    return worst_motion, worst_sent, share


# -- PegInHole ------------------------------------------------------------------------------------------------
def test_peg_links_move_by_the_rigid_drives_law():
    """Free space (the approach): PyBullet's arm accelerates as the arm with its rotors under the drive's torque, and
    is sent τ_d − n²J_m q̈; the rotors' share is far above the residual (a drive that did not reach the plant, or
    dropped n²J_m, fails)."""
    env = PegInHoleEnv(controller="impedance", drive="rigid")
    try:
        env.reset(seed=0)
        recorder = Recorder(env)
        for _ in range(4):
            _, _, _, _, info = env.step(np.zeros(4))
        assert info["phase"] == "approach" and not info["unstable"]
        motion, sent, share = drive_law_residual(env, recorder.rows)
        assert len(recorder.rows) == 200
        assert motion < 1e-6 and sent < 1e-9, (motion, sent)
        assert share > 1e-2, share
    finally:
        env.close()


@pytest.mark.parametrize("drive", ["rigid", "elastic"])
def test_peg_observation_has_the_motor_block_and_everyone_reads_the_motor_encoders(drive):
    """Shape 30 + 5n; the motor block is n q (rigid) or the drive's state; the joint block, the controller's state and
    the strategy's tip are the motor encoders q_m/n (elastic: off the links' q by the transmission's twist)."""
    seen_q, tips = [], []
    env = PegInHoleEnv(controller="impedance", drive=drive)
    try:
        obs, _ = env.reset(seed=1)
        n = env.n
        assert obs.shape == (65,) and env.observation_space.shape == (65,)
        law = env.controller
        env.controller = lambda state, reference, residual: (seen_q.append(state.q.copy()), law(state, reference, residual))[1]
        update = env.strategy.update
        env.strategy.update = lambda tip, *args: (tips.append(tip.copy()), update(tip, *args))[1]
        d = env.drive_train
        for _ in range(3):
            encoders = d.encoders(*env.robot.state())[0].copy()
            obs, *_ = env.step(np.zeros(4))
        q, qd = env.robot.state()
        q_enc, qd_enc = d.encoders(q, qd)
        np.testing.assert_allclose(tips[-1], env.model.forward_kinematics(encoders)[0], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(seen_q[-50], encoders)
        np.testing.assert_allclose(obs[30:30 + n], q_enc, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(obs[30 + n:30 + 2 * n], qd_enc, rtol=1e-6, atol=1e-6)
        q_m, qd_m, i = obs[30 + 2 * n:30 + 3 * n], obs[30 + 3 * n:30 + 4 * n], obs[30 + 4 * n:]
        if drive == "rigid":
            np.testing.assert_allclose(q_m, d.ratio * q, rtol=1e-6)
            np.testing.assert_allclose(qd_m, d.ratio * qd, rtol=1e-6, atol=1e-5)
        else:
            np.testing.assert_allclose(q_m, d.q_m, rtol=1e-6)
            np.testing.assert_allclose(qd_m, d.qd_m, rtol=1e-6, atol=1e-5)
            np.testing.assert_allclose(q_enc, d.q_m / d.ratio, rtol=1e-12)
            assert np.abs(q_enc - q).max() > 1e-5  # the twist under gravity: the test can tell encoders from links
        np.testing.assert_allclose(i, d.current, rtol=1e-6)
        assert np.abs(i).max() > 0.01
    finally:
        env.close()


@pytest.mark.bars
def test_peg_zero_residual_on_a_rigid_drive_is_the_baseline_written_out():
    """The strategy every 50 ms, the controller, the F/T driver and the physics every millisecond, the rigid drive fed
    the last step's unmodelled torque τ_u = B(q)q̈ + n(q, q̇) − τ_l (RNEA of the plant, q̈ PyBullet's): the joint
    positions after each env step, bit for bit, through the first contacts (descend and insert)."""
    seed, steps = 101, 40
    env = PegInHoleEnv(controller="impedance", drive="rigid", ft_noise_std=0.0)
    try:
        env.reset(seed=seed)
        robot, model, ctrl, sensor, world, drive = env.robot, env.model, env.controller, env.sensor, env.world, env.drive_train
        plant, data = env.plant_model.pin_model, env.plant_model.pin_model.createData()
        strategy = InsertionStrategy(env.strategy_config, env.task, env.force_setpoint, env.clearance, env.chamfer)
        est_p, est_yaw = env.hole_estimate
        strategy.reset(est_p, est_yaw, env.depth, model.forward_kinematics(robot.state()[0])[0])
        gamma, external, expected, phases, peak = np.zeros(6), np.zeros(env.n), [], set(), 0.0
        frame = _yaw_frame(est_yaw)
        for step in range(steps):
            q, qd = robot.state()
            tip, R = model.forward_kinematics(q)
            sp = strategy.update(tip, est_p[2] - tip[2], gamma, 0.05, np.arctan2(R[1, 0], R[0, 0]))
            phases.add(sp.phase)
            for i in range(50):
                ref = InteractionReference(sp.p + sp.v * (i * DT), sp.R, np.r_[sp.v, 0, 0, 0], np.zeros(6), sp.wrench,
                                           sp.selection, frame, np.ones(6))
                robot.apply_torque(ctrl(InteractionState(q, qd, (50 * step + i) * DT, gamma), ref, None), None, external)
                world.step()
                q1, qd1 = robot.state()
                external = pin.rnea(plant, data, q, qd, (qd1 - qd) / DT) - drive.tau_l
                peak = max(peak, np.abs(external).max())
                gamma = sensor.update(*robot.wrench(FT_JOINT), q, qd, (qd1 - qd) / DT)
                q, qd = q1, qd1
            expected.append(q.copy())
        assert {"descend", "insert"} <= phases and peak > 0.1  # in contact: τ_u is at work
        env.reset(seed=seed)
        for step in range(steps):
            env.step(np.zeros(4))
            np.testing.assert_array_equal(env.robot.state()[0], expected[step], err_msg=f"step {step}")
    finally:
        env.close()


def press_force(drive: str, estimate: bool = True, seconds: float = 3.0) -> float:
    """The true normal force the peg presses on the block (N), mean over the last second of a `press` episode under
    impedance (set-point 10 N); estimate=False drops the rigid coupling's unmodelled torque."""
    env = PegInHoleEnv(controller="impedance", task="press", drive=drive, episode_seconds=seconds)
    try:
        env.reset(seed=0)
        if not estimate:
            env._unmodelled = lambda q, qd, qd_next, tau: np.zeros(env.n)
        contact, forces = env.block.contact, []

        def recorded(robot):
            f, depth = contact(robot)
            forces.append(-f[2])
            return f, depth

        env.block.contact = recorded
        while True:
            *_, terminated, truncated, info = env.step(np.zeros(4))
            if terminated or truncated:
                break
        assert info["phase"] == "press" and not info["unstable"]
        return float(np.mean(forces[-1000:]))
    finally:
        env.close()


@pytest.mark.bars
def test_peg_a_static_contact_force_does_not_feel_the_rotors():
    """Statics do not depend on inertia: pressing 10 N through a rigid drive gives the direct drive's force (measured
    10.000 N direct, 10.004 rigid). Without the unmodelled torque in the rotors' q̈ the rotors take the share
    n²J_m/(B + n²J_m) of the holding torque: off by more than 10 % (measured 7.14 N)."""
    direct = press_force("direct")
    assert abs(direct - 10.0) < 0.1
    assert abs(press_force("rigid") - direct) < 0.02 * direct
    assert abs(press_force("rigid", estimate=False) - direct) > 0.1 * direct


@pytest.mark.bars
@pytest.mark.parametrize("drive", ["rigid", "elastic"])
def test_peg_impedance_inserts_on_a_drive(drive):
    """The impedance baseline, unchanged, inserts on seeds 0-2 through either drive (measured: seeds 0-4 all inserted,
    direct, rigid and elastic; docs/drive_train.md)."""
    assert successes((0, 1, 2), drive=drive) == 3


def test_peg_rcc_runs_on_a_drive():
    """The RCC's passive joints behind the drive: the plant's model for the rigid coupling has the tool rigid, and the
    passive joints' reaction reaches the rotors' q̈ through the unmodelled torque; a few steps stay stable."""
    env = PegInHoleEnv(controller="impedance", compliance="rcc", drive="rigid")
    try:
        env.reset(seed=0)
        for _ in range(3):
            _, _, _, _, info = env.step(np.zeros(4))
        assert not info["unstable"] and env.robot.passive_indices
    finally:
        env.close()


def test_peg_a_grasp_reload_keeps_the_drive_on_the_new_arm():
    """grasp_noise reloads the arm at each reset: the drive follows it (the new Robot's apply_torque goes through it)."""
    env = PegInHoleEnv(controller="impedance", drive="rigid", grasp_noise=1e-3)
    try:
        env.reset(seed=0)
        assert env.robot.drive is env.drive_train
        recorder = Recorder(env)
        env.step(np.zeros(4))
        motion, _, share = drive_law_residual(env, recorder.rows)
        assert motion < 1e-6 and share > 1e-3
    finally:
        env.close()


@pytest.mark.parametrize("env_class", [PegInHoleEnv, VisualServoEnv])
@pytest.mark.parametrize("kwargs, match", [
    (dict(drive="geared"), "unknown drive 'geared'; choose one of: 'direct', 'rigid', 'elastic'"),
    (dict(drive="direct", drive_params={"ratio": 50}), "drive_params given with drive='direct'"),
    (dict(drive="rigid", drive_params={"gear_ratio": 50}), r"unknown drive_params key\(s\) \['gear_ratio'\]"),
])
def test_bad_drive_arguments_name_the_choices(env_class, kwargs, match):
    with pytest.raises(ValueError, match=match):
        env_class(**kwargs)


# -- VisualServo ----------------------------------------------------------------------------------------------
def test_visual_servo_refuses_a_drive_on_the_free_camera():
    with pytest.raises(ValueError, match="drive='rigid' needs an arm: the free camera is kinematic"):
        VisualServoEnv(mount="free", drive="rigid")


def test_visual_servo_links_move_by_the_rigid_drives_law():
    env = VisualServoEnv(controller="ibvs_mean", features="exact", drive="rigid")
    try:
        env.reset(seed=0)
        recorder = Recorder(env)
        for _ in range(3):
            env.step(np.zeros(6))
        motion, sent, share = drive_law_residual(env, recorder.rows)
        assert len(recorder.rows) == 120
        assert motion < 1e-6 and sent < 1e-9, (motion, sent)
        assert share > 1e-2, share
    finally:
        env.close()


@pytest.mark.parametrize("drive", ["rigid", "elastic"])
def test_visual_servo_observation_and_the_servo_read_the_motor_encoders(drive):
    """6n + 5m; the joint block and the controller's state are q_m/n; the motor block n q (rigid) or the drive's."""
    env = VisualServoEnv(controller="ibvs_mean", features="exact", drive=drive)
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (59,) and env.observation_space.shape == (59,)
        for _ in range(2):
            obs, *_ = env.step(np.zeros(6))
        d, m = env.drive_train, 7
        q, qd = env.robot.state()
        q_enc, _ = d.encoders(q, qd)
        np.testing.assert_array_equal(env._state.q, q_enc)
        np.testing.assert_allclose(obs[24:24 + m], q_enc, rtol=1e-6, atol=1e-7)
        q_m = d.ratio * q if drive == "rigid" else d.q_m
        np.testing.assert_allclose(obs[24 + 2 * m:24 + 3 * m], q_m, rtol=1e-6)
        np.testing.assert_allclose(obs[24 + 4 * m:], d.current, rtol=1e-6)
        if drive == "elastic":
            assert np.abs(q_enc - q).max() > 1e-5
    finally:
        env.close()


@pytest.mark.parametrize("drive", ["rigid", "elastic"])
def test_visual_servo_converges_as_fast_on_a_drive(drive):
    """The servo that knows its rotors makes the drive all but transparent to the camera: ibvs_mean reaches 1 px in
    the direct drive's frames (+ 2). Measured, seeds 0-2: 16, 11, 13 frames direct, the same rigid, 16, 10, 13 elastic;
    the servo without n²J_m, n²D_m in its model: 44 and 76 frames, and seed 0 not within the 10 s."""
    frames = {}
    for kind in ("direct", drive):
        env = VisualServoEnv(controller="ibvs_mean", features="exact", drive=kind)
        try:
            env.reset(seed=0)
            for frame in range(1, 40):
                *_, terminated, truncated, info = env.step(np.zeros(6))
                if terminated or truncated:
                    break
            assert info["is_success"], kind
            frames[kind] = frame
        finally:
            env.close()
    assert frames[drive] <= frames["direct"] + 2, frames
