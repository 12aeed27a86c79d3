"""Sensor timing (robot_envs.sim.sensor_timing): the hold, delay, noise, bias and drift of one sample stream against
their rules written out and their statistics; and in the envs, each sensor's timing lands where the docs say — the
encoders' reading of the controller, the F/T driver's raw input, the camera's pixels — and the default is the old
env bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import robot_envs  # noqa: F401
from robot_envs.sim.sensor_timing import SensorTiming, TimedSensor, sensor_timings


def stream(timing: SensorTiming, values, seed: int = 0, dt: float = 1e-3):
    sensor = TimedSensor(timing)
    rng = np.random.default_rng(seed)
    out = [sensor.reset(values[0], rng, dt, 0)]
    out += [sensor.read(v, k) for k, v in enumerate(values[1:], start=1)]
    return np.array(out)


@pytest.mark.parametrize("period, delay", [(1, 0), (1, 3), (4, 0), (3, 2)])
def test_hold_and_delay_follow_their_rule(period, delay):
    """At tick k the reading is the value sampled at tick p·(⌊k/p⌋ − d), the first sample before that."""
    values = np.arange(40.0)[:, None]
    got = stream(SensorTiming(period=period, delay=delay), values)[:, 0]
    expected = [max(period * (k // period - delay), 0) for k in range(40)]
    np.testing.assert_array_equal(got, expected)  # exact: the values themselves are passed on


def test_a_second_read_in_the_same_tick_returns_the_same_reading():
    sensor = TimedSensor(SensorTiming(noise_std=1.0))
    sensor.reset(np.zeros(2), np.random.default_rng(0), 1e-3, 0)
    first = sensor.read(np.zeros(2), 1)
    assert sensor.read(np.ones(2), 1) is first


@pytest.mark.bars
def test_noise_bias_and_drift_statistics():
    """σ_n: the white noise of a constant; σ_b: one offset per episode; σ_d: a random walk of variance σ_d² t."""
    noisy = stream(SensorTiming(noise_std=0.2), np.zeros((20000, 1)))[:, 0]
    assert np.std(noisy) == pytest.approx(0.2, rel=0.03) and abs(np.mean(noisy)) < 0.01
    assert abs(np.corrcoef(noisy[1:], noisy[:-1])[0, 1]) < 0.03
    biases = np.array([stream(SensorTiming(bias_std=0.5), np.zeros((5, 1)), seed=s)[:, 0] for s in range(2000)])
    assert np.all(biases == biases[:, :1])  # constant within an episode
    assert np.std(biases[:, 0]) == pytest.approx(0.5, rel=0.05)
    ends = np.array([stream(SensorTiming(drift_std=2.0), np.zeros((401, 1)), seed=s, dt=1e-3)[-1, 0] for s in range(2000)])
    assert np.var(ends) == pytest.approx(2.0**2 * 0.4, rel=0.1)  # t = 400 ticks × 1 ms


def test_the_identity_draws_nothing_and_bad_input_names_the_valid_choices():
    assert SensorTiming().identity and not SensorTiming(delay=1).identity
    with pytest.raises(ValueError, match="unknown sensor 'gyro' in sensor_timing; this env's sensors: encoders"):
        sensor_timings({"gyro": {}}, {"encoders": "[q; q̇]"})
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['lag'\] in sensor_timing\['encoders'\]; valid: period, delay"):
        sensor_timings({"encoders": {"lag": 2}}, {"encoders": "[q; q̇]"})
    with pytest.raises(ValueError, match="delay must be an int >= 0"):
        SensorTiming(delay=-1)
    with pytest.raises(ValueError, match="period must be an int >= 1"):
        SensorTiming(period=0)
    with pytest.raises(ValueError, match="noise_std must be >= 0"):
        SensorTiming(noise_std=-0.1)


class Recorder:
    """A controller wrapper that records the state the law gets and the true state at the same call."""

    def __init__(self, law, robot):
        self.law, self.robot, self.measured, self.true = law, robot, [], []
        self.diagnostics = {}

    def reset(self):
        self.law.reset()

    def __call__(self, state, reference, residual=None):
        self.measured.append(np.r_[state.q, state.qd])
        self.true.append(np.concatenate(self.robot.state()))
        return self.law(state, reference, residual)


@pytest.mark.parametrize("timing", [{"delay": 3}, {"period": 4}])
def test_the_encoders_timing_reaches_the_controller(timing):
    env = gym.make("robot_envs/JointTracking-v0", controller="computed_torque", sensor_timing={"encoders": timing},
                   disable_env_checker=True).unwrapped
    env.reset(seed=100)
    env.controller = recorder = Recorder(env.controller, env.robot)
    for _ in range(3):
        env.step(np.zeros(7, dtype=np.float32))
    env.close()
    measured, true = np.array(recorder.measured), np.array(recorder.true)
    p, d = timing.get("period", 1), timing.get("delay", 0)
    # the reset's sample is tick 0 of the reading; the first step's first call is tick 0 again (the same physics step)
    for k in range(len(measured)):
        np.testing.assert_array_equal(measured[k], true[max(p * (k // p - d), 0)])


def test_the_ft_timing_delays_the_drivers_raw_input():
    env = gym.make("robot_envs/PegInHole-v0", controller="impedance", sensor_timing={"ft": {"delay": 5}},
                   disable_env_checker=True).unwrapped
    env.reset(seed=100)
    raw, fed = [], []
    wrench, update = env.robot.wrench, env.sensor.update
    env.robot.wrench = lambda joint: (lambda f, m: (raw.append(np.r_[f, m]), (f, m))[1])(*wrench(joint))
    env.sensor.update = lambda force, moment, *a: (fed.append(np.r_[force, moment]), update(force, moment, *a))[1]
    for _ in range(2):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    env.close()
    raw, fed = np.array(raw), np.array(fed)
    assert len(raw) == len(fed) == 100
    np.testing.assert_array_equal(fed[5:], raw[:-5])


def test_the_camera_timing_delays_the_pixels_the_controller_gets():
    env = gym.make("robot_envs/VisualServo-v0", controller="ibvs_mean", mount="free", features="exact",
                   sensor_timing={"camera": {"delay": 2}}, disable_env_checker=True).unwrapped
    _, info = env.reset(seed=100)
    truth, given = [info["true_pixels"]], []
    law = env.controller

    class Spy:
        diagnostics = {}

        def reset(self):
            law.reset()

        def __call__(self, state, reference, residual=None):
            given.append(state.pixels.copy())
            return law(state, reference, residual)

    env.controller = Spy()
    for _ in range(6):
        _, _, terminated, _, info = env.step(np.zeros(6, dtype=np.float32))
        truth.append(info["true_pixels"])
    env.close()
    for k, pixels in enumerate(given):
        np.testing.assert_array_equal(pixels, truth[max(k - 2, 0)])


@pytest.mark.parametrize("env_id, kwargs, sensor", [("robot_envs/JointTracking-v0", {"controller": "computed_torque"}, "encoders"),
                                                    ("robot_envs/PegInHole-v0", {"controller": "impedance"}, "ft"),
                                                    ("robot_envs/VisualServo-v0", {"controller": "ibvs_mean", "mount": "free"}, "camera")])
def test_an_identity_timing_is_the_env_without_timing_bit_for_bit(env_id, kwargs, sensor):
    def rollout(**extra):
        env = gym.make(env_id, disable_env_checker=True, **kwargs, **extra)
        obs, _ = env.reset(seed=101)
        out = [obs]
        rng = np.random.default_rng(0)
        for _ in range(8):
            obs, reward, *_ = env.step((0.3 * rng.standard_normal(env.action_space.shape)).astype(np.float32))
            out += [obs, np.array([reward])]
        env.close()
        return np.concatenate([np.ravel(o) for o in out])

    np.testing.assert_array_equal(rollout(), rollout(sensor_timing={sensor: {"period": 1, "delay": 0}}))


def test_per_channel_values_must_match_the_sensors_channels():
    with pytest.raises(ValueError, match="noise_std has 3 values; this sensor has 2 channels"):
        TimedSensor(SensorTiming(noise_std=(1.0, 2.0, 3.0))).reset(np.zeros(2), np.random.default_rng(0), 1e-3)


# -- gaps found by scripts/mutation.sh sensor_timing (mutants that survived the tests above) ---------------------------
def test_the_hold_counts_periods_from_the_reset_tick():
    """An env resets its sensors at the world's step count (≠ 0 from the second episode on): the samples are then taken
    at ticks start + k·period, not at multiples of the period; reset's default tick is 0."""
    values = np.arange(60.0)[:, None]
    for start, period in [(7, 3), (5, 4)]:
        sensor = TimedSensor(SensorTiming(period=period))
        got = [sensor.reset(values[start], np.random.default_rng(0), 1e-3, start)[0]]
        got += [sensor.read(values[k], k)[0] for k in range(start + 1, 40)]
        expected = [start + period * ((k - start) // period) for k in range(start, 40)]
        np.testing.assert_array_equal(got, expected)  # exact: the values themselves are passed on
    sensor = TimedSensor(SensorTiming(period=3))
    sensor.reset(values[0], np.random.default_rng(0), 1e-3)
    assert sensor.read(values[3], 3)[0] == 3.0  # a new sample at tick 3 of an episode started at tick 0


def test_the_bias_is_drawn_independently_per_channel():
    biases = np.array([stream(SensorTiming(bias_std=0.5), np.zeros((2, 2)), seed=s)[0] for s in range(2000)])
    assert abs(np.corrcoef(biases[:, 0], biases[:, 1])[0, 1]) < 0.08
    np.testing.assert_allclose(np.std(biases, axis=0), 0.5, rtol=0.06)


@pytest.mark.parametrize("name", ["noise_std", "drift_std"])
def test_noise_and_drift_are_drawn_independently_per_channel(name):
    """Two channels of one sensor get independent draws (correlation ≈ 0, each with the stated std), not one draw
    shared by every channel."""
    got = stream(SensorTiming(**{name: 1.0}), np.zeros((4001, 2)))
    x = got if name == "noise_std" else np.diff(got, axis=0)  # the drift's increments are the white part
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.06
    step = 1.0 if name == "noise_std" else np.sqrt(1e-3)  # σ_d √dt per tick
    np.testing.assert_allclose(np.std(x, axis=0), step, rtol=0.05)


def test_a_timing_without_noise_bias_or_drift_draws_no_random_number():
    """Hold and delay alone consume nothing of the env's generator (its later draws, e.g. the next episode's, are the
    same as without a timing)."""
    rng, fresh = np.random.default_rng(3), np.random.default_rng(3)
    sensor = TimedSensor(SensorTiming(period=2, delay=3))
    sensor.reset(np.ones(4), rng, 1e-3, 0)
    for k in range(1, 20):
        sensor.read(np.full(4, float(k)), k)
    assert rng.bit_generator.state == fresh.bit_generator.state


def test_bad_sensor_timing_entries_name_every_sensor_and_the_type_given():
    sensors = {"encoders": "[q; q̇]", "ft": "γ"}
    with pytest.raises(ValueError, match=r"this env's sensors: encoders \(\[q; q̇\]\), ft \(γ\)$"):
        sensor_timings({"gyro": {}}, sensors)
    with pytest.raises(ValueError, match=r"sensor_timing\['ft'\] must be a SensorTiming or a dict of its fields, got int"):
        sensor_timings({"ft": 3}, sensors)


@pytest.mark.parametrize("kwargs, message", [
    ({"period": 2.5}, "period must be an int >= 1"), ({"period": True}, "period must be an int >= 1"),
    ({"delay": 1.0}, "delay must be an int >= 0"), ({"delay": False}, "delay must be an int >= 0"),
    ({"noise_std": np.inf}, "noise_std must be >= 0 and finite"), ({"bias_std": (0.1, np.nan)}, "bias_std must be >= 0 and finite"),
    ({"drift_std": [[0.1, 0.2]]}, "drift_std must be >= 0 and finite")])
def test_timing_fields_are_checked_for_type_finiteness_and_shape(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SensorTiming(**kwargs)
