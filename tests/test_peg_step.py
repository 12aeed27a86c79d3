"""PegInHole-v0's step code against its rules written out, in PyBullet, a few env steps each: what the strategy is
given (the encoders' reading, not the truth; the tip's yaw), the raw action's set-point map, and a residual that
changes between steps (its ramp and its rate in the controller's reference). Added for the survivors of
scripts/mutation.sh peg_env."""

from __future__ import annotations

import numpy as np
import pytest

import robot_envs  # noqa: F401
from robot_envs.envs.peg_in_hole import RESIDUAL_RANGE, SETPOINT_RANGE_XY, SETPOINT_YAW, PegInHoleEnv
from robot_envs.envs.peg_observation import START_HEIGHT


def _yaw_frame(yaw):
    """R_z(ψ), written out here (the env's own helper is under test)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Spy:
    """A controller wrapper that records the state and the reference of every call."""

    def __init__(self, inner):
        self.inner, self.seen, self.states = inner, [], []
        self.diagnostics = {}

    def reset(self):
        self.inner.reset()

    def __call__(self, state, reference, residual=None):
        self.seen.append(reference)
        self.states.append(state)
        return self.inner(state, reference, residual)


def test_the_strategy_gets_the_encoders_reading_and_its_yaw_not_the_truth():
    """With the encoders one env step late (delay = frame_skip samples, one a physics step), the tip the strategy is
    given at step n is the kinematics of the true q at the start of step n − 1, and its yaw that tip's yaw about z."""
    probe = PegInHoleEnv(controller="impedance")
    spy = Spy(probe.controller)
    env = PegInHoleEnv(controller=spy, sensor_timing={"encoders": {"delay": 50}})
    try:
        env.reset(seed=100)
        assert env.frame_skip == 50
        given, update = [], env.strategy.update
        env.strategy.update = lambda tip, depth, wrench, dt, tip_yaw=None: (given.append((tip.copy(), tip_yaw)),
                                                                             update(tip, depth, wrench, dt, tip_yaw))[1]
        true_q = []
        for _ in range(4):
            true_q.append(env.robot.state()[0].copy())
            env.step(np.zeros(4))
        for n in (2, 3):
            tip, R = env.model.forward_kinematics(true_q[n - 1])
            np.testing.assert_allclose(given[n][0], tip, atol=1e-12)
            assert abs(given[n][1] - np.arctan2(R[1, 0], R[0, 0])) < 1e-12
            now, _ = env.model.forward_kinematics(true_q[n])
            assert np.linalg.norm(now - tip) > 1e-4  # the arm moved over the step: the test can tell late from now
            np.testing.assert_array_equal(spy.states[50 * n].q, true_q[n - 1])  # the controller's reading too
        # No contact on the approach: the step's force and penetration records are zero (what PyBullet reports).
        _, _, _, _, info = env.step(np.zeros(4))
        assert not env.block.contact(env.robot)[0].any()
        assert info["max_force"] == info["max_impulse_force"] == info["max_penetration"] == info["penetration"] == 0.0
        np.testing.assert_array_equal(info["contact_force"], np.zeros(3))
    finally:
        env.close()
        probe.close()


