"""Rendering: the camera fit, the frames of each env (the arm large and centred, a floor, the task's markers),
visual-only bodies that leave the physics bit for bit alone, and the errors around rendering and closing."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import robot_envs  # noqa: F401  (registers the envs)
from robot_envs.envs.base import MARKERS
from robot_envs.sim import Camera, fit_camera

JOINT, CARTESIAN = "robot_envs/JointTracking-v0", "robot_envs/CartesianTracking-v0"
#: (env id, kwargs, steps before the frame). Cartesian: 1 s, so that the short episode below has 50 steps.
CASES = {
    "joint": (JOINT, dict(controller="computed_torque", episode_seconds=1.0), 20),
    "cartesian": (CARTESIAN, dict(controller="clik_pinv", obstacle=True, frequency=1.0, cycles=1), 20),
}


def _project(camera: Camera, points: np.ndarray, aspect: float) -> np.ndarray:
    """Normalised image coordinates (x, y in [-1, 1] inside the frame) of points, by the pinhole model."""
    back, right, up = camera.axes()
    rel = points - camera.eye()
    depth = rel @ -back
    t = np.tan(camera.fov / 2)
    return np.c_[(rel @ right) / (depth * aspect * t), (rel @ up) / (depth * t)]


def test_fit_camera_frames_every_point_and_touches_the_margin():
    rng = np.random.default_rng(0)
    points = rng.uniform([-0.3, -0.5, 0.0], [0.8, 0.4, 1.2], (200, 3))
    aspect, margin = 4 / 3, 1.05
    camera = fit_camera(points, aspect, margin)
    xy = _project(camera, points, aspect)
    extent = np.abs(xy).max()
    assert extent <= 1 / margin + 1e-9
    assert extent >= 1 / margin - 1e-6  # the nearest point to a border sits on the margin: no farther than needed
    # centred: the extents left/right and up/down are balanced (perspective leaves a few per cent)
    assert abs(xy[:, 0].max() + xy[:, 0].min()) < 0.02 and abs(xy[:, 1].max() + xy[:, 1].min()) < 0.02


@pytest.fixture(scope="module", params=sorted(CASES))
def frame(request):
    """(env, RGB frame, segmentation) after a few steps of the baseline."""
    env_id, kwargs, steps = CASES[request.param]
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=100)
    for _ in range(steps):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    rgb = env.render()
    _, seg = env.unwrapped.world.render(segmentation=True)
    yield request.param, env, rgb, seg
    env.close()


def _colour_pixels(rgb: np.ndarray, colour) -> int:
    """Pixels of a marker's colour under the renderer's shading: the hue's channel pattern, scaled by any light."""
    c = np.asarray(colour, float)
    px = rgb.reshape(-1, 3).astype(float) / 255
    scale = (px @ c) / (c @ c)
    close = np.linalg.norm(px - scale[:, None] * c, axis=1) < 0.08
    return int(np.sum(close & (scale > 0.35)))


def test_frame_shows_the_arm_large_and_centred(frame):
    name, env, rgb, seg = frame
    assert rgb.shape == (360, 480, 3) and rgb.dtype == np.uint8
    arm = seg == env.unwrapped.robot.body
    # measured on seed 100 after 20 steps: 0.13 (joint), 0.19 (cartesian); the old fixed camera gave 0.05
    assert arm.mean() > 0.10, f"{name}: the arm covers {arm.mean():.3f} of the frame"
    rows, cols = np.nonzero(arm)
    assert 0.3 < cols.mean() / 480 < 0.7 and 0.25 < rows.mean() / 360 < 0.75
    # background (no body at all) only above the floor's far edge: measured 0.21 (both); 0.79 before the floor
    assert np.mean(seg < 0) < 0.28


def test_frame_shows_the_floor_and_the_task(frame):
    name, env, rgb, seg = frame
    u = env.unwrapped
    view = u._view
    assert np.mean(seg == view["floor"].body) > 0.3
    path_pixels = np.isin(seg, view["path"].bodies).sum()
    assert path_pixels > 150, f"{name}: the desired path covers {path_pixels} pixels"
    assert np.isin(seg, view["actual"].bodies + view["frame"].bodies).sum() > 50
    # what the user sees: the markers' colours in the RGB frame
    assert _colour_pixels(rgb, MARKERS["path"][1]) > 100
    assert _colour_pixels(rgb, MARKERS["actual"][1]) > 20
    if name == "cartesian":
        assert np.sum(seg == u.obstacle.body) > 200
        assert _colour_pixels(rgb, (0.9, 0.2, 0.2)) > 200


