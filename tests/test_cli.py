"""The command line: lazy dispatch, evaluate and bench outputs, README and CI kept in step with the code."""

from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.bars
def test_evaluate_writes_outputs_and_never_loads_torch(tmp_path):
    code = (
        "import sys; from robot_envs.tools.cli import main; "
        f"main(['evaluate', '--env', 'joint', '--controllers', 'computed_torque,pd_gravity', '--robots', 'panda', '--cases', 'nominal', "
        f"'--seeds', '100,101', '--episode-seconds', '0.5', '--workers', '1', '--out', {str(tmp_path)!r}]); "
        "assert 'torch' not in sys.modules, 'evaluate imported torch'; "
        "assert 'stable_baselines3' not in sys.modules"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    assert "computed_torque" in out.stdout and "RMS err" in out.stdout
    assert "tuning" not in out.stderr  # evaluation seeds: no warning
    rows = json.load(open(tmp_path / "results.json"))["rows"]
    assert {(r["controller"], r["case"]) for r in rows} == {("computed_torque", "nominal"), ("pd_gravity", "nominal")}
    for r in rows:
        assert r["episodes"] == 2 and r["unstable"] == 0
        assert 0 < r["rms_error"] < 0.1
    ct = next(r for r in rows if r["controller"] == "computed_torque")
    pdg = next(r for r in rows if r["controller"] == "pd_gravity")
    assert pdg["rms_error"] > 10 * ct["rms_error"]
    for name in ("results.csv", "episodes.csv", "error_vs_time.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert not (tmp_path / "cartesian").exists()


def test_evaluate_all_skips_the_env_a_filter_matches_nothing_in_and_warns_on_tuning_seeds(tmp_path, capsys):
    """--controllers computed_torque names no Cartesian controller: CartesianTracking is skipped, saying so and
    naming its controllers, rather than run whole. Seed 0 is a tuning seed: it runs, with a warning."""
    from robot_envs.tools.cli import main
    from robot_envs.tools.evaluation.cartesian import LABELS

    main(["evaluate", "--controllers", "computed_torque", "--robots", "panda", "--cases", "nominal", "--seeds", "0,100",
          "--episode-seconds", "0.2", "--workers", "1", "--no-plot", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    skip = next(line for line in out.splitlines() if line.startswith("evaluate: skipping"))
    assert "CartesianTracking-v0" in skip and "computed_torque" in skip and all(label in skip for label in LABELS)
    assert "JointTracking" not in skip
    assert "warning" in err and "[0]" in err and "tuning" in err and "100" not in err.split("tuning")[0]
    assert not (tmp_path / "cartesian").exists()
    rows = json.load(open(tmp_path / "results.json"))["rows"]
    assert [(r["controller"], r["case"], r["episodes"]) for r in rows] == [("computed_torque", "nominal", 2)]


@pytest.mark.parametrize("argv, names, absent", [
    # --env all: a filter no env knows names every env's valid names.
    (["--controllers", "computed_torq"], ["JointTracking-v0: pid, pi_cascade, ", "CartesianTracking-v0: clik_pinv, "], []),
    # Known names, but no env has both the controller and the case: nothing to run, naming what each env has.
    (["--controllers", "computed_torque", "--cases", "obstacle"],
     ["nothing to run", "nominal, payload, regulation", "clik_pinv, clik_weighted"], []),
    (["--controllers", "clik_nullspace:obstacle", "--cases", "nominal"], ["nothing to run", "runs only in obstacle", "pid, pi_cascade, "], []),
    # One env: a name only the other env knows is unknown, named with that env's names alone.
    (["--env", "cartesian", "--controllers", "computed_torque"], ["unknown controllers ['computed_torque']", "clik_pinv, "], ["JointTracking"]),
    (["--env", "joint", "--cases", "obstacle"], ["unknown cases ['obstacle']", "nominal, payload, regulation"], ["CartesianTracking"]),
    (["--robots", "pandas"], ["unknown robot 'pandas'", "choose one of: panda, "], []),
], ids=["unknown-everywhere", "no-env-has-both", "variant-outside-its-case", "one-env-controller", "one-env-case", "robot"])
def test_evaluate_filter_matching_nothing_is_an_error_naming_the_valid_names(tmp_path, capsys, argv, names, absent):
    from robot_envs.tools.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["evaluate", *argv, "--workers", "1", "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    for text in names:
        assert text in err, (text, err)
    for text in absent:
        assert text not in err, (text, err)
    assert not any(tmp_path.iterdir())  # it failed before running anything


def test_evaluate_rejects_unknown_names():
    from robot_envs.tools.evaluation.joint import Config, evaluate

    with pytest.raises(ValueError, match="computed_torque"):
        evaluate(Config(controllers=("computed_torq",), workers=1), echo=lambda *_: None)
    with pytest.raises(ValueError, match="nominal"):
        evaluate(Config(cases=("nominl",), workers=1), echo=lambda *_: None)


def test_bench_reports_ratios(tmp_path):
    from robot_envs.tools.benchmark import BenchConfig, bench

    result = bench(BenchConfig(steps=20, repeats=1, peer=False, out_dir=str(tmp_path)), echo=lambda *_: None)
    assert result["physics_steps_per_env_step"] == 20
    # which side of 1 a timing ratio falls depends on the machine's load while each part is timed: positive and finite, not > 1
    assert result["env_steps_per_s"] > 0 and 0 < result["ratio_env_to_bare"] < float("inf")
    assert json.load(open(tmp_path / "bench.json"))["ratio_env_to_bare"] == result["ratio_env_to_bare"]


def test_bench_times_each_drive_beside_the_direct_env(tmp_path):
    """--drive rigid,elastic: a ratio per drive to the direct env (positive and finite: which side of 1.15 depends on the
    machine); an unknown drive names the choices, and another env than JointTracking refuses."""
    from robot_envs.tools.benchmark import BenchConfig, bench

    config = BenchConfig(controller="pi_cascade", steps=5, repeats=1, peer=False, out_dir=str(tmp_path), drives=["rigid", "elastic"])
    result = bench(config, echo=lambda *_: None)
    assert set(result["ratio_drive_to_direct"]) == {"rigid", "elastic"}
    assert result == json.load(open(tmp_path / "bench.json"))
    assert all(0 < r < float("inf") for r in result["ratio_drive_to_direct"].values())
    with pytest.raises(ValueError, match="unknown drive 'geared'; choose one of"):
        bench(BenchConfig(steps=5, repeats=1, peer=False, out_dir=str(tmp_path), drives=["geared"]), echo=lambda *_: None)
    with pytest.raises(ValueError, match="apply to JointTracking-v0 only"):
        bench(BenchConfig(env_id="robot_envs/CartesianTracking-v0", controller="clik_pinv", steps=5, repeats=1, peer=False,
                          out_dir=str(tmp_path), drives=["rigid"]), echo=lambda *_: None)


def test_gains_command_prints_every_controller(capsys):
    from robot_envs.core.control import JOINT_CONTROLLERS
    from robot_envs.tools.cli import main

    main(["gains", "--robots", "panda"])
    out = capsys.readouterr().out
    for name in JOINT_CONTROLLERS:
        assert f"- {name}:" in out


def _ci_test_command() -> str:
    """The test command .ci/run reads from the README, read by .ci/run's own extractor."""
    script = open(os.path.join(ROOT, ".ci", "run")).read()
    extract = re.search(r"command_after\(\) \{ (.*); \}", script).group(1)
    out = subprocess.run(["bash", "-c", f"cd {ROOT!r} && command_after() {{ {extract}; }}; command_after test"], capture_output=True, text=True)
    return out.stdout.strip()


def test_ci_runs_the_readme_test_command():
    command = _ci_test_command()
    assert command.startswith("python3 -m venv .venv") and "torch==2.13.0" in command and "pytest" in command
    readme = open(os.path.join(ROOT, "README.md")).read()
    assert command in readme


def test_ci_runs_the_default_run_then_every_test_but_the_slow_ones():
    """The CI command's pytest calls: the first is the inner loop (`python -m pytest`, pyproject's addopts marker
    expression), and together they select a test exactly when it is not marked slow, whatever other registered
    markers it carries (each call's -m expression evaluated on every set of the registered markers)."""
    import itertools
    import shlex
    import tomllib

    from _pytest.mark.expression import Expression

    options = tomllib.load(open(os.path.join(ROOT, "pyproject.toml"), "rb"))["tool"]["pytest"]["ini_options"]
    markers = [m.split(":")[0] for m in options["markers"]]
    default = shlex.split(options["addopts"])
    default = default[default.index("-m") + 1]
    calls = [shlex.split(part) for part in _ci_test_command().split("&&") if "python -m pytest" in part]
    assert calls and calls[0] == [".venv/bin/python", "-m", "pytest"], calls
    options_of = [call[call.index("pytest") + 1:] for call in calls]  # pytest's own options, after `python -m pytest`
    expressions = [Expression.compile(opts[opts.index("-m") + 1] if "-m" in opts else default) for opts in options_of]
    assert "slow" in markers and len(markers) > 1
    for k in range(len(markers) + 1):
        for carried in itertools.combinations(markers, k):
            selected = [e.evaluate(lambda name, **_: name in carried) for e in expressions]
            assert any(selected) == ("slow" not in carried), (carried, selected)
            assert selected[0] == (not carried), f"the default run selects a test marked {carried}: {selected}"


@pytest.mark.bars
def test_robot_envs_does_not_import_baselines_or_agents_until_a_controller_is_named():
    code = (
        "import sys, numpy as np, gymnasium as gym, robot_envs; "
        "env = gym.make('robot_envs/JointTracking-v0'); env.reset(seed=0); env.step(np.zeros(7, dtype=np.float32)); "
        "assert 'baselines' not in sys.modules and 'agents' not in sys.modules and 'torch' not in sys.modules, "
        "[m for m in ('baselines', 'agents', 'torch') if m in sys.modules]; "
        "env = gym.make('robot_envs/CartesianTracking-v0'); env.reset(seed=0); env.step(np.zeros(7, dtype=np.float32)); "
        "assert 'baselines' not in sys.modules; "
        "env = gym.make('robot_envs/JointTracking-v0', controller='pd_gravity'); "
        "assert 'baselines.joint' in sys.modules and 'baselines.kinematic' not in sys.modules"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr


@pytest.mark.bars
def test_cartesian_evaluate_writes_outputs(tmp_path, capsys):
    from robot_envs.tools.cli import main

    main(["evaluate", "--env", "cartesian", "--controllers", "clik_pinv,clik_nullspace:obstacle", "--robots", "panda",
          "--cases", "elbow_out,obstacle", "--seeds", "100", "--workers", "1", "--episode-seconds", "1", "--out", str(tmp_path)])
    # --episode-seconds is JointTracking's, PegInHole's and VisualServo's: said, not silently ignored.
    assert "--episode-seconds applies to JointTracking, PegInHole, VisualServo only" in capsys.readouterr().err
    rows = json.load(open(tmp_path / "cartesian" / "results.json"))["rows"]
    # The obstacle objective runs only where there is an obstacle.
    assert {(r["controller"], r["case"]) for r in rows} == {("clik_pinv", "elbow_out"), ("clik_pinv", "obstacle"),
                                                            ("clik_nullspace:obstacle", "obstacle")}
    get = {(r["controller"], r["case"]): r for r in rows}
    assert get[("clik_pinv", "elbow_out")]["rms_position"] < 1e-3
    assert get[("clik_pinv", "obstacle")]["max_collision_steps"] > 0 == get[("clik_nullspace:obstacle", "obstacle")]["max_collision_steps"]
    assert get[("clik_pinv", "elbow_out")]["cyclic_drift"] > 1e-3  # 3 laps: two lap-to-lap differences
    for name in ("results.csv", "episodes.csv", "cartesian.png"):
        assert (tmp_path / "cartesian" / name).stat().st_size > 0


def test_cartesian_evaluate_rejects_unknown_names():
    from robot_envs.tools.cli import main
    from robot_envs.tools.evaluation.cartesian import Config, evaluate

    with pytest.raises(ValueError, match="clik_nullspace:manipulability"):
        evaluate(Config(controllers=("clik_nullspace",), workers=1), echo=lambda *_: None)
    with pytest.raises(ValueError, match="elbow_out"):
        evaluate(Config(cases=("elbow",), workers=1), echo=lambda *_: None)
    with pytest.raises(SystemExit):
        main(["evaluate", "--cases", "nominl"])


def test_cartesian_bench_reports_ratios(tmp_path):
    from robot_envs.tools.benchmark import BenchConfig, bench

    result = bench(BenchConfig(env_id="robot_envs/CartesianTracking-v0", controller="clik_pinv", steps=20, repeats=1, peer=False,
                               out_dir=str(tmp_path)), echo=lambda *_: None)
    assert result["env_steps_per_s"] > 0 and result["ratio_env_to_bare"] > 1.0


def test_gains_command_prints_the_cartesian_controllers(capsys):
    from robot_envs.core.control import CARTESIAN_CONTROLLERS
    from robot_envs.tools.cli import main

    main(["gains", "--robots", "panda"])
    out = capsys.readouterr().out
    for name in CARTESIAN_CONTROLLERS:
        assert f"- {name}:" in out
    assert "k=60 1/s (CLIK)" in out


def test_gains_command_prints_the_peg_in_hole_controllers(capsys):
    from robot_envs.core.control import INTERACTION_CONTROLLERS
    from robot_envs.tools.cli import main

    main(["gains", "--robots", "panda"])
    out = capsys.readouterr().out
    for name in INTERACTION_CONTROLLERS:
        assert f"- {name}:" in out
    assert "stiffness=[2000. 2000. 2000.   20.   20.   20.] K_d: N/m ×3, N·m/rad ×3" in out
    assert "force_ki=20 1/s (K_If, K_if); force_damping=80 1/s (K_vf, Σ axes)" in out


def test_cartesian_docstring_documents_every_kwarg():
    from robot_envs.envs.cartesian_tracking import CartesianTrackingEnv

    doc = CartesianTrackingEnv.__doc__
    for name in inspect.signature(CartesianTrackingEnv.__init__).parameters:
        if name != "self":
            assert re.search(rf"\b{name}\b", doc), f"CartesianTrackingEnv docstring misses {name}"


@pytest.mark.bars
def test_peg_bench_splits_free_motion_and_contact(tmp_path):
    """Both phases seen; the bare replay (same plant, block, contact settings) ends exactly where the env did."""
    from robot_envs.tools.benchmark import BenchConfig, bench

    result = bench(BenchConfig(env_id="robot_envs/PegInHole-v0", controller="impedance", control_dt=0.05, steps=40, repeats=1,
                               peer=False, out_dir=str(tmp_path)), echo=lambda *_: None)
    assert json.load(open(tmp_path / "bench.json")) == json.loads(json.dumps(result))
    assert result["physics_steps_per_env_step"] == 50 and result["replay_max_joint_error"] == 0.0
    split = result["by_phase"]
    assert set(split["free"]["phases"]) == {"approach", "descend"} and set(split["contact"]["phases"]) <= {"search", "insert", "done"}
    assert split["free"]["env_steps"] > 0 and split["contact"]["env_steps"] > 0
    assert split["free"]["env_steps"] + split["contact"]["env_steps"] == 40
    for kind in ("free", "contact"):
        part = split[kind]
        # which side of 1 a timing ratio falls depends on the machine's load while each part is timed: positive and finite, not > 1
        assert part["physics_steps"] == 50 * part["env_steps"] and 0 < part["ratio_env_to_bare"] < float("inf")
        assert part["env_us_per_physics_step"] > 0 and part["bare_us_per_physics_step"] > 0
        assert part["ratio_env_to_bare"] == pytest.approx(part["env_us_per_physics_step"] / part["bare_us_per_physics_step"], rel=1e-12)
    assert split["contact_cost_bare"] > 0 and set(result["by_touch"]) == set(split)


@pytest.mark.bars
def test_visual_bench_times_both_features_per_mount_against_the_same_arm_world(tmp_path):
    """The bare replay (the env's main world, the env's torques) ends exactly where the env did; the profile's parts
    are where the features put them; the env's functions are its own again afterwards."""
    from robot_envs.envs.visual_servo import measurement as visual_servo
    from robot_envs.tools.benchmark import VISUAL_ENV, BenchConfig, bench_visual
    from robot_envs.vision.detection import detect_points
    from robot_envs.vision.pose import pose_from_points

    result = bench_visual(BenchConfig(env_id=VISUAL_ENV, controller="ibvs_mean", control_dt=0.04, steps=12, repeats=1,
                                      out_dir=str(tmp_path)), echo=lambda *_: None)
    assert json.load(open(tmp_path / "bench.json")) == json.loads(json.dumps(result))
    assert result["physics_steps_per_env_step"] == 40 and result["replay_max_joint_error"] == 0.0
    assert visual_servo.detect_points is detect_points and visual_servo.pose_from_points is pose_from_points
    for mount, m in result["mounts"].items():
        # exact: the same division of the same two stored floats (IEEE division is correctly rounded, on any machine)
        assert m["image_to_exact"] == m["image"]["env_steps_per_s"] / m["exact"]["env_steps_per_s"]
        for features in ("exact", "image"):
            r, p = m[features], m[features]["profile"]
            parts = sum(p[f"{part}_us"] for part in ("physics", "render", "detection", "pnp", "controller", "other"))
            assert abs(parts - p["us_per_step"]) < 1e-6 * p["us_per_step"] and p["other_us"] > 0 and p["steps"] == 12
            assert abs(1e6 / p["us_per_step"] - r["env_steps_per_s"]) < 1e-6 * r["env_steps_per_s"], "the split is of the timed run"
            assert (p["physics_us"] > 0) == (mount != "free")
            assert (p["render_us"] > 0) == (p["detection_us"] > 0) == (features == "image")
            assert p["controller_us"] > 0 and p["pnp_us"] > 0  # the default depth is PnP's estimate
            if mount == "free":
                assert m["bare_us_per_physics_step"] is None and "ratio_env_to_bare" not in r
            else:
                # which side of 1 a timing ratio falls depends on the machine's load while each part is timed: positive and finite, not > 1
                assert r["env_us_per_physics_step"] > 0 and m["bare_us_per_physics_step"] > 0
                # exact: the same division of the same two stored floats
                assert r["ratio_env_to_bare"] == r["env_us_per_physics_step"] / m["bare_us_per_physics_step"]


def test_gains_command_prints_the_visual_controllers(capsys):
    from robot_envs.core.control import VISUAL_CONTROLLERS
    from robot_envs.tools.cli import main

    main(["gains", "--robots", "panda"])
    out = capsys.readouterr().out
    for name in VISUAL_CONTROLLERS:
        assert f"- {name}: λ=10 1/s" in out
    assert "- ibvs_joint: λ=10 1/s; k0=10.0; interaction=current" in out


def test_bench_takes_the_controllers_gains_from_a_gains_file_and_json(tmp_path):
    """--gains (a tune study's gains.json, checked to be the controller's) and --controller-kwargs reach the env the
    bench times; bad input is named."""
    import argparse

    from robot_envs.tools.benchmark import BenchConfig
    from robot_envs.tools.benchmark.tracking import _make_env
    from robot_envs.tools.cli_args import _bench_gains

    path = tmp_path / "gains.json"
    path.write_text(json.dumps({"env": "joint", "controller": "computed_torque", "gains": {"omega_n": 30.0, "zeta": 1.2}}))
    args = argparse.Namespace(gains=str(path), controller_kwargs='{"zeta": 0.9}')
    gains = _bench_gains(args, "computed_torque")
    assert gains == {"omega_n": 30.0, "zeta": 0.9}
    env = _make_env(BenchConfig(steps=5, controller="computed_torque", controller_kwargs=gains))
    try:
        spec = env.unwrapped.controller.spec
        assert spec.omega_n == pytest.approx(30.0, rel=1e-12) and spec.zeta == pytest.approx(0.9, rel=1e-12)
    finally:
        env.close()
    with pytest.raises(ValueError, match="not of 'pd_gravity'"):
        _bench_gains(argparse.Namespace(gains=str(path), controller_kwargs=None), "pd_gravity")
    with pytest.raises(ValueError, match="must be a JSON object"):
        _bench_gains(argparse.Namespace(gains=None, controller_kwargs="[1, 2]"), "computed_torque")
    with pytest.raises(ValueError, match="need a controller"):
        _bench_gains(argparse.Namespace(gains=None, controller_kwargs='{"zeta": 1.0}'), None)
