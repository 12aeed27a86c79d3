"""VisualServo-v0's bars (issue 10), in the env itself, on VISUAL_EVALUATION_SEEDS.

CI runs subsets with features="exact"; the slow variants run the 100 evaluation seeds with the rendered image; the
README's full figures come from `robot-envs evaluate --env visual`. Default gains (baselines/visual.py, tuned on the
tuning seeds by scripts/visual_tuning.py).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robot_envs.core.seeds import VISUAL_EVALUATION_SEEDS
from robot_envs.envs.visual_servo import VisualServoEnv
from robot_envs.tasks.visual_task import DEFAULT_DESIRED
from robot_envs.vision import pose_vector


def _episode(env, seed, options=None) -> dict:
    """One zero-residual episode: success, frames, whether a point ever went missing, max depth (m), the worst border
    margin of the true pixels (px, negative outside the image)."""
    env.reset(seed=seed, options=options)
    w, h = env.intrinsics.width, env.intrinsics.height
    lost, deepest, margin = False, 0.0, np.inf
    for k in range(env.episode_steps):
        _, _, terminated, truncated, info = env.step(np.zeros(6))
        lost |= info["features_lost"] > 0
        deepest = max(deepest, info["max_depth"])
        p = info["true_pixels"]
        margin = min(margin, float(np.nanmin(np.concatenate([p[:, 0], w - p[:, 0], p[:, 1], h - p[:, 1]]))))
        if terminated or truncated:
            break
    return {"success": bool(info["is_success"] and not lost), "frames": k + 1, "lost": lost, "max_depth": deepest,
            "margin": margin}


def _success(seeds, **kwargs) -> tuple[float, float]:
    """(success rate within the 10 s episode, no point lost; mean frames to converge over the successes)."""
    env = VisualServoEnv(**kwargs)
    try:
        runs = [_episode(env, seed) for seed in seeds]
    finally:
        env.close()
    frames = [r["frames"] for r in runs if r["success"]]
    return float(np.mean([r["success"] for r in runs])), float(np.mean(frames)) if frames else float("inf")


# -- (a) ibvs_mean ≥ 95 % within 10 s on "medium" ----------------------------------------------------------------
@pytest.mark.parametrize("mount, n_seeds, frames", [("eye_in_hand", 50, 14.4), ("free", 100, 14.8)])
@pytest.mark.bars
def test_ibvs_mean_converges_on_medium(mount, n_seeds, frames):
    """ibvs_mean at its default gains brings "medium" evaluation seeds (50 on the arm, 100 free) to e_rms < 1 px within
    10 s without losing a point (the bar: ≥ 95 %; measured 100 % on both, mean 14.4 and 14.8 camera frames at 25 Hz, the
    max speeds binding: within 15 % of those)."""
    rate, mean_frames = _success(VISUAL_EVALUATION_SEEDS[:n_seeds], mount=mount, controller="ibvs_mean", features="exact")
    assert rate >= 0.95, rate
    assert abs(mean_frames - frames) <= 0.15 * frames, mean_frames


@pytest.mark.slow
@pytest.mark.parametrize("mount", ["eye_in_hand", "free"])
def test_ibvs_mean_converges_on_medium_with_image_features_over_100_seeds(mount):
    """The bar's full figure: 100 evaluation seeds, features detected in the rendered image (measured 100 % on both, mean 14.3 frames
    on eye_in_hand, 15.0 free)."""
    rate, _ = _success(VISUAL_EVALUATION_SEEDS, mount=mount, controller="ibvs_mean", features="image")
    assert rate >= 0.95, rate


# -- (b) a 170° rotation about the optical axis ------------------------------------------------------------------
def _rolled_start(angle_deg: float) -> np.ndarray:
    """[t; θu] of the desired camera turned by angle about its optical axis."""
    T = DEFAULT_DESIRED.copy()
    T[:3, :3] = T[:3, :3] @ pin.exp3(np.array([0.0, 0.0, np.radians(angle_deg)]))
    return pose_vector(T)


@pytest.mark.bars
def test_ibvs_retreats_on_a_170_degree_roll_while_ibvs_mean_converges():
    """Chaumette 1998's failure: from the desired pose turned 170° about the optical axis (free camera, exact points),
    IBVS with L at the current features drives the camera back along the axis (measured: max depth 3.00 m from 0.5 m,
    still there after 10 s) and does not converge; the mean ½(L + L*) turns it without backing off (max depth 0.500 m)
    and converges in 74 frames."""
    start = {"initial_camera_pose": _rolled_start(170.0)}
    runs = {}
    for name in ("ibvs", "ibvs_mean"):
        env = VisualServoEnv(mount="free", controller=name, features="exact")
        try:
            runs[name] = _episode(env, VISUAL_EVALUATION_SEEDS[0], start)
        finally:
            env.close()
    ibvs, mean = runs["ibvs"], runs["ibvs_mean"]
    assert ibvs["max_depth"] > 2.5 and not ibvs["success"], runs
    assert mean["success"] and mean["max_depth"] < 0.52 and mean["frames"] <= 85, runs


# -- (c) PBVS loses points from a far off-axis start --------------------------------------------------------------
#: ᵗT_c as [t (m); θu (rad)], found by `python scripts/visual_pbvs_scene.py --distance 1.0 1.4` (free, exact): the
#: desired camera orbited by φ = 80° about y_c around the target's centre to d = 1.4 m, then turned α = −5° further
#: about y_c (off_axis_start(80, -5, 1.4)); pbvs loses two points on every α from −22.5° to −2.5° at that φ and d.
OFF_AXIS_START = [-1.378731, 0.0, 0.243107, 2.492393, 0.0, 1.912480]


@pytest.mark.bars
def test_pbvs_loses_points_from_a_far_off_axis_start_while_ibvs_keeps_them():
    """PBVS's straight camera path (its rotation decaying with the translation) swings the view off the target: two
    points leave the image, PnP then lacks points and PBVS holds still, unconverged. IBVS's image paths stay near the
    straight lines from start to goal, inside the image: ibvs converges keeping every point at ≥ 45.0 px from the
    border (measured), ibvs_mean (whose paths curve more) at ≥ 4.3 px, in 144 and 154 frames."""
    start = {"initial_camera_pose": OFF_AXIS_START}
    runs = {}
    for name in ("pbvs", "ibvs_mean", "ibvs"):
        env = VisualServoEnv(mount="free", controller=name, features="exact")
        try:
            runs[name] = _episode(env, VISUAL_EVALUATION_SEEDS[0], start)
        finally:
            env.close()
    assert runs["pbvs"]["lost"] and not runs["pbvs"]["success"] and runs["pbvs"]["margin"] < 0.0, runs
    assert runs["ibvs"]["success"] and runs["ibvs"]["margin"] > 40.0, runs
    assert runs["ibvs_mean"]["success"] and runs["ibvs_mean"]["margin"] > 3.0, runs


# -- (d) calibration errors ---------------------------------------------------------------------------------------
CALIBRATION_ERRORS = {"focal_error": 0.1, "extrinsic_rotation_error": 2.0}


@pytest.mark.bars
def test_ibvs_mean_with_focal_and_hand_eye_errors():
    """10 % focal error and a 2° hand–eye rotation error (random axis per episode), eye_in_hand "medium": ibvs_mean still
    converges on ≥ 90 % of 50 evaluation seeds (measured 100 % on all 100, mean 14.8 frames: the errors barely slow it)."""
    rate, frames = _success(VISUAL_EVALUATION_SEEDS[:50], mount="eye_in_hand", controller="ibvs_mean", features="exact",
                            **CALIBRATION_ERRORS)
    assert rate >= 0.9, rate
    assert frames <= 17.0, frames


@pytest.mark.slow
def test_ibvs_mean_with_focal_and_hand_eye_errors_over_100_seeds():
    """The same over the 100 evaluation seeds with image features (measured 100 %, mean 15.1 frames)."""
    rate, _ = _success(VISUAL_EVALUATION_SEEDS, mount="eye_in_hand", controller="ibvs_mean", features="image",
                       **CALIBRATION_ERRORS)
    assert rate >= 0.9, rate