def test_markers_follow_the_task(frame):
    """The desired marker sits at p̄(t) of the current step, the actual one at the end effector, the path on the
    reference's end-effector positions."""
    name, env, _, _ = frame
    u = env.unwrapped
    k = u._step_count * u.frame_skip
    p_des = (u.plant_model.forward_kinematics(u._ref_q[k])[0] if name == "joint" else u._ref_p[k])
    import pybullet as pb

    pos = lambda body: np.array(pb.getBasePositionAndOrientation(body, physicsClientId=u.world.client)[0])
    np.testing.assert_allclose(pos(u._view["desired"].bodies[0]), p_des, atol=1e-6)
    np.testing.assert_allclose(pos(u._view["actual"].bodies[0]), u.robot.link_pose(u.robot_spec.ee_frame)[0], atol=1e-6)
    first = pos(u._view["path"].bodies[0])
    np.testing.assert_allclose(first, p_des if name == "joint" else u._ref_p[0], atol=1e-6)


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.bars
def test_rendering_leaves_the_physics_bit_for_bit(case):
    """A whole (short) episode rendered at every step equals the unrendered one exactly; a second reset too."""
    env_id, kwargs, _ = CASES[case]
    runs = []
    for mode in (None, "rgb_array"):
        env = gym.make(env_id, render_mode=mode, **kwargs)
        rng = np.random.default_rng(1)
        trace = []
        for seed in (100, 101):
            obs, _ = env.reset(seed=seed)
            trace.append(obs)
            truncated = False
            while not truncated:
                obs, reward, _, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) * 0.3)
                trace += [obs, np.array([reward]), info["torque"]]
                if mode is not None and len(trace) % 7 == 1:
                    env.render()
        runs.append(np.concatenate([np.ravel(t) for t in trace]))
        env.close()
    assert np.array_equal(runs[0], runs[1])


def test_no_visual_bodies_without_a_render_mode():
    env = gym.make(JOINT)
    try:
        import pybullet as pb

        u = env.unwrapped
        env.reset(seed=0)
        assert u._view is None and env.render() is None
        assert pb.getNumBodies(physicsClientId=u.world.client) == 1
    finally:
        env.close()


# -- errors ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", [JOINT, CARTESIAN])
def test_use_after_close_says_the_env_is_closed(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.close()
    for call in (lambda: env.step(np.zeros(env.action_space.shape, dtype=np.float32)), lambda: env.reset(seed=0), env.render):
        with pytest.raises(RuntimeError, match="is closed"):
            call()
    env.close()  # a second close is harmless


@pytest.mark.parametrize("env_id", [JOINT, CARTESIAN])
def test_human_mode_without_display_names_the_display(env_id, monkeypatch):
    """gymnasium.make hands "human" to the env (not to its pygame HumanRendering wrapper), whose error names the
    missing display and the alternative."""
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match=r"needs a display \(DISPLAY is not set\).*rgb_array"):
        gym.make(env_id, render_mode="human")


@pytest.mark.parametrize("env_id, kwargs, match", [
    (JOINT, {"episode_seconds": "10"}, r"episode_seconds must be a number \(float\), got str '10'"),
    (JOINT, {"error_scale": None}, r"error_scale must be a number \(float\), got NoneType"),
    (JOINT, {"payload_mass": True}, r"payload_mass must be a number \(float\), got bool"),
    (JOINT, {"viscous_friction": "1"}, "viscous_friction must be a number or a sequence of numbers"),
    (CARTESIAN, {"radius": "0.1"}, r"radius must be a number \(float\)"),
    (CARTESIAN, {"cycles": 2.5}, r"cycles must be an integer \(int\), got float 2.5"),
    (CARTESIAN, {"initial_arm_angle": "0"}, r"initial_arm_angle must be a number \(float\) or None"),
    (CARTESIAN, {"control_dt": [0.02]}, r"control_dt must be a number \(float\), got list"),
])
def test_numeric_kwarg_of_wrong_type_is_named(env_id, kwargs, match):
    with pytest.raises(TypeError, match=match):
        gym.make(env_id, **kwargs)


