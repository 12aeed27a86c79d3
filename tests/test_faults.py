"""Runs that survive faults: a worker process that dies is run again once, then given up as a JobLost that evaluate and
compare report and leave out, keeping every other result; a training run killed with SIGKILL continues from its last
checkpoint, under `train --resume` and under compare, with nothing else lost."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from robot_envs.tools import parallel

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def square_or_die(x: int, marker_dir: str, deaths: int) -> int:
    """x², after killing its own process the first `deaths` times it is run for this x (counted in marker files)."""
    marker = os.path.join(marker_dir, f"{x}.tries")
    tries = int(open(marker).read()) if os.path.exists(marker) else 0
    with open(marker, "w") as f:
        f.write(str(tries + 1))
    if tries < deaths:
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def raises(x: int) -> int:
    raise ValueError(f"bad job {x}")


@pytest.mark.parametrize("deaths, expect_lost", [(1, False), (2, True)])
def test_a_dying_worker_is_run_again_once_then_given_up_and_the_others_are_kept(tmp_path, deaths, expect_lost):
    """Job 2 kills its worker `deaths` times: once, it is run again and answers; twice, it is yielded as JobLost.
    Every other job answers either way, whichever of them shared the dead worker's pool."""
    jobs = [(x, str(tmp_path), deaths if x == 2 else 0) for x in range(5)]
    results = dict(parallel.run_jobs(square_or_die, jobs, workers=2))
    assert sorted(results) == [0, 1, 2, 3, 4]
    assert {x: r for x, r in results.items() if x != 2} == {0: 0, 1: 1, 3: 9, 4: 16}
    if expect_lost:
        assert results[2] == parallel.JobLost(2, "its worker process died 2 times")
        assert int(open(tmp_path / "2.tries").read()) == parallel.RETRIES + 1
    else:
        assert results[2] == 4


def test_an_exception_in_a_job_is_its_answer_not_a_lost_worker():
    with pytest.raises(ValueError, match="bad job [01]"):
        list(parallel.run_jobs(raises, [(0,), (1,)], workers=2))


def test_evaluate_reports_a_lost_episode_and_tables_the_rest(tmp_path, monkeypatch, capsys):
    """The grid with one episode given up: a warning names it, the table and results.json hold the others."""
    import json

    from robot_envs.tools.evaluation import joint

    real = parallel.run_jobs

    def losing_the_first(fn, jobs, *args):
        for i, result in real(fn, jobs, *args):
            yield i, parallel.JobLost(i, "its worker process died 2 times") if i == 0 else result

    monkeypatch.setattr(parallel, "run_jobs", losing_the_first)
    joint.evaluate(joint.Config(controllers=("computed_torque",), robots=("panda",), cases=("nominal",), seeds=(100, 101),
                                episode_seconds=0.2, workers=1, plot=False, out_dir=str(tmp_path)))
    out = capsys.readouterr().out
    assert "evaluate: warning: episode panda nominal computed_torque seed" in out and "lost: its worker process died 2 times" in out
    rows = json.load(open(tmp_path / "results.json"))["rows"]
    assert [(r["controller"], r["episodes"]) for r in rows] == [("computed_torque", 1)]


def _tiny_joint_config(path, checkpoint_freq: int) -> str:
    entry = {"env_kwargs": {"episode_seconds": 1.0, "residual_scale": 0.2, "payload_mass": 1.0}, "policy_kwargs": {"net_arch": [16, 16]},
             "algo_kwargs": {"batch_size": 32, "buffer_size": 5000}, "eval": {"freq": 10_000, "episodes": 1},
             "checkpoint_freq": checkpoint_freq}
    path.write_text(yaml.safe_dump({"version": "test", "joint": entry}))
    return str(path)


