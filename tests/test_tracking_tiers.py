"""The tracking tiers' causes land where robot_envs.tasks.tiers' tables say: the payload in the plant and not in the
controller's model, the friction in the plant, the encoders one physics step late with the stated noise, and (the
elastic tier) the controller fed the motor encoders q_m/n, not the links' q."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import robot_envs  # noqa: F401
from robot_envs.tasks.tiers import TIERS, TRACKING_ELASTIC, TRACKING_HARD


def _mass(model) -> float:
    return float(sum(inertia.mass for inertia in model.pin_model.inertias))


@pytest.mark.parametrize("env_id", ["robot_envs/JointTracking-hard-v0", "robot_envs/CartesianTracking-hard-v0",
                                    "robot_envs/CartesianTracking-elastic-v0"])
def test_payload_and_friction_land_in_the_plant_only(env_id):
    env = gym.make(env_id, disable_env_checker=True).unwrapped
    try:
        assert _mass(env.plant_model) - _mass(env.model) == pytest.approx(TRACKING_HARD["payload_mass"], abs=1e-9)
        np.testing.assert_allclose(env.viscous, TRACKING_HARD["viscous_friction"], rtol=1e-12)
        np.testing.assert_allclose(env.coulomb, TRACKING_HARD["coulomb_friction"], rtol=1e-12)
        assert (env.drive_train is not None) == env_id.endswith("elastic-v0")
    finally:
        env.close()


def test_the_elastic_tier_is_the_hard_tier_on_elastic_joints():
    assert TIERS["cartesian"]["elastic"] == TRACKING_ELASTIC == {**TRACKING_HARD, "drive": "elastic"}
    env = gym.make("robot_envs/CartesianTracking-elastic-v0", disable_env_checker=True).unwrapped
    try:
        assert env.drive_train.kind == "elastic"
    finally:
        env.close()


def test_the_elastic_tiers_controller_reads_the_motor_encoders_one_step_late_with_the_stated_noise():
    """Each physics step the law gets q̂ = (q_m/n of the step before) + noise: its difference from that reading has
    the tier's σ (1e-4 rad) and no mean, while its difference from the links' q carries the gears' deflection too."""
    env = gym.make("robot_envs/CartesianTracking-elastic-v0", controller="osc_pd_gravity", disable_env_checker=True).unwrapped
    sigma = TRACKING_HARD["sensor_timing"]["encoders"]["noise_std"][0]
    try:
        env.reset(seed=0)
        law, seen = env.controller, []

        def spy(state, *args, **kwargs):
            encoders = env.drive_train.encoders(*env.robot.state())[0].copy()  # q_m/n at the end of the last step
            links = env.robot.state()[0].copy()
            seen.append((np.array(state.q, float), encoders, links))
            return law(state, *args, **kwargs)

        env.controller = spy
        for _ in range(10):
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    finally:
        env.close()
    measured = np.array([s[0] for s in seen[1:]])
    late = measured - np.array([s[1] for s in seen[:-1]])  # against the reading one physics step before
    now = measured - np.array([s[1] for s in seen[1:]])
    assert np.std(late) == pytest.approx(sigma, rel=0.15) and abs(np.mean(late)) < 4 * sigma / np.sqrt(late.size)
    assert np.std(now) > 1.05 * np.std(late)  # the same step's reading is the wrong oracle: the motion in one step adds
    deflection = np.array([s[1] - s[2] for s in seen])
    assert np.max(np.abs(deflection)) > 3 * sigma  # what the encoders cannot see is larger than their noise