def test_numeric_kwargs_accept_ints_and_numpy_numbers():
    env = gym.make(JOINT, episode_seconds=1, control_dt=np.float64(0.02), payload_mass=np.int64(0))
    env.close()


def test_every_numeric_kwarg_is_checked():
    """Each env's float/int kwargs, given a string, fail in the type check (not later, in arithmetic)."""
    import inspect

    from robot_envs.envs.cartesian_tracking import CartesianTrackingEnv
    from robot_envs.envs.joint_tracking import JointTrackingEnv

    for cls in (JointTrackingEnv, CartesianTrackingEnv):
        for name, parameter in inspect.signature(cls.__init__).parameters.items():
            if str(parameter.annotation).split(" |")[0] in ("float", "int"):
                with pytest.raises(TypeError, match=f"^{name} must be"):
                    cls(**{name: "1"})


def test_ur5_hint_is_the_readme_install_command(monkeypatch):
    from robot_envs.core import robots

    monkeypatch.setattr(robots, "example_robot_data_root", lambda: None)
    with pytest.raises(ValueError) as info:
        robots._ur5_urdf()
    command = "pip install -e '.[robots]'"
    assert command in str(info.value)
    readme = os.path.join(os.path.dirname(__file__), os.pardir, "README.md")
    with open(readme, encoding="utf-8") as f:
        assert command in f.read()


@pytest.mark.bars
def test_peg_frame_shows_the_peg_in_the_hole_of_the_block():
    """Inserted (seed 100, zero residual): the peg and the block's top are in the frame, large; the peg is not
    hidden by markers; pixels of the hole's mouth around the peg show the block."""
    from robot_envs.core.urdf import PEG_LINK

    env = gym.make("robot_envs/PegInHole-v0", controller="impedance", render_mode="rgb_array")
    try:
        env.reset(seed=100)
        for _ in range(100):
            _, _, terminated, truncated, info = env.step(np.zeros(4, np.float32))
            if terminated or truncated:
                break
        assert info["is_success"]
        u = env.unwrapped
        env.render()
        rgb, seg = u.world.render(segmentation=True)
        flags_seg = np.asarray(seg)
        walls = np.isin(flags_seg, u.block.bodies[:4]).mean()
        robot = flags_seg == u.robot.body
        assert walls > 0.3  # the block's top and sides fill a third of the frame and more
        # the peg (copper, its own colour) is seen: a few per cent of the frame, not hidden by the markers
        copper = (rgb[:, :, 0] > 1.4 * rgb[:, :, 1]) & (rgb[:, :, 1] > 1.4 * rgb[:, :, 2]) & robot
        assert copper.mean() > 0.02, copper.mean()
        assert u.link_colours[PEG_LINK][:3] == (0.85, 0.45, 0.15)
        # the peg's lowest visible pixels touch the block: it goes into the hole, not in front of it
        rows = np.nonzero(copper.any(axis=1))[0]
        below = flags_seg[rows.max() + 2, np.nonzero(copper[rows.max()])[0]]
        assert np.isin(below, u.block.bodies).all()
    finally:
        env.close()


@pytest.mark.parametrize("env_id", [JOINT, CARTESIAN, "robot_envs/PegInHole-v0"])
@pytest.mark.bars
def test_the_floor_drawn_from_its_cache_gives_the_direct_frame(env_id):
    """From the second frame of a camera on, render() composites the floor's cached image under the rest of the
    scene (World.render): pixel for pixel the frame one getCameraImage of every body gives, at every step; and the
    cache is what it uses (a first frame and a changed camera render directly)."""
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=100)
    world = env.unwrapped.world
    rng = np.random.default_rng(0)
    for step in range(6):
        env.step(rng.uniform(-0.3, 0.3, env.action_space.shape).astype(np.float32))
        rgb = env.render()
        assert world._frames_seen[1] == (step > 0), "the cache is used from the second frame of a camera"
        direct = world.render_direct()
        assert np.array_equal(rgb, direct), f"step {step}: {np.any(rgb != direct, axis=2).sum()} pixels differ"
    # the floor (and the empty sky) as cached is in the frame: measured 0.22 of it in PegInHole's close-up
    assert np.mean(np.all(rgb == world._backdrop_image, axis=2)) > 0.15
    import dataclasses

    world.camera = dataclasses.replace(world.camera, distance=world.camera.distance * 1.1)
    moved = env.render()
    assert not world._frames_seen[1] and np.array_equal(moved, world.render_direct())
    env.close()
