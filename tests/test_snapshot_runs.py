"""scripts/snapshot_runs.py: runs/'s small files to the branch runs-state and back, in a scratch git repository — a
study's SQLite file copied consistently, only a run's newest checkpoint, the checkout's index untouched, nothing
present overwritten on restore."""

import os
import shutil
import sqlite3
import subprocess
import sys

import pytest

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts", "snapshot_runs.py")


def _run(*args, cwd):
    return subprocess.run(list(args), cwd=cwd, check=True, capture_output=True, text=True).stdout


@pytest.fixture
def repo(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    _run("git", "init", "-q", cwd=tmp_path)
    _run("git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "start", cwd=tmp_path)
    (tmp_path / ".gitignore").write_text("runs/\n")
    return tmp_path


def test_save_and_restore_round_trip(repo):
    run = repo / "runs" / "leaderboard" / "peg_hard"
    (run / "residual" / "s0" / "checkpoints").mkdir(parents=True)
    (run / "setup.json").write_text('{"env": "peg_hard"}')
    with sqlite3.connect(run / "study.db") as db:
        db.execute("create table trials (n integer, value real)")
        db.executemany("insert into trials values (?, ?)", [(0, 39.95), (1, 79.95)])
    checkpoints = run / "residual" / "s0" / "checkpoints"
    for steps in (1000, 2000):
        (checkpoints / f"rl_model_{steps}_steps.zip").write_bytes(b"model %d" % steps)
        (checkpoints / f"rl_model_replay_buffer_{steps}_steps.pkl").write_bytes(b"buffer %d" % steps)
    (run / "video.mp4").write_bytes(b"not kept")
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t"}
    keeper = str(repo.parent / (repo.name + "-keeper"))
    subprocess.run([sys.executable, SCRIPT, "save", "--keeper", keeper], cwd=repo, check=True, env=env, capture_output=True)
    kept = set(_run("git", "ls-tree", "-r", "--name-only", "runs-state", cwd=repo).split())
    base = "runs/leaderboard/peg_hard/"
    assert kept == {base + "setup.json", base + "study.db", base + "residual/s0/checkpoints/rl_model_2000_steps.zip",
                    base + "residual/s0/checkpoints/rl_model_replay_buffer_2000_steps.pkl"}
    assert _run("git", "status", "--porcelain", cwd=repo).strip() == "?? .gitignore"  # nothing staged in the checkout
    (run / "setup.json").write_text('{"env": "edited"}')  # present: kept as it is
    os.remove(run / "study.db")
    shutil.rmtree(run / "residual")
    # A restart keeps the worktrees' HEADs but drops the branch: the keeper's HEAD is restored from.
    assert _run("git", "rev-parse", "HEAD", cwd=keeper) == _run("git", "rev-parse", "runs-state", cwd=repo)
    _run("git", "branch", "-D", "runs-state", cwd=repo)
    out = subprocess.run([sys.executable, SCRIPT, "restore", "--keeper", keeper], cwd=repo, check=True, env=env,
                         capture_output=True, text=True).stdout
    assert "3 files restored" in out and "1 present, kept" in out
    assert (run / "setup.json").read_text() == '{"env": "edited"}'
    with sqlite3.connect(run / "study.db") as db:
        assert db.execute("select n, value from trials order by n").fetchall() == [(0, 39.95), (1, 79.95)]
    assert (checkpoints / "rl_model_2000_steps.zip").read_bytes() == b"model 2000"
    assert not (checkpoints / "rl_model_1000_steps.zip").exists()
