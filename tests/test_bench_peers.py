"""`bench --env peg`'s robosuite peer (robot_envs.tools.benchmark.robosuite_peer): a clear message naming the extra
when robosuite is missing, `--no-peer` skipping it, and, where robosuite is installed (the extra `bench`, not `test`:
CI skips that test), one short run timed in turns with ours. No wall-time assertion: the ratios are measurements."""

from __future__ import annotations

import sys

import pytest


def _quiet(*_):
    return None


def test_without_robosuite_the_peg_bench_says_which_extra_to_install(tmp_path, monkeypatch):
    from robot_envs.tools.benchmark import BenchConfig, bench, robosuite_peer

    monkeypatch.setitem(sys.modules, "robosuite", None)  # `import robosuite` raises ImportError
    assert robosuite_peer.make_peer() is None
    lines = []
    result = bench(BenchConfig(env_id="robot_envs/PegInHole-v0", controller="impedance", steps=3, repeats=1, control_dt=0.05,
                               out_dir=str(tmp_path)), echo=lines.append)
    assert result["robosuite"] is None
    assert "  robosuite: not installed (pip install -e '.[bench]' from the repository root) — peer comparison skipped" in lines


def test_no_peer_skips_robosuite_and_says_so():
    from robot_envs.tools.benchmark.peg import _echo_peer

    lines = []
    _echo_peer(None, asked=False, echo=lines.append)
    assert lines == ["  robosuite: skipped (--no-peer)"]


@pytest.mark.parametrize("argv, env_id, peer", [(["--env", "peg"], "robot_envs/PegInHole-v0", True),
                                                (["--env", "peg", "--no-peer"], "robot_envs/PegInHole-v0", False),
                                                (["--env", "visual"], "robot_envs/VisualServo-v0", False)])
def test_bench_cli_passes_the_peer_flag(monkeypatch, argv, env_id, peer):
    import robot_envs.tools.benchmark as benchmark
    from robot_envs.tools.cli import main

    seen = []
    monkeypatch.setattr(benchmark, "bench", lambda config: seen.append(config))
    assert main(["bench", *argv, "--steps", "7", "--repeats", "2", "--out", "unused"]) == 0
    (config,) = seen
    assert (config.env_id, config.peer, config.steps, config.repeats) == (env_id, peer, 7, 2)


def test_robosuite_peer_runs_in_turns_with_peg_in_hole(tmp_path):
    pytest.importorskip("robosuite")
    from robot_envs.tools.benchmark import BenchConfig, bench

    lines = []
    # 8 steps: the peg lands on the plate at the 5th; two repeats check that robosuite's runs are the same each turn
    result = bench(BenchConfig(env_id="robot_envs/PegInHole-v0", controller="impedance", steps=8, repeats=2, control_dt=0.05,
                               out_dir=str(tmp_path)), echo=lines.append)
    peer = result["robosuite"]
    assert peer["env"] == "TwoArmPegInHole" and peer["controller"] == "OSC_POSE"
    assert peer["control_dt"] == pytest.approx(0.05) and peer["physics_steps_per_env_step"] == 25
    assert sum(peer["env_steps"].values()) == 8 and peer["env_steps"]["contact"] >= 1
    ratio = peer["ratio_ours_to_robosuite"]
    assert ratio["all"] == pytest.approx(result["env_steps_per_s"] / peer["env_steps_per_s"]["all"], rel=1e-12)
    assert ratio["free"] == pytest.approx(result["by_touch"]["free"]["env_steps_per_s"] / peer["env_steps_per_s"]["free"], rel=1e-12)
    # both step 50 ms of simulated time: the ratio per simulated second is the ratio per env step
    assert peer["ratio_ours_to_robosuite_per_simulated_second"]["all"] == pytest.approx(ratio["all"], rel=1e-12)
    assert any(line.startswith("  bar: ours / robosuite env steps/s ≥ 1.5, all steps: ") for line in lines)