def test_the_raw_action_maps_to_its_setpoint_and_arrives_without_overshoot():
    """controller=None: a = (a_x, a_y, a_z, a_ψ) asks for x = a_x·5 cm, y = a_y·5 cm and z from −(depth + 1 cm) at
    a_z = −1 to 9 cm at a_z = 1 in the estimated hole frame, yaw a_ψ·10°; the set-point gets there at ≤ 0.1 m/s
    and stays; the reference's yaw rate is zero (the raw yaw is a step, not a ramp)."""
    probe = PegInHoleEnv()
    spy = Spy(probe.controller)
    env = PegInHoleEnv(controller=None)
    env.controller = spy
    try:
        env.reset(seed=100)
        action = np.array([0.4, -0.2, 0.0, 1.0])
        est_p, est_yaw = env.hole_estimate
        z = -(env.depth + 0.01) + 0.5 * (0.09 + env.depth + 0.01)  # a_z = 0: the middle of the range
        goal = est_p + _yaw_frame(est_yaw) @ np.array([0.4 * SETPOINT_RANGE_XY, -0.2 * SETPOINT_RANGE_XY, z])
        assert np.linalg.norm(goal - env._setpoint[:3]) < 15 * 0.1 * env.control_dt  # reached within the steps below
        assert START_HEIGHT > z > 0  # above the mouth: no contact on the way
        for _ in range(15):
            env.step(action)
        np.testing.assert_allclose(env._setpoint[:3], goal, atol=1e-12)
        assert abs(env._setpoint[3] - SETPOINT_YAW) < 1e-15
        _, R = env._desired_pose()
        np.testing.assert_allclose(R, _yaw_frame(SETPOINT_YAW) @ env._R_hole, atol=1e-15)
        assert all(ref.v[5] == 0.0 for ref in spy.seen)
    finally:
        env.close()
        probe.close()


def test_a_residual_that_changes_between_steps_ramps_from_the_last_one_at_its_rate():
    """Step 2 of an approach (the strategy's set-point does not depend on the tip there): the controller's reference
    is the strategy's plus T(o₁ + (o₂ − o₁)s/Δt) in the estimated hole frame, its velocity the strategy's plus
    T(o₂ − o₁)/Δt, its yaw rate (ψ₂ − ψ₁)/Δt; o = a · range · residual_scale."""

    def two_steps(actions):
        probe = PegInHoleEnv(controller="impedance")
        spy = Spy(probe.controller)
        env = PegInHoleEnv(controller=spy, residual_scale=0.5)
        try:
            env.reset(seed=100)
            for a in actions:
                _, _, _, _, info = env.step(a)
                assert info["phase"] == "approach"
            return spy.seen[50:100], env.hole_estimate[1]
        finally:
            probe.close()
            env.close()

    a = np.array([0.2, 0.3, -0.4, 0.8])  # held: the second step's offset is constant, its yaw too
    held, yaw = two_steps([a, a])
    zero, _ = two_steps([np.zeros(4), np.zeros(4)])
    o = a * RESIDUAL_RANGE * 0.5
    for r0, r1 in zip(zero, held):
        np.testing.assert_allclose(r1.p - r0.p, _yaw_frame(yaw) @ o[:3], atol=1e-12)
        np.testing.assert_allclose(r1.R, _yaw_frame(o[3]) @ r0.R, atol=1e-12)
    a1, a2 = np.array([1.0, -1.0, 0.4, 0.5]), np.array([-0.5, 0.5, 1.0, -1.0])
    moved, _ = two_steps([a1, a2])
    o1, o2 = a1 * RESIDUAL_RANGE * 0.5, a2 * RESIDUAL_RANGE * 0.5
    F = _yaw_frame(yaw)
    for i, (r0, r1) in enumerate(zip(zero, moved)):
        s = i * 1e-3
        np.testing.assert_allclose(r1.p - r0.p, F @ (o1[:3] + (o2[:3] - o1[:3]) * s / 0.05), atol=1e-12)
        np.testing.assert_allclose(r1.v[:3] - r0.v[:3], F @ (o2[:3] - o1[:3]) / 0.05, atol=1e-9)
        assert abs(r1.v[5] - r0.v[5] - (o2[3] - o1[3]) / 0.05) < 1e-9


