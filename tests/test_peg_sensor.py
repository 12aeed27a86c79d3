"""PegInHole's F/T sensor driver: in motion and in contact against PyBullet's contact forces, its noise and its filter."""

from __future__ import annotations

import numpy as np
import pytest

from robot_envs.core.urdf import FT_JOINT
from robot_envs.envs.peg_in_hole import PegInHoleEnv
from robot_envs.sim.sensors import MOMENT_NOISE_ARM, ForceTorqueSensor, low_pass_gain, shift_moment


def _run(env, seed, steps):
    """Zero-action env steps; at every physics step, the driver's γ (its update right after the step) and the block's
    contact wrench about the tip with the tip's speed, from PyBullet's contact points — independent of the joint's
    reaction the driver reads."""
    env.reset(seed=seed)
    truth, gammas = [], []
    block, robot, model, sensor = env.block, env.robot, env.model, env.sensor
    step, update = env.world.step, sensor.update

    def logged_step():
        step()
        q, qd = robot.state()
        tip, _, J = model.ee_kinematics(q)
        f, mu = block.contact_wrench(robot, tip)
        truth.append((np.r_[f, mu], float(np.linalg.norm(J[:3] @ qd))))

    def logged_update(*args):
        gammas.append(update(*args))
        return gammas[-1]

    env.world.step, sensor.update = logged_step, logged_update
    try:
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(np.zeros(4))
            if terminated or truncated:
                break
    finally:
        env.world.step, sensor.update = step, update
    return truth, gammas


@pytest.mark.bars
def test_compensated_reading_is_the_contact_wrench_in_motion_and_in_contact():
    """An ideal sensor (no noise, no filter) on an insertion with the default estimate error (descent, spiral
    search on the chamfer, insertion): the driver's γ — the joint's reaction minus the peg's load predicted by the
    model — equals the wrench the peg exerts on the block from PyBullet's contact points, about the tip: within
    0.01 N and 2 mN·m in contact (measured 0.6 mN, 0.33 mN·m over 82 physics steps in contact), and within 5 mN of
    zero in free motion at up to 0.11 m/s (measured 0.45 mN); at every physics step, the reading against that step's contacts."""
    env = PegInHoleEnv(controller="impedance", ft_noise_std=0.0, ft_cutoff_hz=float("inf"))
    try:
        truth, gammas = _run(env, 100, 200)
        contact = [(g, t[0]) for g, t in zip(gammas, truth) if np.linalg.norm(t[0][:3]) > 1.0]
        free = [(g, t[0], t[1]) for g, t in zip(gammas, truth) if not t[0].any()]
        assert len(contact) > 10 and len(free) > 10 and max(v for *_, v in free) > 0.05
        for g, w in contact:
            np.testing.assert_allclose(g[:3], w[:3], atol=0.01)
            np.testing.assert_allclose(g[3:], w[3:], atol=2e-3)
        for g, _, _ in free:
            assert np.abs(g[:3]).max() < 5e-3
        assert env.sensor.alpha == 1.0
    finally:
        env.close()


def test_noise_has_the_stated_std_and_the_filter_shrinks_it_as_a_first_order_low_pass():
    """At rest in free space: the unfiltered noise has std σ on each force axis and σ · 0.01 m on each moment axis;
    through the low-pass, the std of white noise becomes σ √(α / (2 − α)) (the stationary variance of
    y_k = (1 − α) y_{k−1} + α x_k). 4000 samples: the std estimates are within 5 %."""
    sigma = 0.2
    for cutoff in (float("inf"), 100.0):
        env = PegInHoleEnv(controller="impedance", ft_noise_std=sigma, ft_cutoff_hz=cutoff)
        try:
            env.reset(seed=100)
            sensor, robot, model = env.sensor, env.robot, env.model
            q, qd = robot.state()
            # A raw reading that is the peg's own load exactly: what remains after compensation is the noise.
            force, moment = model.subtree_load(q, qd, np.zeros(env.n), FT_JOINT)
            readings = np.array([sensor.update(force, moment, q, qd, np.zeros(env.n)) for _ in range(4000)])[200:]
            a = sensor.alpha
            scale = 1.0 if a == 1.0 else np.sqrt(a / (2 - a))
            std = readings.std(axis=0)
            np.testing.assert_allclose(std[:3], sigma * scale, rtol=0.05)
            np.testing.assert_allclose(std[3:], sigma * MOMENT_NOISE_ARM * scale, rtol=0.05)
            assert np.abs(readings.mean(axis=0)[:3]).max() < 4 * sigma * scale / np.sqrt(200)
        finally:
            env.close()


