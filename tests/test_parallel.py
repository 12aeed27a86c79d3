"""robot_envs.tools.parallel: evaluate's grid and compare's runs give the same results on local processes and on Ray
(`--backend ray`, Ray started locally); bad backends and a missing Ray are named before anything runs."""

from __future__ import annotations

import csv
import math
import sys

import pytest

from robot_envs.tools import parallel


def test_local_backend_returns_every_job_by_its_index():
    """Two processes finish in any order; every (index, fn(*args)) comes back once, as in this process."""
    jobs = [(2, k) for k in range(6)]
    assert sorted(parallel.run_jobs(pow, jobs, workers=2)) == [(k, 2**k) for k in range(6)]
    assert list(parallel.run_jobs(pow, jobs, workers=1)) == [(k, 2**k) for k in range(6)]


def test_bad_backends_are_named():
    with pytest.raises(ValueError, match="unknown backend 'dask'; choose one of: local, ray"):
        parallel.check_backend("dask")
    with pytest.raises(ValueError, match=r"a Ray address \(auto\) needs backend ray, not local"):
        parallel.check_backend("local", "auto")
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        list(parallel.run_jobs(pow, [(2, 1)], workers=0))


def test_backend_ray_without_ray_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    """With ray not importable, `evaluate` and `compare --backend ray` exit 2 with the install command, before
    any episode or training run."""
    from robot_envs.tools.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'robot_envs\[ray\]'"):
        parallel.check_backend("ray")
    for argv in (["evaluate", "--env", "joint", "--backend", "ray", "--out", str(tmp_path / "ev")],
                 ["compare", "--env", "joint", "--backend", "ray", "--timesteps", "100", "--seeds", "1", "--out", str(tmp_path / "cmp")]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert "--backend ray needs the ray package: pip install 'robot_envs[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "ev").exists() and not (tmp_path / "cmp").exists()


def _without_wall_time(table: list[dict]) -> list[dict]:
    """The rows with the wall-clock columns left out (the only ones that depend on where an episode ran), NaN as a
    string so that equal rows compare equal."""
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items() if not k.startswith("seconds")}
            for row in table]


def _episodes(path) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in row.items() if not k.startswith("seconds")} for row in csv.DictReader(f)]


@pytest.mark.bars
def test_ray_backend_gives_the_local_backends_table(tmp_path):
    """A tiny JointTracking grid (2 controllers × 2 cases × 2 seeds, 0.5 s episodes) in this process and as Ray
    tasks on a local Ray instance: the same rows (every metric and its interval), the same episodes, exactly."""
    pytest.importorskip("ray", reason="ray is not installed (the optional extra: pip install -e '.[ray]')")
    from robot_envs.tools.evaluation import joint

    def run(backend, workers):
        out = tmp_path / backend
        config = joint.Config(controllers=("computed_torque", "pd_gravity"), robots=("panda",), cases=("nominal", "payload"),
                              seeds=(100, 101), episode_seconds=0.5, out_dir=str(out), workers=workers, backend=backend, plot=False)
        return joint.evaluate(config, echo=lambda *_: None), _episodes(out / "episodes.csv")

    local_rows, local_episodes = run("local", 1)
    ray_rows, ray_episodes = run("ray", 2)
    assert len(local_rows) == 4 and len(local_episodes) == 8
    assert _without_wall_time(ray_rows) == _without_wall_time(local_rows)
    assert ray_episodes == local_episodes
    # Not trivially equal: the two controllers and the payload differ.
    errors = {(r["case"], r["controller"]): r["rms_error"] for r in local_rows}
    assert errors[("payload", "computed_torque")] > 10 * errors[("nominal", "computed_torque")]


@pytest.mark.slow
def test_compare_on_ray_gives_the_local_table(tmp_path):
    """`compare` (residual and scratch, one training seed, 300 steps each) in this process and as Ray tasks: the same
    table — every run trains from its own seeds — and the same learning curves. ~40 s (Ray's start, four runs)."""
    pytest.importorskip("ray", reason="ray is not installed (the optional extra: pip install -e '.[ray]')")
    from test_agents import tiny_config

    from agents.compare import CompareConfig, compare

    def run(backend):
        config = CompareConfig(env="joint", timesteps=300, seeds=1, eval_seeds=(100,), config=tiny_config(tmp_path / "c.yaml", "joint"),
                               out=str(tmp_path / backend), workers=2 if backend == "ray" else 1, backend=backend)
        summary = compare(config, echo=lambda *_: None)
        curves = [(tmp_path / backend / v / "s0" / "eval.csv").read_text() for v in ("residual", "scratch")]
        return _without_wall_time(summary["rows"]), curves

    local_rows, local_curves = run("local")
    ray_rows, ray_curves = run("ray")
    assert [r["variant"].split()[0] for r in local_rows] == ["baseline", "residual", "scratch"]
    assert ray_rows == local_rows and ray_curves == local_curves
    assert local_rows[1]["mean"] != local_rows[2]["mean"]