def test_every_observation_block_is_its_table_row_recomputed_from_pybullet():
    """After a few steps (the arm moving, the estimate off the true hole by its default noise), each block of the
    observation against PyBullet's tip link state (position, rotation, linear and angular velocity) expressed in the
    estimated hole frame H: p_tip = Hᵀ(p − p̂), e_R = Hᵀ log(R_h Rᵀ), v_tip = Hᵀ[ṗ; ω], the estimate's mouth and yaw,
    γ in H (moment about the tip), depth = ẑ − z, the phase's one-hot, q and q̇; and the goal (distance_to_goal) is
    90 % of the depth below the true mouth, on the true axis."""
    import pybullet as pb
    from scipy.spatial.transform import Rotation

    from robot_envs.tasks.insertion import PHASES, peg_down_rotation

    env = PegInHoleEnv(controller="impedance", ft_noise_std=0.0)
    try:
        env.reset(seed=101)
        for a in ([0.5, -0.5, 0.3, 0.8], [0.2, 0.4, -0.5, -0.6], [0.0, 0.3, 0.0, 0.9]):
            obs, _, _, _, info = env.step(np.array(a))
        q, qd = env.robot.state()
        s = pb.getLinkState(env.robot.body, env.robot.link_index["robot_envs_peg_tip"], computeLinkVelocity=1,
                            computeForwardKinematics=1, physicsClientId=env.robot._cid)
        p, R = env.robot.link_pose("robot_envs_peg_tip")
        v, w = np.array(s[6]), np.array(s[7])
        est_p, est_yaw = env.hole_estimate
        H = _yaw_frame(est_yaw)
        assert abs(est_yaw) > 0.01  # a frame that is not the world's
        np.testing.assert_allclose(obs[0:3], H.T @ (p - est_p), atol=2e-6)
        np.testing.assert_allclose(obs[3:6], H.T @ Rotation.from_matrix(peg_down_rotation(est_yaw) @ R.T).as_rotvec(), atol=2e-5)
        np.testing.assert_allclose(obs[6:9], H.T @ v, atol=2e-5)
        np.testing.assert_allclose(obs[9:12], H.T @ w, atol=2e-4)
        np.testing.assert_allclose(obs[12:17], np.r_[est_p, np.cos(est_yaw), np.sin(est_yaw)], atol=1e-6)
        gamma = info["wrench"]
        np.testing.assert_allclose(obs[17:23], np.r_[H.T @ gamma[:3], H.T @ gamma[3:]], atol=1e-5)
        assert abs(obs[23] - (est_p[2] - p[2])) < 2e-6
        np.testing.assert_array_equal(obs[24:30], np.eye(len(PHASES))[PHASES.index(info["phase"])])
        np.testing.assert_allclose(obs[30:], np.r_[q, qd], atol=1e-6)
        true_p, _ = env.hole_true
        goal = true_p - np.array([0.0, 0.0, 0.9 * env.depth])
        assert abs(info["distance_to_goal"] - np.linalg.norm(p - goal)) < 2e-6
    finally:
        env.close()


def test_the_press_goal_is_the_press_point_on_the_true_top_face():
    env = PegInHoleEnv(controller="impedance", task="press")
    try:
        env.reset(seed=100)
        _, _, _, _, info = env.step(np.zeros(4))
        true_p, true_yaw = env.hole_true
        goal = true_p + 0.03 * np.array([np.cos(true_yaw), np.sin(true_yaw), 0.0])  # press_offset 3 cm along H's x
        assert abs(true_yaw) > 0.01
        p, _ = env.robot.link_pose("robot_envs_peg_tip")
        assert abs(info["distance_to_goal"] - np.linalg.norm(p - goal)) < 2e-6
    finally:
        env.close()


def test_success_and_depth_are_judged_in_the_tilted_hole():
    """hole_tilt_noise: insertion_depth = −(R_blockᵀ(p_tip − p_mouth))_z with R_block the orientation PyBullet holds
    for the block's bodies (tilted), not the level hole's frame."""
    import pybullet as pb

    env = PegInHoleEnv(controller="impedance", hole_tilt_noise=0.1)
    try:
        env.reset(seed=100)
        _, _, _, _, info = env.step(np.zeros(4))
        assert np.linalg.norm(info["hole_tilt"]) > 0.05
        _, quat = pb.getBasePositionAndOrientation(env.block.bodies[0], physicsClientId=env.world.client)
        R_block = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        p, _ = env.robot.link_pose("robot_envs_peg_tip")
        true_p, true_yaw = env.hole_true
        tilted = -(R_block.T @ (p - true_p))[2]
        level = -(_yaw_frame(true_yaw).T @ (p - true_p))[2]
        assert abs(info["insertion_depth"] - tilted) < 2e-6 and abs(tilted - level) > 1e-4
    finally:
        env.close()


