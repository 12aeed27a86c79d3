"""What a VisualServo frame shows, per mount: the task — the whole target plate and each of its discs in the scene's
view (not only under the camera's inset, not cut by the frame's edge) — beside the arm. The segmentation of the same
view (World.render(segmentation=True) after render(), which leaves the fitted camera in place) is the oracle; a
camera pointed elsewhere fails the same check."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import robot_envs  # noqa: F401  (registers the envs)
from robot_envs.envs.visual_servo import INSET_SCALE
from robot_envs.envs.visual_servo.env import MOUNTS


def _disc_pixels(rgb: np.ndarray, colour) -> int:
    """Pixels of a disc's colour under the renderer's shading: its channel pattern, scaled by any light."""
    c = np.asarray(colour, float)[:3]
    px = rgb.reshape(-1, 3).astype(float) / 255
    scale = (px @ c) / (c @ c)
    close = np.linalg.norm(px - scale[:, None] * c, axis=1) < 0.08
    return int(np.sum(close & (scale > 0.35)))


def task_in_view(env, rgb: np.ndarray, seg: np.ndarray) -> list[str]:
    """What is wrong with the frame (empty: the task is in view): the target's pixels in the scene's view (outside
    the inset), none on the frame's edge, none under the inset, every disc's colour there."""
    u = env.unwrapped
    K = u.intrinsics
    inset = np.zeros(seg.shape, bool)
    inset[: int(INSET_SCALE * K.height) + 2, : int(INSET_SCALE * K.width) + 2] = True
    target = seg == u._view["target"].body
    problems = []
    if (target & ~inset).sum() < 500:  # measured 3 494 (eye_in_hand), 5 568 (eye_to_hand), 15 458 (free) at seed 100
        problems.append(f"the target covers {(target & ~inset).sum()} pixels of the scene's view")
    if target[0].any() or target[-1].any() or target[:, 0].any() or target[:, -1].any():
        problems.append("the target is cut by the frame's edge")
    if (target & inset).any():
        problems.append(f"{(target & inset).sum()} target pixels under the inset")
    scene = np.where(inset[:, :, None], 0, rgb)
    for k, colour in enumerate(u.colours):
        if _disc_pixels(scene, colour) < 10:
            problems.append(f"disc {k} ({colour}) not seen in the scene's view")
    return problems


@pytest.mark.parametrize("mount", MOUNTS)
@pytest.mark.bars
def test_every_mount_frames_the_whole_target(mount):
    env = gym.make("robot_envs/VisualServo-v0", render_mode="rgb_array", mount=mount)
    world = env.unwrapped.world
    for seed in (100, 101):
        env.reset(seed=seed)
        for step in range(12):
            if step in (0, 11):
                rgb = env.render()
                _, seg = world.render(segmentation=True)
                assert not task_in_view(env, rgb, seg), f"{mount}, seed {seed}, step {step}: {task_in_view(env, rgb, seg)}"
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    # the same check fails on a broken camera pose: the fitted camera turned half round, away from the scene
    world.camera = dataclasses.replace(world.camera, azimuth=world.camera.azimuth + np.pi, elevation=-world.camera.elevation)
    rgb, seg = world.render(segmentation=True)
    assert task_in_view(env, rgb, seg)
    env.close()


def test_the_check_names_a_target_cut_by_the_edge():
    """A camera drawn nearer the target (its fitted distance halved) cuts the plate: the check says so."""
    env = gym.make("robot_envs/VisualServo-v0", render_mode="rgb_array", mount="free")
    env.reset(seed=100)
    env.render()
    world = env.unwrapped.world
    target = np.asarray(env.unwrapped._view["target"].body)
    import pybullet as pb

    centre = np.array(pb.getBasePositionAndOrientation(int(target), physicsClientId=world.client)[0])
    world.camera = dataclasses.replace(world.camera, target=tuple(centre), distance=0.25 * world.camera.distance)
    rgb, seg = world.render(segmentation=True)
    assert any("edge" in p for p in task_in_view(env, rgb, seg))
    env.close()
