"""VisualServo-v0's step code against its docstring, on the paths the first mutation run of visual_env found unpinned
(docs/development.md, Mutation check): the action and lost-point reward terms with their weights, the episode's
truncation at episode_seconds × camera_fps exactly and the refusal to step past it, and the raw command's twist and
its saturation."""

from __future__ import annotations

import numpy as np
import pytest

import robot_envs  # noqa: F401  (registers the envs)
from robot_envs.core.seeds import VISUAL_TUNING_SEEDS
from robot_envs.envs.visual_servo import VisualServoEnv


def test_action_term_is_minus_action_weight_times_the_mean_square_action():
    """r = −e_rms/error_scale − action_weight‖a‖²/6 + success_bonus·is_success (step_cost 0), a nonzero residual."""
    env = VisualServoEnv(mount="free", controller="ibvs_mean", features="exact", action_weight=0.05, error_scale=4.0, step_cost=0.0)
    env.reset(seed=VISUAL_TUNING_SEEDS[3])
    for k in range(30):
        a = 0.3 * np.sin(np.arange(6) + 0.7 * k)
        _, reward, terminated, truncated, info = env.step(a)
        by_hand = -0.05 * float(a @ a) / 6
        assert info["reward_action"] == pytest.approx(by_hand, rel=1e-12) and by_hand < -1e-4
        assert reward == pytest.approx(-info["feature_error_px"] / 4.0 + by_hand + env.success_bonus * info["is_success"], abs=1e-12)
        if terminated or truncated:
            break
    env.close()


def test_lost_term_is_minus_lost_weight_times_the_missing_fraction():
    """Eye-to-hand, hard, tuning seed 0, ibvs: the arm hides one of the 4 points at frame 49
    (tests/test_visual_env.py); at every step r = −e_rms/error_scale − lost_weight·(missing)/4, e_rms over the seen."""
    env = VisualServoEnv(mount="eye_to_hand", controller="ibvs", difficulty="hard", features="exact", lost_weight=2.5, error_scale=4.0,
                         step_cost=0.0)
    env.reset(seed=VISUAL_TUNING_SEEDS[0])
    lost_steps = 0
    for _ in range(55):
        _, reward, terminated, truncated, info = env.step(np.zeros(6))
        missing = info["features_lost"]
        assert missing == 4 - info["n_visible"]
        assert info["reward_lost"] == pytest.approx(-2.5 * missing / 4, abs=1e-15)
        assert reward == pytest.approx(-info["feature_error_px"] / 4.0 - 2.5 * missing / 4 + env.success_bonus * info["is_success"], abs=1e-12)
        lost_steps += missing > 0
        if terminated or truncated:
            break
    assert lost_steps >= 1
    env.close()


def test_the_episode_is_truncated_at_its_last_frame_and_cannot_be_stepped_past():
    """episode_seconds 0.4 at 25 frames/s: 10 steps; the free camera with no controller and a zero action stays put,
    so nothing else ends it."""
    env = VisualServoEnv(mount="free", controller=None, features="exact", episode_seconds=0.4)
    env.reset(seed=VISUAL_TUNING_SEEDS[1])
    assert env.episode_steps == 10
    for k in range(1, 11):
        _, _, terminated, truncated, info = env.step(np.zeros(6))
        assert not terminated and truncated == (k == 10) and not info["unstable"]
    with pytest.raises(RuntimeError, match="the episode has ended"):
        env.step(np.zeros(6))
    env.close()


def test_raw_camera_twist_is_the_action_times_its_bounds_then_saturated():
    """No controller: the twist is a·[v_max·1₃; w_max·1₃], scaled down as a whole when ‖v‖ > v_max or ‖ω‖ > w_max."""
    env = VisualServoEnv(mount="free", controller=None, features="exact")
    env.reset(seed=VISUAL_TUNING_SEEDS[1])
    small = np.array([0.2, 0.1, -0.1, 0.05, -0.1, 0.1])
    _, _, _, _, info = env.step(small)
    np.testing.assert_allclose(info["camera_twist"], small * np.r_[[env.v_max] * 3, [env.w_max] * 3], rtol=1e-12, atol=0)
    _, _, _, _, info = env.step(np.ones(6))
    v, w = info["camera_twist"][:3], info["camera_twist"][3:]
    assert max(np.linalg.norm(v) / env.v_max, np.linalg.norm(w) / env.w_max) == pytest.approx(1.0, rel=1e-12)
    env.close()