def test_success_thresholds_from_both_sides():
    """insert: the true tip inside the true hole's section ((size + clearance)/2 of its axis, each way) at ≥ 90 % of
    the depth below the true mouth; press: |−γ_z − F| ≤ 5 % of F. The tip is put there by the plant's inverse
    kinematics and the observation computed at that state (no physics step)."""
    from robot_envs.tasks.insertion import peg_down_rotation

    env = PegInHoleEnv(controller="impedance")
    try:
        env.reset(seed=100)
        q0, qd0 = env.robot.state()
        true_p, true_yaw = env.hole_true
        H, half = _yaw_frame(true_yaw), (env.peg_spec.size + env.clearance) / 2

        def success_at(local):
            q, ok = env.plant_model.inverse_kinematics(true_p + H @ local, peg_down_rotation(true_yaw), q0)
            assert ok
            return env._observe(q, np.zeros_like(qd0))[1]

        for depth, expected in [(0.9 * env.depth - 5e-4, False), (0.9 * env.depth + 5e-4, True)]:
            info = success_at(np.array([0.0, 0.0, -depth]))
            assert info["is_success"] is expected and abs(info["insertion_depth"] - depth) < 1e-6
        for axis in (0, 1):
            for lateral, expected in [(half - 2e-4, True), (half + 2e-4, False)]:  # the clearance is 0.5 mm
                local = np.array([0.0, 0.0, -env.depth])
                local[axis] = lateral
                assert success_at(local)["is_success"] is expected, (axis, lateral)
    finally:
        env.close()
    env = PegInHoleEnv(controller="impedance", task="press", force_setpoint=12.0)
    try:
        env.reset(seed=100)
        q, qd = env.robot.state()
        for fz, expected in [(-12.0 * 1.04, True), (-12.0 * 0.96, True), (-12.0 * 1.06, False), (-12.0 * 0.94, False), (12.0, False)]:
            env._gamma = np.array([0.0, 0.0, fz, 0.0, 0.0, 0.0])
            assert env._observe(q, qd)[1]["is_success"] is expected, fz
    finally:
        env.close()


def test_encoder_noise_reaches_the_strategys_kinematics():
    """encoder_noise_std σ = 1 mrad: the tip the strategy is given is the kinematics of a noisy q — off the true tip by
    about σ times the arm's reach (not 0, not centimetres)."""
    env = PegInHoleEnv(controller="impedance", encoder_noise_std=1e-3)
    try:
        env.reset(seed=100)
        given, update = [], env.strategy.update
        env.strategy.update = lambda tip, *a, **k: (given.append(tip.copy()), update(tip, *a, **k))[1]
        off = []
        for _ in range(3):
            q = env.robot.state()[0].copy()
            env.step(np.zeros(4))
            off.append(np.linalg.norm(given[-1] - env.model.forward_kinematics(q)[0]))
        assert all(1e-5 < d < 5e-3 for d in off), off
    finally:
        env.close()


def test_an_unstable_step_returns_the_last_observation():
    """A controller whose torque is NaN: the step is flagged unstable, truncated, and its observation is the last
    finite one (the table's promise: the observation stays finite)."""

    class Kick:
        diagnostics = {}

        def reset(self):
            pass

        def __call__(self, state, reference, residual=None):
            return np.full(len(state.q), np.nan)

    env = PegInHoleEnv(controller="impedance")
    try:
        first, _ = env.reset(seed=100)
        env.controller = Kick()
        obs, _, terminated, truncated, info = env.step(np.zeros(4))
        assert info["unstable"] and truncated and not terminated
        np.testing.assert_array_equal(obs, first)
        assert info["is_success"] is False and np.isnan([info["insertion_depth"], info["distance_to_goal"], info["normal_force"]]).all()
        assert info["wrench"].shape == (6,) and np.isnan(info["wrench"]).all()
        with pytest.raises(RuntimeError, match="the episode has ended"):
            env.step(np.zeros(4))
    finally:
        env.close()
    env = PegInHoleEnv(controller="impedance", episode_seconds=0.15)  # 3 env steps of 50 ms
    try:
        env.reset(seed=100)
        ends = [env.step(np.zeros(4))[3] for _ in range(3)]
        assert ends == [False, False, True]
    finally:
        env.close()