@pytest.mark.parametrize("cutoff", [10.0, 100.0])
def test_low_pass_step_response_has_the_time_constant_of_its_cutoff(cutoff):
    """y after a unit step reaches 1 − e^{−t/τ} at t = k·dt with τ = 1/(2π f_c): the discrete filter is exact for a
    piecewise-constant input."""
    dt, alpha = 1e-3, low_pass_gain(cutoff, 1e-3)
    y, tau = 0.0, 1.0 / (2 * np.pi * cutoff)
    for k in range(1, 200):
        y += alpha * (1.0 - y)
        assert y == pytest.approx(1 - np.exp(-k * dt / tau), rel=1e-12)
    assert low_pass_gain(float("inf"), dt) == 1.0


# -- gaps found by scripts/mutation.sh sensors (mutants that survived the tests above) -----------------------------
def test_shift_moment_is_the_moment_of_the_force_about_the_new_point():
    """μ_P = μ_O + (O − P) × f, against numpy's cross product on random vectors (every component)."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        f, mu, origin, point = rng.uniform(-1.0, 1.0, (4, 3))
        np.testing.assert_allclose(shift_moment(f, mu, origin, point), mu + np.cross(origin - point, f), atol=1e-14)


@pytest.fixture(scope="module")
def peg_model():
    env = PegInHoleEnv(controller="impedance")
    env.reset(seed=100)
    q, qd = env.robot.state()
    yield env.model, q, qd
    env.close()


def test_the_driver_checks_its_arguments_and_defaults_to_an_ideal_sensor(peg_model):
    model, q, qd = peg_model
    with pytest.raises(ValueError, match="ft_noise_std must be >= 0 N, got -0.1"):
        ForceTorqueSensor(model, FT_JOINT, 1e-3, noise_std=-0.1)
    with pytest.raises(ValueError, match=r"ft_cutoff_hz must be > 0 Hz \(inf: no filter\), got 0.0"):
        ForceTorqueSensor(model, FT_JOINT, 1e-3, cutoff_hz=0.0)
    assert ForceTorqueSensor(model, FT_JOINT, 1e-3, cutoff_hz=0.5).alpha == pytest.approx(1 - np.exp(-np.pi * 1e-3), rel=1e-12)
    ideal = ForceTorqueSensor(model, FT_JOINT, 1e-3)
    assert not ideal.noise.any() and ideal.alpha == 1.0
    # No noise: nothing is drawn (the generator may even be absent).
    force, moment = np.array([1.0, -2.0, 3.0]), np.array([0.1, 0.2, -0.3])
    np.testing.assert_allclose(ideal.update(force, moment, q, qd, np.zeros(len(q))),
                               ideal.compensate(force, moment, q, qd, np.zeros(len(q))), atol=1e-12)


def test_the_filter_starts_at_the_first_reading_and_the_noise_is_independent_per_axis(peg_model):
    """The low-pass's state is the first reading itself (no transient from zero at an episode's start), then
    y_k = y_{k−1} + α(x_k − y_{k−1}); the noise's six axes are independent draws from the generator given."""
    model, q, qd = peg_model
    sensor = ForceTorqueSensor(model, FT_JOINT, 1e-3, cutoff_hz=50.0)
    zero = np.zeros(len(q))
    x = [sensor.compensate(np.array([0.0, 0.0, -f]), np.zeros(3), q, qd, zero) for f in (5.0, 9.0)]
    np.testing.assert_allclose(sensor.update(np.array([0.0, 0.0, -5.0]), np.zeros(3), q, qd, zero), x[0], atol=1e-12)
    np.testing.assert_allclose(sensor.update(np.array([0.0, 0.0, -9.0]), np.zeros(3), q, qd, zero),
                               x[0] + sensor.alpha * (x[1] - x[0]), atol=1e-12)
    noisy = ForceTorqueSensor(model, FT_JOINT, 1e-3, noise_std=0.2, rng=np.random.default_rng(1))
    force, moment = model.subtree_load(q, qd, zero, FT_JOINT)
    readings = np.array([noisy.update(force, moment, q, qd, zero) for _ in range(3000)])
    corr = np.corrcoef(readings.T)
    assert np.abs(corr - np.eye(6)).max() < 0.08
