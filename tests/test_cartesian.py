"""robot_envs/CartesianTracking-v0 in real PyBullet: spaces, start on the path, residual spaces, bad input, the
obstacle rule, divergence; and the issue's closed-loop bars (accuracy, redundancy objectives, cyclic drift,
regulation, leaving the workspace) with numeric bounds. check_env, determinism, copies and the zero action =
baseline: tests/test_env_contract_table.py."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import robot_envs  # noqa: F401  (registers the env)
from robot_envs.core.seeds import EVALUATION_SEEDS

ENV_ID = "robot_envs/CartesianTracking-v0"
LAP_STEPS = 200  # 4 s at 50 Hz
#: The bars run on the evaluation seeds (one of them where a whole episode per seed would be too slow).
SEED = EVALUATION_SEEDS[0]
OUT_OF_REACH = dict(path="line", radius=0.45, frequency=0.1, cycles=2, path_kwargs={"plane": "xz", "placement_spread": 0.0})


def run(env, seed=SEED, options=None, action=None):
    """Infos of a whole episode (zero action by default), with the reset info first."""
    _, info = env.reset(seed=seed, options=options)
    infos = [info]
    action = np.zeros(env.action_space.shape) if action is None else action
    while True:
        obs, _, terminated, truncated, info = env.step(action)
        assert terminated is False and np.all(np.isfinite(obs))
        infos.append(info)
        if truncated:
            return infos


def series(infos, key):
    return np.array([i[key] for i in infos[1:]])


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# -- API ----------------------------------------------------------------------------------------------
def test_spaces_and_observation_layout(make_env):
    env = make_env(ENV_ID, controller="clik_pinv")
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == (52,) and env.action_space.shape == (7,)
    u = env.unwrapped
    q, qd = u.robot.state()
    np.testing.assert_allclose(obs[:7], q, rtol=1e-6)
    np.testing.assert_allclose(obs[14:17], u._ref_p[0], rtol=1e-6)  # x: p (start on the path)
    assert abs(np.linalg.norm(obs[17:21]) - 1) < 1e-6 and obs[17:21] @ u._quat_ref > 0  # quaternion (x, y, z, w)
    np.testing.assert_allclose(obs[21:27], u._ref_v[0], atol=1e-6)  # ẋ = J q̇(0) = x̄̇(0)
    np.testing.assert_allclose(obs[46:52], 0, atol=1e-6)  # pose error
    assert info["position_error"] < 1e-9 and info["orientation_error"] < 1e-9


def test_seeds_move_the_path(make_env):
    env = make_env(ENV_ID, controller="clik_pinv", cycles=1)
    env.reset(seed=4)
    c4 = env.unwrapped.path.centre.copy()
    env.reset(seed=5)
    assert np.linalg.norm(c4 - env.unwrapped.path.centre) > 1e-3


def test_residual_acts_in_the_controllers_command_space(make_env):
    kin = make_env(ENV_ID, controller="clik_pinv", cycles=1)
    assert kin.unwrapped.command_space == "joint_velocity"
    a = np.zeros(7)
    a[0] = 1.0
    kin.reset(seed=0)
    kin.step(a)
    u = kin.unwrapped
    # q̇_r carries the residual a · residual_scale · velocity limit on joint 1.
    assert u.controller.qd_r[0] == pytest.approx(u.residual_scale * u.robot.limits.velocity[0], abs=0.05)
    dyn = make_env(ENV_ID, controller="osc_inverse_dynamics", cycles=1)
    assert dyn.unwrapped.command_space == "torque"
    np.testing.assert_allclose(dyn.unwrapped._action_scale, 0.1 * dyn.unwrapped.effort)
    raw = make_env(ENV_ID, cycles=1)
    np.testing.assert_allclose(raw.unwrapped._action_scale, raw.unwrapped.effort)


# -- bad input ------------------------------------------------------------------------------------------
def test_a_controller_of_the_other_env_is_named_as_such():
    with pytest.raises(ValueError, match=r"'clik_pinv' is a CartesianTracking-v0 controller\); choose one of: pid"):
        gym.make("robot_envs/JointTracking-v0", controller="clik_pinv")
    with pytest.raises(ValueError, match=r"'pd_gravity' is a JointTracking-v0 controller\); choose one of: clik_pinv"):
        gym.make(ENV_ID, controller="pd_gravity")


@pytest.mark.parametrize("kwargs, match", [
    ({"path": "spiral"}, "circle, lemniscate, line, random"),
    ({"controller": "computed_torque"}, "clik_pinv"),
    ({"controller": "clik_nullspace", "controller_kwargs": {"objective": "reach"}}, "manipulability, joint_limits, obstacle"),
    ({"controller": "clik_pinv", "controller_kwargs": {"gain": 3}}, "valid: omega_n"),
    ({"controller_kwargs": {"k": 3}}, "without a controller"),
    ({"radius": -1}, "radius"),
    ({"path_kwargs": {"radius": 0.2}}, "as env arguments"),
    ({"path_kwargs": {"plane": "uv"}}, "plane"),
    ({"obstacle": True, "obstacle_radius": 0}, "obstacle_radius"),
    ({"initial_arm_angle": float("nan")}, "initial_arm_angle"),
    ({"obstacle": "yes"}, "obstacle must be True or False"),
    ({"controller": "clik_pinv", "controller_kwargs": {"k": 2000}}, "k·dt"),
    ({"controller": "clik_pinv", "controller_kwargs": {"tracking_gap_bound": 0.0}}, "tracking_gap_bound"),
    ({"controller": "clik_pinv", "controller_kwargs": {"max_correction_rate": 0.0}}, "max_correction_speed and max_correction_rate must be > 0"),
    ({"controller": "clik_dls", "controller_kwargs": {"task_feedback": "pose"}}, "measured, reference"),
    ({"controller": "osc_pd_gravity", "controller_kwargs": {"damping": "joint"}}, "error, velocity"),
])
def test_bad_arguments_name_the_problem(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **kwargs)


@pytest.mark.parametrize("options, match", [({"initial_offset": [0.1]}, "3 finite values"), ({"start": 1}, "initial_offset")])
def test_bad_reset_options(make_env, options, match):
    with pytest.raises(ValueError, match=match):
        make_env(ENV_ID).reset(seed=0, options=options)


def test_obstacle_objective_without_obstacle_is_named():
    with pytest.raises(ValueError, match="obstacle=True"):
        gym.make(ENV_ID, controller="clik_nullspace", controller_kwargs={"objective": "obstacle"})


def test_quaternion_observation_is_continuous_near_the_pandas_hand_down_home(make_env):
    """The Panda's home orientation has w ≈ 0: a w ≥ 0 sign rule would flip all four components on tiny
    rotations. Under random residuals the measured quaternion must move smoothly."""
    env = make_env(ENV_ID, controller="clik_pinv", cycles=1)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    previous = None
    for _ in range(100):
        obs, *_ = env.step(rng.uniform(-1, 1, 7))
        if previous is not None:
            assert np.linalg.norm(obs[17:21] - previous) < 0.2
        previous = obs[17:21].copy()


@pytest.mark.parametrize("seed", [4, 21])
def test_obstacle_rule_redraws_placements_where_the_elbow_moves_too_little(make_env, seed):
    env = make_env(ENV_ID, controller="clik_pinv", obstacle=True, cycles=1)
    _, info = env.reset(seed=seed)
    assert info["obstacle_clearance"] > 0.005


def test_unreachable_initial_arm_angle_is_named(make_env):
    with pytest.raises(ValueError, match="initial_arm_angle 3.0 rad is not reachable"):
        make_env(ENV_ID, initial_arm_angle=3.0).reset(seed=0)


def test_zero_initial_offset_starts_at_rest(make_env):
    env = make_env(ENV_ID, controller="clik_pinv", cycles=1)
    _, info = env.reset(seed=0, options={"initial_offset": [0.0, 0.0, 0.0]})
    assert np.all(info["qd"] == 0) and info["position_error"] < 1e-9
    _, info = env.reset(seed=0)
    assert np.linalg.norm(info["qd"]) > 0.1  # on the path, moving with it


def test_six_joint_arm_has_no_redundancy_to_use():
    from robot_envs.core.robots import ROBOT_NAMES

    if "ur5" not in ROBOT_NAMES:
        pytest.skip("ur5 needs the optional example-robot-data (in the test extra)")
    with pytest.raises(ValueError, match="7 joints"):
        gym.make(ENV_ID, robot="ur5", controller="clik_augmented")
    with pytest.raises(ValueError, match="7-joint"):
        gym.make(ENV_ID, robot="ur5", initial_arm_angle=0.3)


# -- the bars -------------------------------------------------------------------------------------
@pytest.mark.parametrize("controller, position_bound", [("clik_pinv", 1e-5), ("osc_inverse_dynamics", 5e-5)])
@pytest.mark.bars
def test_default_circle_accuracy_after_the_first_lap(make_env, controller, position_bound):
    """The issue's bar is 1 mm / 0.01 rad; the bounds are near the measured 2.1e-6 m (clik_pinv: the task loop
    closed on the measured pose) and 2.0e-5 m (osc_inverse_dynamics)."""
    infos = run(make_env(ENV_ID, controller=controller))
    pos, ori = series(infos, "position_error")[LAP_STEPS:], series(infos, "orientation_error")[LAP_STEPS:]
    assert len(pos) == 2 * LAP_STEPS
    assert rms(pos) <= position_bound and rms(ori) <= 1e-5, (rms(pos), rms(ori))
    if controller == "clik_pinv":  # free of contact, the anti-windup bound (0.05 rad) never acts
        assert max(i["controller"]["tracking_gap"] for i in infos[1:]) <= 1e-3
        assert not any(i["controller"]["reference_held"] for i in infos[1:])


@pytest.mark.parametrize("controller", ["clik_pinv", "clik_dls"])
@pytest.mark.parametrize("seed, cycles", [(0, 2)] + [(s, 1) for s in EVALUATION_SEEDS])
@pytest.mark.bars
def test_clik_reference_does_not_wind_up_against_the_obstacle(make_env, controller, seed, cycles):
    """Blocked by the sphere, the unbounded q_r integrated the measured task error: on seed 0 (2 laps) it ran
    1.36 rad ahead of q with the torque at the limits and the joints at 2.8× their speed limits. Held within
    0.05 rad of q: the gap ≤ 0.1 rad and the joints within their URDF limits, while the arm does hit the sphere."""
    env = make_env(ENV_ID, controller=controller, obstacle=True, cycles=cycles)
    infos = run(env, seed=seed)
    gap = max(i["controller"]["tracking_gap"] for i in infos[1:])
    speed = (np.abs(series(infos, "qd")) / env.unwrapped.robot.limits.velocity).max()
    assert series(infos, "collision").sum() >= 20
    assert gap <= 0.1 and speed <= 1.0, (gap, speed)


@pytest.mark.bars
def test_pseudo_inverse_is_not_repeatable_and_augmented_is(make_env):
    """Cyclic drift ‖q(kT) − q((k−1)T)‖ over 3 laps (the README's 10-lap figure comes from `robot-envs evaluate`)."""
    drift = {}
    for name in ("clik_pinv", "clik_augmented"):
        q = series(run(make_env(ENV_ID, controller=name)), "q")
        ends = q[LAP_STEPS - 1::LAP_STEPS]
        drift[name] = np.linalg.norm(np.diff(ends, axis=0), axis=1).max()
    assert drift["clik_augmented"] <= 1e-6 and drift["clik_pinv"] >= 1e-3, drift


@pytest.mark.bars
def test_null_space_manipulability_raises_the_minimum(make_env):
    """The README's elbow_out figures: per evaluation seed, the path's min manipulability with the projected
    gradient over clik_pinv's; ≥ 1.2× on the mean, and a raise on every seed (the gradient is local: measured
    1.46× / 1.31× / 1.12× on seeds 100 / 101 / 102, where the start posture is nearer a local maximum)."""
    ratios = []
    for seed in EVALUATION_SEEDS:
        w = {name: series(run(make_env(ENV_ID, controller=name, controller_kwargs=kw, initial_arm_angle=0.3), seed=seed), "manipulability").min()
             for name, kw in (("clik_pinv", None), ("clik_nullspace", {"objective": "manipulability"}))}
        ratios.append(w["clik_nullspace"] / w["clik_pinv"])
    assert np.mean(ratios) >= 1.2 and min(ratios) >= 1.1, ratios


@pytest.mark.bars
def test_null_space_joint_limits_raises_the_minimum_margin(make_env):
    m = {name: series(run(make_env(ENV_ID, controller=name, controller_kwargs=kw, initial_arm_angle=1.0)), "joint_limit_margin").min()
         for name, kw in (("clik_pinv", None), ("clik_nullspace", {"objective": "joint_limits"}))}
    assert m["clik_nullspace"] >= m["clik_pinv"] + 0.03, m


@pytest.mark.parametrize("seed", EVALUATION_SEEDS)
@pytest.mark.bars
def test_obstacle_rule_puts_the_sphere_in_the_pinv_elbows_way_and_null_space_avoids_it(make_env, seed):
    """clik_pinv's contacts over one lap are in the windup test above; here: clear at the start, and the
    obstacle objective avoids the sphere for the evaluation case's 3 laps (no contact step) at 2.1e-6 m RMS."""
    env = make_env(ENV_ID, controller="clik_nullspace", controller_kwargs={"objective": "obstacle"}, obstacle=True)
    avoid = run(env, seed=seed)
    assert avoid[0]["obstacle_clearance"] > 0.005  # the rule's start clearance
    assert not series(avoid, "collision").any() and series(avoid, "obstacle_clearance").min() > 0
    assert rms(series(avoid, "position_error")[LAP_STEPS:]) <= 1e-5


@pytest.mark.bars
def test_osc_pd_gravity_regulates_and_comes_to_rest_within_5_s(make_env):
    env = make_env(ENV_ID, controller="osc_pd_gravity", radius=0.0, frequency=1 / 6, cycles=1)
    infos = run(env, options={"initial_offset": [0.05, -0.05, 0.05, 0.1, 0.0, 0.0]})
    assert infos[0]["position_error"] > 0.08
    t = series(infos, "time")
    ok = (series(infos, "position_error") <= 1e-3) & (np.linalg.norm(series(infos, "qd"), axis=1) < 1e-3)
    settled = t[np.nonzero(~ok)[0][-1] + 1]
    assert ok[-1] and settled <= 5.0, settled


@pytest.mark.bars
def test_leaving_the_workspace_dls_stays_bounded_and_pinv_fails(make_env):
    with pytest.warns(UserWarning, match="no reachable placement"):
        dls = run(make_env(ENV_ID, controller="clik_dls", **OUT_OF_REACH))
    limit = 2.175  # every Panda arm joint's velocity limit ≥ this
    assert not dls[-1]["unstable"] and dls[-1]["path_reachable"] is False
    assert np.abs(series(dls, "qd")).max() <= limit
    assert series(dls, "manipulability").min() < 1e-3  # it did go through the stretched-arm singularity
    assert any(i["controller"]["damping"] > 0 for i in dls[1:])
    with pytest.warns(UserWarning):
        pinv = run(make_env(ENV_ID, controller="clik_pinv", **OUT_OF_REACH))
    # The undamped pseudo-inverse fails at the stretched-arm singularity: J† spikes q̇_r there. The anti-windup
    # band keeps it from diverging (it was truncated as unstable before the band), but the joints pass 4× their
    # limits (measured 4.5× on the Panda's 2.175 rad/s joints, where DLS stays within 1×).
    assert not pinv[-1]["unstable"] and np.all(np.isfinite(series(pinv, "q")))
    assert np.abs(series(pinv, "qd")).max() >= 4 * limit


@pytest.mark.bars
def test_feedback_free_acceleration_feedforward_tames_encoder_noise(make_env):
    """Differentiating K x̃ amplifies encoder noise by K/dt; differentiate_feedback=False leaves it out."""
    out = {}
    for flag in (True, False):
        env = make_env(ENV_ID, controller="clik_pinv", controller_kwargs={"differentiate_feedback": flag}, cycles=1,
                          encoder_noise_std=1e-4)
        infos = run(env)
        out[flag] = (np.mean(series(infos, "torque_variation")[50:]), rms(series(infos, "position_error")[50:]))
    assert out[False][0] * 10 < out[True][0], out
    assert out[False][1] < 1e-4 and out[True][1] < 1e-4, out
