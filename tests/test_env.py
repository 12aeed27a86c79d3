"""robot_envs/JointTracking-v0: spaces, the seeded reference, the default references, torque modes, bad arguments,
divergence, isolation between envs, the uncertainty options and rendering. check_env, determinism, copies, the
zero action = the standalone controller and bad actions: tests/test_env_contract_table.py."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import robot_envs  # noqa: F401  (registers the env)
from robot_envs.core.control import JOINT_CONTROLLERS, JointReference, JointState
from robot_envs.core.robots import ROBOT_NAMES

ENV_ID = "robot_envs/JointTracking-v0"
N = 7  # panda


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def rollout(env, steps, seed=0, action=None):
    """(obs list, info list) for `steps` steps of a constant action (zeros by default); stops at truncation."""
    obs, _ = env.reset(seed=seed)
    n = env.action_space.shape[0]
    action = np.zeros(n) if action is None else action
    observations, infos = [obs], []
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(action)
        assert terminated is False
        observations.append(obs)
        infos.append(info)
        if truncated:
            break
    return observations, infos


# -- spaces (check_env, determinism, the zero action, bad actions: test_env_contract_table.py) ---------------
def test_spaces(make_env):
    env = make_env(ENV_ID, controller="computed_torque")
    assert env.action_space.shape == (N,) and env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    assert env.observation_space.shape == (6 * N,) and env.observation_space.dtype == np.float32
    u = env.unwrapped
    assert u.frame_skip == 20 and u.physics_dt == 1e-3 and u.episode_steps == 500


# -- seeding -------------------------------------------------------------------------------------------
def test_a_seed_fixes_the_whole_reference_and_a_new_seed_moves_it(make_env):
    env = make_env(ENV_ID, controller="computed_torque")
    u = env.unwrapped
    env.reset(seed=7)
    ref_a = [x.copy() for x in (u._ref_q, u._ref_qd, u._ref_qdd)]
    env.step(np.full(N, 0.3))  # something in between
    env.reset(seed=7)
    for a, b in zip(ref_a, (u._ref_q, u._ref_qd, u._ref_qdd)):
        np.testing.assert_array_equal(a, b)  # bit for bit: the same draws from the same seed
    env.reset(seed=8)
    assert np.abs(ref_a[0] - u._ref_q).max() > 1e-2


# -- the default references ----------------------------------------------------------------------------
SEEDS = (0, 1, 2, 3, 4)


def _limits_and_reference(env, seed):
    env.reset(seed=seed)
    u = env.unwrapped
    return u.robot.limits, u._ref_q, u._ref_qd


@pytest.mark.parametrize("seed", SEEDS)
def test_multisine_amplitude_speed_and_limits(make_env, seed):
    env = make_env(ENV_ID)
    lim, q, qd = _limits_and_reference(env, seed)
    cfg = env.unwrapped.trajectory_config
    # Where the limits allow an amplitude of 0.3 rad (range minus margins), every joint must swing ±0.3 rad.
    allowed = 0.5 * ((lim.upper - cfg.margin) - (lim.lower + cfg.margin)) >= 0.3
    assert allowed.all()  # the Panda's limits allow it on every joint
    amplitude = 0.5 * (q.max(axis=0) - q.min(axis=0))
    peak_speed = np.abs(qd).max(axis=0)
    assert np.all(q >= lim.lower) and np.all(q <= lim.upper)
    assert np.all(q >= lim.lower + cfg.margin - 1e-12) and np.all(q <= lim.upper - cfg.margin + 1e-12)
    assert np.all(peak_speed >= 0.5), f"peak |qd_ref| per joint {np.round(peak_speed, 3)}"
    assert np.all(amplitude[allowed] >= 0.3), f"reference amplitude per joint {np.round(amplitude, 3)} rad (seed {seed})"


@pytest.mark.parametrize("seed", SEEDS)
def test_quintic_inside_limits(make_env, seed):
    env = make_env(ENV_ID, trajectory="quintic")
    lim, q, qd = _limits_and_reference(env, seed)
    margin = env.unwrapped.trajectory_config.margin
    assert np.all(q >= lim.lower + margin - 1e-12) and np.all(q <= lim.upper - margin + 1e-12)
    assert np.all(np.isfinite(qd))
    assert np.abs(q - q[0]).max() > 0.1  # it moves


@pytest.mark.parametrize("trajectory", ["multisine", "quintic"])
def test_episode_starts_on_reference(make_env, trajectory):
    env = make_env(ENV_ID, controller="computed_torque", trajectory=trajectory)
    u = env.unwrapped
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        q, qd = u.robot.state()
        np.testing.assert_allclose(q, u._ref_q[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(qd, u._ref_qd[0], rtol=0, atol=1e-12)
        # The reference at t = 0 sampled again here (a 1-element array, not the env's whole time grid): equal up to the
        # float32 rounding of the observation (one float32 ulp, 2⁻²³ relative), not bit for bit.
        q_ref0, qd_ref0, qdd_ref0 = (x[0] for x in u.trajectory.sample(np.array([0.0])))
        for block, want in ((obs[:N], q_ref0), (obs[N:2 * N], qd_ref0), (obs[2 * N:3 * N], q_ref0),
                            (obs[3 * N:4 * N], qd_ref0), (obs[4 * N:5 * N], qdd_ref0)):
            np.testing.assert_allclose(block, want, rtol=2.0**-23, atol=1e-30)
        assert np.abs(obs[5 * N:]).max() <= 1e-6


# -- observation and info ------------------------------------------------------------------------------
@pytest.mark.parametrize("controller", ["computed_torque", "pd_gravity"])
def test_observation_and_info(make_env, controller):
    env = make_env(ENV_ID, controller=controller, controller_kwargs={"kp": 1e7, "kd": 1e5} if controller == "computed_torque" else None)
    u = env.unwrapped
    observations, infos = rollout(env, 60, seed=1, action=np.full(N, 0.5))
    for obs in observations:
        assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
        assert env.observation_space.contains(obs)
    for info in infos:
        assert {"tracking_error", "torque", "torque_variation", "unstable"} <= set(info)
        assert info["tracking_error"].shape == (N,) and info["torque"].shape == (N,)
        assert np.all(np.abs(info["torque"]) <= u.effort)
        assert info["torque_variation"] >= 0 and info["unstable"] is False
    if controller == "computed_torque":
        # These gains saturate the motors: the clipping must show in info["torque"].
        saturated = np.array([np.isclose(np.abs(i["torque"]), u.effort) for i in infos])
        assert saturated.any()


# -- raw torque mode -----------------------------------------------------------------------------------
def test_raw_torque_mode(make_env):
    env = make_env(ENV_ID)  # controller=None
    u = env.unwrapped
    env.reset(seed=0)
    a = np.array([0.1, -0.2, 0.05, -0.3, 0.25, -0.1, 0.02])
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["torque"], a * u.effort, rtol=0, atol=1e-12)

    # Beyond [-1, 1] the action is clipped: same step as ±1.
    big = np.array([3.0, -5.0, 1.5, -1.01, 2.0, -7.0, 100.0])
    results = []
    for action in (big, np.clip(big, -1, 1)):
        env.reset(seed=0)
        obs, reward, _, _, info = env.step(action)
        results.append((obs, reward, info["torque"]))
    np.testing.assert_allclose(results[0][2], np.sign(big) * u.effort, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][2], results[1][2])
    assert results[0][1] == results[1][1]


def test_residual_is_added_to_controller(make_env):
    env = make_env(ENV_ID, controller="computed_torque")
    u = env.unwrapped
    env.reset(seed=0)
    q, qd = u.robot.state()
    a = np.full(N, 0.5)
    # The first physics step's torque is the controller's plus the residual; compare the first step alone.
    env1 = make_env(ENV_ID, controller="computed_torque", control_dt=1e-3)
    env1.reset(seed=0)
    _, _, _, _, info = env1.step(a)
    ctrl = baselines.make("computed_torque", u.model, u.physics_dt)
    tau = ctrl(JointState(q, qd, 0.0), JointReference(u._ref_q[0], u._ref_qd[0], u._ref_qdd[0]))
    np.testing.assert_allclose(info["torque"], np.clip(tau + a * u.residual_scale * u.effort, -u.effort, u.effort), rtol=0, atol=1e-9)


# -- bad input -----------------------------------------------------------------------------------------
def test_unknown_robot():
    with pytest.raises(ValueError) as exc:
        make(robot="ur6")
    for name in ROBOT_NAMES:
        assert name in str(exc.value)


def test_missing_urdf_path():
    with pytest.raises(FileNotFoundError):
        make(robot="/nonexistent/arm.urdf")


def test_unknown_controller():
    with pytest.raises(ValueError) as exc:
        make(controller="lqr")
    for name in JOINT_CONTROLLERS:
        assert name in str(exc.value)


def test_unknown_controller_kwarg():
    with pytest.raises(ValueError) as exc:
        make(controller="pid", controller_kwargs={"kpp": 1.0})
    for key in ("kpp", "omega_n", "zeta", "kp", "ki", "kd"):
        assert key in str(exc.value)


def test_unknown_trajectory():
    with pytest.raises(ValueError) as exc:
        make(trajectory="circle")
    assert "multisine" in str(exc.value) and "quintic" in str(exc.value)


# -- divergence ----------------------------------------------------------------------------------------
class _NaNController:
    def reset(self):
        pass

    def __call__(self, state, reference, residual=None):
        return np.full(len(state.q), np.nan)


@pytest.mark.parametrize("kwargs", [
    dict(robot="panda", controller="computed_torque", controller_kwargs={"kd": -50.0}),
    dict(robot="kuka_iiwa", controller="computed_torque", controller_kwargs={"kp": 1e7, "kd": 1e5}),
    dict(robot="panda", controller="pid", controller_kwargs={"kd": -20.0}),
    dict(robot="panda", controller=_NaNController()),
], ids=["ct-negative-kd", "kuka-ct-1e7", "pid-negative-kd", "nan-controller"])
def test_divergence_truncates_unstable(make_env, kwargs):
    env = make_env(ENV_ID, **kwargs)
    u = env.unwrapped
    obs, infos = rollout(env, u.episode_steps, seed=0)
    last = infos[-1]
    assert len(infos) < u.episode_steps, "the episode ran to its end"
    assert last["unstable"] is True
    assert all(i["unstable"] is False for i in infos[:-1])
    assert np.all(np.isfinite(obs[-1])) and env.observation_space.contains(obs[-1])
    # A reset recovers a clean episode.
    obs0, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs0))
    np.testing.assert_allclose(u.robot.state()[0], u._ref_q[0], rtol=0, atol=1e-12)


def test_unstable_step_returns_fresh_observation(make_env):
    """Gymnasium: every call returns new observation data (users keep it in buffers)."""
    env = make_env(ENV_ID, robot="panda", controller="computed_torque", controller_kwargs={"kd": -50.0})
    observations, infos = rollout(env, 500, seed=0)
    assert infos[-1]["unstable"] is True
    np.testing.assert_array_equal(observations[-1], observations[-2])  # the last finite observation, repeated
    assert not np.shares_memory(observations[-1], observations[-2])


# -- isolation -----------------------------------------------------------------------------------------
def test_two_envs_interleaved_match_one_alone(make_env):
    steps = 40
    alone, _ = rollout(make_env(ENV_ID, controller="computed_torque"), steps, seed=11)
    alone_b, _ = rollout(make_env(ENV_ID, robot="kuka_iiwa", controller="pid"), steps, seed=12)

    env_a = make_env(ENV_ID, controller="computed_torque")
    env_b = make_env(ENV_ID, robot="kuka_iiwa", controller="pid")
    obs_a = [env_a.reset(seed=11)[0]]
    obs_b = [env_b.reset(seed=12)[0]]
    for _ in range(steps):
        obs_a.append(env_a.step(np.zeros(N))[0])
        obs_b.append(env_b.step(np.zeros(N))[0])
    np.testing.assert_array_equal(np.array(alone), np.array(obs_a))
    np.testing.assert_array_equal(np.array(alone_b), np.array(obs_b))


# -- uncertainty options -------------------------------------------------------------------------------
def _rms_error(env, steps, seed=0):
    _, infos = rollout(env, steps, seed=seed)
    return float(np.sqrt(np.mean(np.square([i["tracking_error"] for i in infos]))))


@pytest.fixture(scope="module")
def nominal_ct_rms():
    env = make(controller="computed_torque", episode_seconds=4.0)
    try:
        return _rms_error(env, 200)
    finally:
        env.close()


@pytest.mark.parametrize("kwargs", [{"payload_mass": 2.0}, {"model_mass_error": 0.2}, {"model_mass_error": -0.2}])
def test_model_uncertainty_increases_computed_torque_error(make_env, nominal_ct_rms, kwargs):
    rms = _rms_error(make_env(ENV_ID, controller="computed_torque", episode_seconds=4.0, **kwargs), 200)
    assert rms > 5 * nominal_ct_rms, (rms, nominal_ct_rms)


def test_payload_is_unknown_to_controller_model(make_env):
    u = make_env(ENV_ID, controller="computed_torque", payload_mass=2.0).unwrapped
    nominal = make_env(ENV_ID, controller="computed_torque").unwrapped
    q = u.model.home
    np.testing.assert_allclose(u.model.parameters(), nominal.model.parameters(), rtol=0, atol=1e-12)
    assert np.abs(u.plant_model.gravity(q) - u.model.gravity(q)).max() > 1.0


@pytest.mark.parametrize("kwargs", [
    {"viscous_friction": 0.5},
    {"coulomb_friction": [1.0, 1.0, 1.0, 1.0, 0.3, 0.3, 0.3]},
    {"torque_noise_std": 0.5},
    {"encoder_noise_std": 1e-4, "velocity_noise_std": 1e-3},
], ids=["viscous", "coulomb", "torque-noise", "sensor-noise"])
def test_friction_and_noise_deterministic_per_seed(make_env, kwargs):
    env = make_env(ENV_ID, controller="computed_torque", episode_seconds=2.0, **kwargs)
    nominal, _ = rollout(make_env(ENV_ID, controller="computed_torque", episode_seconds=2.0), 100, seed=0)
    runs = [rollout(env, 100, seed=s) for s in (0, 0, 1)]
    (obs0, info0), (obs1, info1), (obs2, _) = runs
    assert all(np.all(np.isfinite(o)) for o in obs0) and not any(i["unstable"] for i in info0)
    np.testing.assert_array_equal(np.array(obs0), np.array(obs1))
    np.testing.assert_array_equal(np.array([i["torque"] for i in info0]), np.array([i["torque"] for i in info1]))
    assert not np.array_equal(np.array(obs0), np.array(obs2))
    # The option has an effect.
    assert not np.array_equal(np.array(obs0), np.array(nominal))


def test_invalid_uncertainty_values():
    for kwargs in ({"payload_mass": -1.0}, {"model_mass_error": -1.0}, {"viscous_friction": -0.1},
                   {"torque_noise_std": -1.0}, {"control_dt": 0.0015}):
        with pytest.raises(ValueError):
            make(**kwargs)


# -- rendering -----------------------------------------------------------------------------------------
def test_render_rgb_array(make_env):
    env = make_env(ENV_ID, render_mode="rgb_array", controller="computed_torque")
    env.reset(seed=0)
    env.step(np.zeros(N))
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 0 and frame.shape[1] > 0
    assert frame.std() > 0  # not a blank image


# -- input validation, reward and info details ----------------------------------------------------------
@pytest.mark.parametrize("options, match", [
    ({"initial_error": np.nan}, "finite"),
    ({"initial_error": [0.1, 0.2]}, "7 values"),
    ({"initial_error": 10.0}, "outside their limits"),
])
def test_bad_initial_error(make_env, options, match):
    env = make_env(ENV_ID, controller="pd_gravity")
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize("kwargs, match", [
    ({"viscous_friction": [1.0, 2.0]}, "viscous_friction must be a scalar or a vector of 7"),
    ({"coulomb_friction": np.nan}, "coulomb_friction must be finite"),
    ({"controller": "pd_gravity", "controller_kwargs": {"kp": [1.0, 2.0, 3.0]}}, "gain 'kp' must be a scalar or a vector of 7"),
    ({"trajectory_kwargs": {"amplitud": 0.3}}, "valid: amplitude"),
    ({"trajectory_kwargs": {"amplitude": -0.1}}, "amplitude must be >= 0"),
    ({"error_scale": 0.0}, "error_scale"),
])
def test_bad_kwargs_name_the_problem(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make(**kwargs)


class _WrongShape:
    def reset(self):
        pass

    def __call__(self, state, reference, residual=None):
        return np.zeros(3)


def test_controller_output_of_wrong_shape_is_named(make_env):
    env = make_env(ENV_ID, controller=_WrongShape())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\); expected \(7,\)"):
        env.step(np.zeros(N, dtype=np.float32))


def test_first_step_torque_variation_starts_at_first_torque(make_env):
    """No jump from an imaginary zero torque at the episode start is counted as chattering."""
    env = make_env(ENV_ID, controller="computed_torque")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(N, dtype=np.float32))
    torques = env.unwrapped.step_torques
    expected = np.abs(np.diff(torques, axis=0)).sum()
    assert info["torque_variation"] == pytest.approx(expected, rel=1e-12)
    assert info["torque_variation"] < 0.5 * np.abs(torques[0]).sum()


def test_saturation_is_reported(make_env):
    env = make_env(ENV_ID, controller=None)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(N, dtype=np.float32))
    assert info["saturation"] == 1.0
    env2 = make_env(ENV_ID, controller="computed_torque")
    env2.reset(seed=0)
    _, _, _, _, info2 = env2.step(np.zeros(N, dtype=np.float32))
    assert info2["saturation"] == 0.0


def test_reward_is_tracking_dominated_at_the_baseline(make_env):
    """At the computed-torque baseline the error term, not the effort term, sets the reward, and it is
    the documented −error_weight·RMS/error_scale."""
    env = make_env(ENV_ID, controller="computed_torque")
    env.reset(seed=0)
    for _ in range(10):
        _, reward, _, _, info = env.step(np.zeros(N, dtype=np.float32))
    e = info["tracking_error"]
    assert reward == pytest.approx(-np.sqrt(np.mean(e**2)) / 0.01, rel=1e-9)
    a = np.full(N, 0.5, dtype=np.float32)
    _, reward_a, _, _, info = env.step(a)
    e = info["tracking_error"]
    assert reward_a == pytest.approx(-np.sqrt(np.mean(e**2)) / 0.01 - 1e-3 * 0.25, rel=1e-9)