def test_the_reward_terms_are_written_out_and_a_force_limit_ends_the_episode():
    """r = −d/distance_scale − force_weight (peak/force_limit)² − action_weight ‖a‖²/dim a + success_bonus·success
    − force_limit_penalty·exceeded, each term in info["reward_<term>"] and their sum the reward, the peak being the
    step's 5 ms-mean contact force (info["contact_force"]); a step that exceeds force_limit ends the episode
    (truncated, penalised; a further step raises)."""
    env = PegInHoleEnv(controller="impedance", force_limit=4.0, distance_scale=0.07, force_weight=2.0, action_weight=0.3,
                       success_bonus=7.0, force_limit_penalty=11.0)
    try:
        env.reset(seed=100)
        forces, contact = [], env.block.contact
        env.block.contact = lambda robot: (lambda out: (forces.append(np.array(out[0], float)), out)[1])(contact(robot))
        a = np.array([0.5, -0.2, 0.1, 0.3])
        for _ in range(80):
            start = len(forces)
            _, reward, terminated, truncated, info = env.step(a)
            # The step's peak: the largest norm of the 5 ms (5-sample) mean of the block's force vector, and its mean.
            F = np.vstack([np.zeros((4, 3)), np.array(forces)])
            means = [F[k:k + 5].mean(axis=0) for k in range(start, len(forces))]
            k = int(np.argmax([np.linalg.norm(m) for m in means]))
            if np.linalg.norm(means[k]) > 0:
                np.testing.assert_allclose(info["contact_force"], means[k], rtol=0, atol=1e-12)
            peak = float(np.linalg.norm(info["contact_force"]))
            expected = {"distance": -info["distance_to_goal"] / 0.07, "force": -2.0 * (peak / 4.0) ** 2,
                        "action": -0.3 * float(a @ a) / 4, "success": 7.0 * info["is_success"],
                        "force_limit": -11.0 * info["force_limit_exceeded"], "unstable": 0.0}
            assert {k for k in info if k.startswith("reward_")} == {f"reward_{k}" for k in expected}
            for k, v in expected.items():
                assert abs(info[f"reward_{k}"] - v) < 1e-9, (k, info[f"reward_{k}"], v)
            assert abs(reward - sum(expected.values())) < 1e-9
            assert info["normal_force"] == pytest.approx(-info["wrench"][2], abs=1e-12)  # −f_z: pushing down is > 0
            np.testing.assert_array_equal(info["controller"]["drive_wrench"], env.controller.diagnostics["drive_wrench"])
            if truncated:
                break
        assert info["force_limit_exceeded"] and truncated and not terminated and peak > 4.0
        assert info["normal_force"] > 1.0  # in contact, pushing down on the block
        with pytest.raises(RuntimeError, match="the episode has ended"):
            env.step(a)
    finally:
        env.close()


def test_viscous_friction_reaches_the_plant_every_physics_step():
    """viscous_friction F_v: every physics step sends the controller's torque plus −F_v q̇ (the true velocity) to
    the plant, which the controller does not know."""
    env = PegInHoleEnv(controller="impedance", viscous_friction=3.0)
    try:
        env.reset(seed=100)
        sent, apply = [], env.robot.apply_torque
        env.robot.apply_torque = lambda tau, disturbance=None: (sent.append((disturbance, env.robot.state()[1].copy())),
                                                               apply(tau, disturbance))[1]
        env.step(np.zeros(4))
        assert len(sent) == env.frame_skip
        for disturbance, qd in sent:
            np.testing.assert_allclose(disturbance, -3.0 * qd, rtol=0, atol=1e-12)
        assert max(np.abs(qd).max() for _, qd in sent) > 1e-3  # the arm moves: the term is not zero
    finally:
        env.close()