def _newest_checkpoint_is_whole(checkpoints) -> bool:
    """The newest rl_model_<n>_steps.zip is a readable zip and its replay buffer and VecNormalize pickles load."""
    import pickle
    import re
    import zipfile

    steps = [int(m.group(1)) for p in checkpoints.iterdir() if (m := re.fullmatch(r"rl_model_(\d+)_steps\.zip", p.name))]
    if not steps:
        return False
    n = max(steps)
    try:
        with zipfile.ZipFile(checkpoints / f"rl_model_{n}_steps.zip") as z:
            if z.testzip() is not None:
                return False
        for kind in ("replay_buffer", "vecnormalize"):
            with open(checkpoints / f"rl_model_{kind}_{n}_steps.pkl", "rb") as f:
                pickle.load(f)
    except (OSError, EOFError, zipfile.BadZipFile, pickle.UnpicklingError, ValueError, AttributeError, ImportError):
        return False
    return True


def _train_killed_after_first_checkpoint(run, config, timesteps: int) -> None:
    """`robot-envs train` in a subprocess, SIGKILLed as soon as its first checkpoint is on disk."""
    cmd = [sys.executable, "-m", "robot_envs.tools.cli", "train", "--env", "joint", "--timesteps", str(timesteps), "--seed", "1",
           "--config", config, "--out", str(run)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    checkpoints = run / "checkpoints"
    try:
        # No sleep-based race (a loaded machine may take longer than any sleep to write a file): once a checkpoint's
        # last file appears, the process is frozen (SIGSTOP), and killed only if its newest checkpoint is whole;
        # else it goes on (SIGCONT) and is looked at again.
        while proc.poll() is None:
            if checkpoints.is_dir() and any(p.name.startswith("rl_model_vecnormalize") for p in checkpoints.iterdir()):
                proc.send_signal(signal.SIGSTOP)
                if _newest_checkpoint_is_whole(checkpoints):
                    break
                proc.send_signal(signal.SIGCONT)
            time.sleep(0.05)
        assert proc.poll() is None, f"train ended before it could be killed: {proc.stderr.read()}"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (run / "model.zip").exists()


@pytest.mark.bars
def test_a_training_run_killed_mid_run_resumes_from_its_last_checkpoint(tmp_path):
    from robot_envs.tools.cli import main

    run = tmp_path / "run"
    config = _tiny_joint_config(tmp_path / "c.yaml", checkpoint_freq=150)
    _train_killed_after_first_checkpoint(run, config, timesteps=2000)
    assert main(["train", "--resume", str(run), "--timesteps", "450"]) == 0
    saved = yaml.safe_load(open(run / "config.yaml"))
    assert [r["from_timesteps"] for r in saved["resumed"]] >= [150]
    assert yaml.safe_load(open(run / "train.json"))["timesteps_done"] == 450
    assert (run / "model.zip").is_file() and (run / "checkpoints" / "rl_model_450_steps.zip").is_file()


@pytest.mark.bars
def test_compare_continues_a_run_whose_worker_died_and_refuses_a_foreign_one(tmp_path):
    """A compare job finds its run directory holding the same run, cut short: it resumes it rather than failing
    or starting over; a directory holding another configuration's run is refused."""
    from agents.compare import _train_and_evaluate
    from agents.train import TrainConfig

    run = tmp_path / "residual" / "s1"
    config = _tiny_joint_config(tmp_path / "c.yaml", checkpoint_freq=150)
    _train_killed_after_first_checkpoint(run, config, timesteps=2000)
    job = TrainConfig(env="joint", controller="computed_torque", algo="sac", timesteps=450, seed=1, n_envs=1, config=config, out=str(run),
                      progress="off")
    result = _train_and_evaluate(job, (100,))
    assert result["run"] == str(run) and result["summary"]["episodes"] == 1
    saved = yaml.safe_load(open(run / "config.yaml"))
    assert saved["resumed"][0]["from_timesteps"] >= 150 and yaml.safe_load(open(run / "train.json"))["timesteps_done"] == 450
    again = _train_and_evaluate(job, (100,))  # finished: evaluated, not trained again
    assert yaml.safe_load(open(run / "config.yaml"))["resumed"] == saved["resumed"]
    # the same model on the same seed: the same episode, bit for bit (NaN intervals of one episode compare as NaN)
    assert {k: v for k, v in again["summary"].items() if v == v} == {k: v for k, v in result["summary"].items() if v == v}
    with pytest.raises(ValueError, match="holds another run .*seed"):
        _train_and_evaluate(TrainConfig(**{**job.__dict__, "seed": 2}), (100,))
