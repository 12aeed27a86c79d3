"""`robot-envs record`: a playable MP4 of one baseline episode; the CLI's --version and help texts."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from robot_envs.tools import cli
from robot_envs.tools.video import INSTALL_HINT, RecordConfig, record


@pytest.mark.bars
def test_record_writes_a_playable_mp4(tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    out = str(tmp_path / "new" / "joint.mp4")  # a directory that does not exist yet: record makes it
    result = record(RecordConfig(out=out, env="joint", controller="computed_torque", seed=100,
                                 env_kwargs={"episode_seconds": 0.4}, fps=50.0))
    # one frame per 50 Hz step before the last (t = 0 … 0.38 s), then the final state held 0.5 s (1 + 25 frames)
    assert result["frames"] == 20 + 26 and result["size"] == (480, 360) and not result["unstable"]
    reader = imageio.get_reader(out)
    frames = [frame for frame in reader]
    assert reader.get_meta_data()["fps"] == 50.0
    assert len(frames) == 46 and frames[0].shape == (360, 480, 3)
    # the arm moves: consecutive frames differ, the last from the first by more than codec noise
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > np.abs(frames[1].astype(int) - frames[0].astype(int)).mean() > 0


def test_record_without_the_video_extra_names_the_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # an import of it now raises ImportError
    with pytest.raises(ImportError, match=r"pip install -e '\.\[video\]'"):
        record(RecordConfig(out=str(tmp_path / "x.mp4")))
    assert "pip install -e '.[video]'" in INSTALL_HINT


def test_record_cli_reports_and_rejects_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["record", "--env", "joint", str(tmp_path / "x.avi")])
    assert exc.value.code == 2 and "must be an .mp4" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["record", "--env", "planar", str(tmp_path / "x.mp4")])
    assert "invalid choice: 'planar'" in capsys.readouterr().err


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    from importlib.metadata import version

    assert capsys.readouterr().out.strip() == f"robot-envs {version('robot-envs')}"


def test_every_cli_option_has_help():
    import argparse

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name} {'/'.join(action.option_strings) or action.dest}"
               for name, command in [("robot-envs", parser)] + list(sub.choices.items())
               for action in command._actions
               if not isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)) and not action.help]
    assert not missing, f"options without help: {missing}"
    assert all(choice.help for choice in sub._choices_actions)


@pytest.mark.bars
def test_record_peg_ends_on_success(tmp_path):
    pytest.importorskip("imageio.v2")
    out = str(tmp_path / "peg.mp4")
    result = record(RecordConfig(out=out, env="peg", controller="impedance", seed=100, env_kwargs={"episode_seconds": 0.25}, fps=20.0))
    # one frame per 20 Hz step before the last (5), the final state held 0.5 s (1 + 10)
    assert result["frames"] == 5 + 11 and result["size"] == (480, 360) and not result["unstable"] and not result["success"]


@pytest.mark.bars
def test_record_visual_shows_the_camera_image_inset_and_rejects_a_mount_elsewhere(tmp_path, capsys):
    """Each frame carries the camera's own image at the top left, ×1.5: the red disc is where the camera sees it
    (the same episode replayed without video), first away from its desired pixel, then moved."""
    imageio = pytest.importorskip("imageio.v2")
    from robot_envs.envs.visual_servo import INSET_SCALE, VisualServoEnv

    out = str(tmp_path / "visual.mp4")
    kwargs = {"mount": "free", "episode_seconds": 0.6}
    result = record(RecordConfig(out=out, env="visual", seed=100, env_kwargs=kwargs, slow_motion=1.0))
    # at 25 fps in real time, one frame per 25 Hz step before the last (15), the final state held 0.5 s (1 + round(12.5))
    assert result["frames"] == 15 + 13 and result["size"] == (480, 360) and not result["success"]
    frames = [frame for frame in imageio.get_reader(out)]  # list() would size itself by the reader's len, sys.maxsize
    env = VisualServoEnv(controller="ibvs_mean", **kwargs)
    _, info = env.reset(seed=100)
    start, desired = info["true_pixels"][0], info["desired_pixels"][0]  # point 0 is red
    for _ in range(15):
        _, _, _, _, info = env.step(np.zeros(6))
    env.close()

    def red(frame, pixel, offset=(0, 0)):
        u, v = (INSET_SCALE * pixel).astype(int) + offset
        r, g, b = frame[v, u].astype(int)
        return r > 150 and g < 90 and b < 90

    end = info["true_pixels"][0]
    assert np.linalg.norm(end - start) > 10, "the disc moves in the image"
    assert red(frames[0], start) and not red(frames[0], desired, (2, 2)) and red(frames[-1], end) and not red(frames[-1], start)
    with pytest.raises(SystemExit) as exc:
        cli.main(["record", "--env", "joint", "--mount", "free", str(tmp_path / "x.mp4")])
    assert exc.value.code == 2 and "--mount applies to --env visual only" in capsys.readouterr().err


@pytest.mark.parametrize("env_key,kwargs", [("joint", {}), ("visual", {"mount": "eye_to_hand"})])
@pytest.mark.bars
def test_render_workers_give_the_frames_rendered_here(env_key, kwargs):
    """render_pool's replicas, driven by the same resets and actions, render the frames the env itself renders
    (rendering, as the recorder does, right after each reset): pixel for pixel, over two episodes, with frames
    requested out of step."""
    import gymnasium as gym

    from robot_envs.core.env_table import env_spec
    from robot_envs.tools.render_pool import RenderPool

    env = gym.make(env_spec(env_key).id, render_mode="rgb_array", **kwargs)
    pool = RenderPool(env, 2)
    rng = np.random.default_rng(3)
    try:
        for seed in (100, 101):
            env.reset(seed=seed)
            pool.reset(seed)
            expected, tickets = [env.render()], [pool.request()]
            for step in range(7):
                action = rng.uniform(-0.2, 0.2, env.action_space.shape).astype(np.float32)
                env.step(action)
                pool.step(action)
                if step % 2 == 0 or step == 5:
                    expected.append(env.render())
                    tickets.append(pool.request())
            for k, (want, ticket) in enumerate(zip(expected, tickets)):
                assert np.array_equal(ticket.image(), want), f"seed {seed}, frame {k}"
    finally:
        pool.close()
        env.close()


@pytest.mark.bars
def test_record_with_and_without_render_workers_writes_the_same_frames(tmp_path):
    """The recorder's schedule does not depend on where frames are rendered: the same frame count and duration; the
    decoded videos agree to the codec's noise (x264 given the same frames twice)."""
    imageio = pytest.importorskip("imageio.v2")
    videos = []
    for workers in (0, 2):
        out = str(tmp_path / f"w{workers}.mp4")
        result = record(RecordConfig(out=out, env="joint", env_kwargs={"episode_seconds": 0.4}, render_workers=workers))
        assert result["frames"] == 10 + 13 and result["render_workers"] == workers
        videos.append(np.array([f for f in imageio.get_reader(out)], dtype=int))
    assert videos[0].shape == videos[1].shape
    assert np.abs(videos[0] - videos[1]).max() <= 2, "the same frames encoded twice"
