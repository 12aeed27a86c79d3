"""Issue 23, a user's second hour: training that warns when there is nothing to learn, errors that suggest, progress
and figures of `evaluate --agent`, the replay buffer, recording agents, the plain SB3 recipe, the envs-only install."""

from __future__ import annotations

import pytest
import yaml

SHORT = {"joint": {"episode_seconds": 1.0}}


def tiny_config(path, env: str = "joint", **entry) -> str:
    """A config entry small enough for a test: short episodes, small networks, one evaluation episode."""
    base = {"env_kwargs": SHORT[env], "policy_kwargs": {"net_arch": [16, 16]}, "algo_kwargs": {"batch_size": 32, "buffer_size": 5000},
            "eval": {"freq": 200, "episodes": 1}, "checkpoint_freq": 200}
    base.update(entry)
    with open(path, "w") as f:
        yaml.safe_dump({"version": "test", env: base}, f)
    return str(path)


# -- 1. train warns when the baseline leaves no room -------------------------------------------------------------------

@pytest.mark.bars
def test_train_warns_before_training_when_the_baseline_is_exact(tmp_path, capsys):
    """computed_torque on JointTracking without a payload is exact: the warning, and before the first evaluation."""
    from robot_envs.tools.cli import main

    main(["train", "--env", "joint", "--timesteps", "100", "--config", tiny_config(tmp_path / "c.yaml"), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert "train: warning: the baseline computed_torque already reaches rms_error" in err
    assert '"payload_mass": 2.0' in err  # names the case with room
    assert err.index("train: warning") < err.index("train: 0 steps: eval")


def test_no_room_warning_with_a_payload(tmp_path):
    """With a 2 kg payload unknown to the model computed_torque leaves room (error ≫ the floor): no warning."""
    from agents.room import FLOORS, baseline_episodes, check_room
    from agents.train import TrainConfig, resolve

    run = resolve(TrainConfig(env="joint", env_kwargs={"payload_mass": 2.0}, config=tiny_config(tmp_path / "c.yaml")))
    lines = []
    assert check_room(run, lines.append) is None
    assert not any("warning" in line for line in lines)
    # The independent oracle: the baseline's error on those seeds, well above the floor.
    errors = [e["rms_error"] for e in baseline_episodes(run, (0, 1))]
    assert min(errors) > 10 * FLOORS["rms_error"]


def test_no_room_check_for_rl_from_scratch(tmp_path):
    from agents.room import check_room
    from agents.train import TrainConfig, resolve

    run = resolve(TrainConfig(env="joint", controller="none", config=tiny_config(tmp_path / "c.yaml")))
    assert check_room(run, print) is None


# -- 2. errors that suggest ---------------------------------------------------------------------------------------------

def test_misspelled_env_keyword_names_the_closest_argument():
    import gymnasium as gym

    import robot_envs  # noqa: F401
    from robot_envs.core.arguments import UnknownArgumentError

    with pytest.raises(TypeError, match=r"no argument 'contoller' \(did you mean 'controller'\?\); its arguments: robot, controller"):
        gym.make("robot_envs/JointTracking-v0", contoller="pid")
    with pytest.raises(UnknownArgumentError, match=r"'clearence' \(did you mean 'clearance'\?\)"):
        gym.make("robot_envs/PegInHole-v0", clearence=2e-4)


@pytest.mark.bars
def test_cli_misspelled_env_kwargs_one_line_and_no_run_directory(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "robot_envs.tools.cli", "train", "--env", "joint", "--env-kwargs", '{"payload_mas": 2}',
                           "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "'payload_mas' (did you mean 'payload_mass'?)" in lines[0]
    assert not out.exists()


def test_values_in_the_wrong_unit_name_the_argument_and_its_unit():
    import gymnasium as gym

    import robot_envs  # noqa: F401

    with pytest.raises(ValueError, match=r"clearance=0.5: clearance is in m; .* reads as mm"):
        gym.make("robot_envs/PegInHole-v0", clearance=0.5)
    with pytest.raises(ValueError, match=r"force_limit=0.05: force_limit is in N; .* reads as kN"):
        gym.make("robot_envs/PegInHole-v0", force_limit=0.05)


def test_controller_none_in_python_as_in_the_cli():
    import gymnasium as gym

    import robot_envs  # noqa: F401

    env = gym.make("robot_envs/JointTracking-v0", controller="none", episode_seconds=0.1)
    try:
        assert env.unwrapped.controller is None
    finally:
        env.close()
    with pytest.raises(ValueError, match="or None"):
        gym.make("robot_envs/JointTracking-v0", controller="computed_torqe")


def test_pybullet_data_urdf_path_points_to_the_robot_name():

    from robot_envs.core.robots import robot_spec

    with pytest.raises(FileNotFoundError, match="robot='panda'"):
        robot_spec("franka_panda/panda.urdf")


def test_bench_suggests_the_extra():
    from pathlib import Path

    text = Path("robot_envs/tools/benchmark/tracking.py").read_text()
    assert "pip install -e '.[bench]'" in text and "(pip install panda-gym)" not in text


def test_ppo_note_says_how_many_steps_it_runs():
    from types import SimpleNamespace

    from agents.train import rollout_note

    note = rollout_note(SimpleNamespace(n_steps=1024, n_envs=1), 5000)
    assert "5000 steps run as 5120" in note  # 5 rollouts of 1024: 5 × 1024 = 5120 ≥ 5000
    assert rollout_note(SimpleNamespace(n_steps=1024, n_envs=1), 2048) is None
    assert rollout_note(SimpleNamespace(), 5000) is None  # an off-policy learner: no rollouts


# -- 3. progress and figures; 4. the replay buffer ---------------------------------------------------------------------

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402



@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A 200-step SAC residual on computed_torque with a 2 kg payload and 1 s episodes (checkpoints every 200 steps)."""
    from agents.train import TrainConfig, train

    root = tmp_path_factory.mktemp("run")
    run_dir = str(root / "run")
    train(TrainConfig(env="joint", timesteps=200, env_kwargs={"payload_mass": 2.0}, config=tiny_config(root / "c.yaml"), out=run_dir,
                      progress="off", room_check=False))
    return run_dir


def _read_until(proc, pattern: bytes, limit: int = 1 << 20) -> bytes:
    """Read proc's stdout (stderr merged) chunk by chunk until `pattern` appears (or it ends); the bytes read."""
    seen = b""
    while pattern not in seen and len(seen) < limit:
        chunk = os.read(proc.stdout.fileno(), 4096)
        if not chunk:
            break
        seen += chunk
    return seen


@pytest.mark.parametrize("mode, pattern", [(None, b"episode, "), ("bar", b"episode/s")], ids=["pipe-lines", "forced-bar"])
@pytest.mark.bars
def test_evaluate_agent_shows_progress_before_the_episodes_end(tiny_run, tmp_path, mode, pattern):
    """On a pipe with ROBOT_ENVS_PROGRESS unset: lines; forced to bar: tqdm's bar. Either shows before the summary
    table (which comes after the last episode) and while the process still runs."""
    env = {k: v for k, v in os.environ.items() if k != "ROBOT_ENVS_PROGRESS"}
    if mode:
        env["ROBOT_ENVS_PROGRESS"] = mode
    proc = subprocess.Popen([sys.executable, "-m", "robot_envs.tools.cli", "evaluate", "--agent", tiny_run, "--seeds", "100-129",
                             "--out", str(tmp_path / "ev")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    try:
        first = _read_until(proc, pattern)
        assert pattern in first and b"evaluate --agent " in first
        running = proc.poll() is None
        rest = proc.communicate(timeout=1200)[0]
    finally:
        proc.kill()
    assert running, "the progress came only once the process had ended"
    text = (first + rest).decode()
    assert proc.returncode == 0
    assert text.index(pattern.decode()) < text.index("(zero residual)")  # progress before the table
    if mode is None:
        assert "[60/60 episode" in text and "baseline seed 129: rms_error" in text
    assert os.path.isfile(tmp_path / "ev" / "agents" / "run" / "per_seed.png")


@pytest.mark.bars
def test_train_summary_on_stdout_and_learning_curve(tiny_run, tmp_path, capsys):
    """train's summary goes to stdout; learning_curve.png beside eval.csv, an image of the figure's size."""
    import matplotlib.image

    from agents.train import TrainConfig, train

    out = str(tmp_path / "r")
    train(TrainConfig(env="joint", timesteps=100, env_kwargs={"payload_mass": 2.0}, config=tiny_config(tmp_path / "c.yaml"), out=out,
                      progress="off", room_check=False))
    stdout = capsys.readouterr().out
    assert f"train: {out}: " in stdout and "baseline (untrained residual)" in stdout and "learning_curve.png" in stdout
    image = matplotlib.image.imread(os.path.join(out, "learning_curve.png"))
    assert image.shape[:2] == (440, 704)  # 6.4 × 4.0 in at 110 dpi


@pytest.mark.bars
def test_replay_buffer_saved_filled_part_only_and_resume_restores_it(tiny_run, tmp_path):
    """200 transitions of a 5000-slot buffer: the file holds about 200 slots' bytes, not 5000; --resume loads it back
    to 5000 slots with the same 200 transitions, and trains on to 400 steps."""
    import shutil

    import numpy as np
    from stable_baselines3.common.save_util import load_from_pkl

    from agents.replay import load_filled
    from agents.train import REPLAY_BUFFER, TrainConfig, train

    saved = load_from_pkl(os.path.join(tiny_run, REPLAY_BUFFER))
    assert saved.buffer_size == 5000 and saved.pos == 200 and len(saved.observations) == 200
    per_slot = saved.observations[0].nbytes * 2 + saved.actions[0].nbytes
    assert os.path.getsize(os.path.join(tiny_run, REPLAY_BUFFER)) < 1000 * per_slot  # a full one would be ≥ 5000 × per_slot
    run_dir = str(tmp_path / "copy")
    shutil.copytree(tiny_run, run_dir)
    from agents.residual import ALGORITHMS

    model = ALGORITHMS["sac"].load(os.path.join(run_dir, "model.zip"), device="cpu")
    load_filled(model, os.path.join(run_dir, REPLAY_BUFFER))
    assert model.replay_buffer.observations.shape[0] == 5000 and model.replay_buffer.pos == 200
    assert np.allclose(model.replay_buffer.observations[:200], saved.observations)
    train(TrainConfig(timesteps=400, resume=run_dir, progress="off"))
    assert load_from_pkl(os.path.join(run_dir, REPLAY_BUFFER)).pos == 400


# -- 5. record an agent ------------------------------------------------------------------------------------------------

@pytest.mark.bars
def test_record_agent_beside_its_baseline_for_several_episodes(tiny_run, tmp_path, capsys):
    """Two 1 s episodes at 5 fps: frames at t = 0, 0.2, …, 0.8 s (5), then the last state held 0.5 s (1 + round(2.5) = 3),
    per episode; the two panels side by side (2 × 480 px)."""
    imageio = pytest.importorskip("imageio.v2")
    from robot_envs.tools.cli import main

    out = tmp_path / "agent.mp4"
    main(["record", "--agent", tiny_run, "--episodes", "2", "--fps", "5", str(out)])
    assert "agent: sac residual on computed_torque | baseline: computed_torque" in capsys.readouterr().out
    reader = imageio.get_reader(str(out))
    frames = [frame for frame in reader]  # not list(reader): its length hint is inf
    assert len(frames) == 2 * (5 + 3) and frames[0].shape == (360, 960, 3)
    assert reader.get_meta_data()["fps"] == 5.0


@pytest.mark.bars
def test_record_seconds_sets_the_video_length(tmp_path):
    pytest.importorskip("imageio.v2")
    from robot_envs.tools.video import RecordConfig, record

    result = record(RecordConfig(out=str(tmp_path / "s.mp4"), env="joint", env_kwargs={"episode_seconds": 0.2}, fps=10.0, seconds=2.0))
    # 0.2 s episodes give 2 frames and 1 + 5 held: 8 frames each, so 20 frames (2 s at 10 fps) end in the third one
    assert result["frames"] == 20 and result["episodes"] == 3
    with pytest.raises(ValueError, match="not both"):
        record(RecordConfig(out=str(tmp_path / "x.mp4"), episodes=2, seconds=3.0))


@pytest.mark.slow
def test_record_the_shipped_visual_agent_for_three_episodes_lasts_5_s(tmp_path):
    """The issue's bar: `record --agent pretrained/visual_ibvs_mean_sac --episodes 3` gives an MP4 of ≥ 5 s (~40 s to run)."""
    imageio = pytest.importorskip("imageio.v2")
    from robot_envs.tools.cli import main

    out = str(tmp_path / "visual.mp4")
    main(["record", "--agent", "pretrained/visual_ibvs_mean_sac", "--episodes", "3", out])
    reader = imageio.get_reader(out)
    n = sum(1 for _ in reader)
    assert n / reader.get_meta_data()["fps"] >= 5.0


# -- 7. the envs without torch ----------------------------------------------------------------------------------------

BLOCKER = '''
import sys
BLOCKED = ("torch", "stable_baselines3")
class Blocker:
    """A meta-path finder that makes torch and SB3 uninstalled for this process."""
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)", name=name)
        return None
sys.meta_path.insert(0, Blocker())
'''


@pytest.mark.bars
def test_import_robot_envs_and_every_env_pass_check_env_without_torch():
    """In a process where torch and stable_baselines3 cannot be imported: import robot_envs, every env of the table
    made and passed through Gymnasium's check_env; and no module of either got loaded."""
    code = BLOCKER + '''
try:
    import torch
except ModuleNotFoundError:
    pass
else:
    raise SystemExit("the blocker does not work")
import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import robot_envs
from robot_envs.core.env_table import default_rows
SHORT = {"cartesian": {"cycles": 1, "frequency": 2.0}}
for key, spec in default_rows().items():
    env = gym.make(spec.id, controller=spec.default_controller, disable_env_checker=True, **SHORT.get(key, {"episode_seconds": 0.2}))
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    print("ok", key)
loaded = [m for m in sys.modules if m.split(".")[0] in BLOCKED]
print("loaded", loaded)
'''
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-2000:]
    from robot_envs.core.env_table import default_rows

    assert [line.split()[1] for line in proc.stdout.splitlines() if line.startswith("ok ")] == list(default_rows())
    assert "loaded []" in proc.stdout


def test_train_without_torch_names_the_extra(tmp_path):
    code = BLOCKER + f'''
from robot_envs.tools.cli import main
main(["train", "--env", "joint", "--timesteps", "100", "--out", {str(tmp_path / "run")!r}])
'''
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "pip install -e '.[agents]'" in proc.stderr


def test_the_agents_extra_holds_torch_and_sb3_and_test_includes_it():
    import tomllib

    project = tomllib.load(open("pyproject.toml", "rb"))["project"]
    names = lambda reqs: {r.split(">")[0].split("=")[0].strip() for r in reqs}  # noqa: E731
    assert not {"torch", "stable-baselines3"} & names(project["dependencies"])
    extras = project["optional-dependencies"]
    assert {"torch", "stable-baselines3"} <= names(extras["agents"]) <= names(extras["test"])


# -- 6. the plain SB3 recipe ------------------------------------------------------------------------------------------

def test_public_residual_start_makes_plain_sb3_start_at_the_baseline():
    """agents.residual_start on a plain SB3 PPO and SAC over VecNormalize: the untrained deterministic action is 0
    whatever the observation, so the env runs its baseline (its controller's command, residual 0)."""
    import warnings

    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    import agents
    import robot_envs  # noqa: F401

    venv = VecNormalize(make_vec_env(lambda: gym.make("robot_envs/JointTracking-v0", controller="computed_torque", episode_seconds=0.2)))
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, *venv.observation_space.shape)).astype(np.float32)
    ppo = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, device="cpu")
    agents.residual_start(ppo, log_std_init=-2.0)
    assert np.abs(ppo.predict(obs, deterministic=True)[0]).max() < 1e-6
    assert np.allclose(ppo.policy.log_std.detach().numpy(), -2.0)
    sac = SAC("MlpPolicy", venv, learning_starts=0, buffer_size=1000, device="cpu")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # learning_starts=0: no warning about uniform warm-up actions
        agents.residual_start(sac)
    assert np.abs(sac.predict(obs, deterministic=True)[0]).max() < 1e-6
    with pytest.warns(UserWarning, match="uniform random actions"):
        agents.residual_start(SAC("MlpPolicy", venv, learning_starts=100, buffer_size=1000, device="cpu"))
    venv.close()
