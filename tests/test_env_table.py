"""The env table: every row complete and true to the module it names; adding an env is one module and one row, and
adding a controller is one call; `evaluate`, `bench`, `record`, `train` and `gains` see both, with nothing else
edited (tests/_sixth_env.py is the user's module)."""

from __future__ import annotations

import dataclasses
import importlib
import json

import gymnasium as gym
import numpy as np
import pytest

import robot_envs
from baselines.base import gain_units
from robot_envs.core import control
from robot_envs.core.env_table import ENVS, EnvSpec, Metric, env_spec, register_controller, register_env, unregister_controller, unregister_env
from robot_envs.tools.cli import main

#: The evaluation module's contract (robot_envs/tools/evaluation/__init__.py).
EVALUATION_CONTRACT = ("ENV_ID", "SUBDIR", "CONTROLLERS", "CASES", "runs_in", "Config", "run_episode", "summarize", "UNITS", "COLUMNS",
                       "format_table", "figures", "evaluate", "agent_metrics")


@pytest.mark.parametrize("key", list(ENVS))
def test_every_row_is_complete_and_true_to_what_it_names(key):
    spec = ENVS[key]
    assert spec.key == key and spec.id.startswith("robot_envs/") and spec.id in gym.registry
    assert gym.registry[spec.id].entry_point == spec.entry_point
    assert control.REGISTRIES[spec.name] is spec.controllers
    assert not set(spec.tuning_seeds) & set(spec.evaluation_seeds) and spec.evaluation_seeds
    module = importlib.import_module(spec.evaluation)
    assert [name for name in EVALUATION_CONTRACT if not hasattr(module, name)] == []
    if getattr(module, "ENV_ID") != spec.id:  # a module that serves several rows takes the id in its Config
        assert "env_id" in {f.name for f in dataclasses.fields(module.Config)}
    assert callable(control.load_entry_point(spec.bench))
    for name, entry in spec.controllers.items():
        cls = control.load_entry_point(entry)
        assert set(gain_units(cls)) and all(isinstance(u, str) for u in gain_units(cls).values()), name
    assert spec.default_controller in spec.controllers
    assert spec.success == (spec.metric.name == "success")
    env = gym.make(spec.id, controller=spec.default_controller)
    try:
        assert abs(env.unwrapped.control_dt - spec.control_dt) < 1e-12
    finally:
        env.close()


def test_a_row_with_a_hole_or_a_seed_overlap_is_refused():
    row = dict(ENVS["joint"].__dict__)
    with pytest.raises(ValueError, match="empty field.*evaluation"):
        EnvSpec(**{**row, "evaluation": ""})
    with pytest.raises(ValueError, match="overlap: \\[100\\]"):
        EnvSpec(**{**row, "tuning_seeds": (0, 100)})
    with pytest.raises(ValueError, match="default controller 'nope'"):
        EnvSpec(**{**row, "default_controller": "nope"})
    with pytest.raises(ValueError, match="key 'joint' is taken"):
        register_env(EnvSpec(**row))


def test_unknown_env_names_the_closest_and_every_key():
    with pytest.raises(ValueError, match=r"unknown env 'jiont' \(did you mean 'joint'\?\); choose one of: joint, cartesian, peg, visual"):
        env_spec("jiont")


@pytest.fixture
def sixth_env():
    """JointHold-v0 as a user adds it: the module tests/_sixth_env.py and this one row."""
    spec = register_env(EnvSpec(
        key="hold", id="robot_envs/JointHold-v0", entry_point="tests._sixth_env:entry_point",
        controllers=dict(control.JOINT_CONTROLLERS), default_controller="computed_torque", tuning_seeds=(0, 1), evaluation_seeds=(100, 101),
        metric=Metric("rms_error", "rad"), second_metric=None, evaluation="robot_envs.tools.evaluation.joint",
        bench="robot_envs.tools.benchmark.tracking:bench_tracking", control_dt=0.02, in_all=False,
        description="JointHold-v0: hold the start posture under an unknown 1 kg payload"))
    yield spec
    unregister_env("hold")


@pytest.mark.bars
def test_a_sixth_env_from_one_module_and_one_row_runs_under_every_command(sixth_env, tmp_path, capsys):
    """evaluate, bench, record and train on the sixth env (a few steps each), with nothing of the package edited."""
    pytest.importorskip("imageio_ffmpeg")
    env = gym.make("robot_envs/JointHold-v0", controller="pd_gravity")
    obs, _ = env.reset(seed=100)
    assert np.all(np.isfinite(obs)) and type(env.unwrapped).__name__ == "JointHoldEnv"
    env.close()

    assert main(["evaluate", "--env", "hold", "--controllers", "computed_torque,pd_gravity", "--robots", "panda", "--cases", "nominal",
                 "--seeds", "100", "--episode-seconds", "0.3", "--workers", "1", "--no-plot", "--out", str(tmp_path / "ev")]) == 0
    rows = {r["controller"]: r for r in json.load(open(tmp_path / "ev" / "results.json"))["rows"]}
    assert set(rows) == {"computed_torque", "pd_gravity"}
    # the unknown payload: PD + gravity (its g(q) without the payload) sags; computed torque's PD on e rejects it better
    assert rows["pd_gravity"]["rms_error"] > rows["computed_torque"]["rms_error"] > 0

    assert main(["bench", "--env", "hold", "--steps", "5", "--repeats", "1", "--no-peer", "--out", str(tmp_path / "bench")]) == 0
    bench = json.load(open(tmp_path / "bench" / "bench.json"))
    assert bench["config"]["env_id"] == "robot_envs/JointHold-v0" and bench["ratio_env_to_bare"] > 0  # > 1 only on an unloaded machine: a timing

    assert main(["record", str(tmp_path / "hold.mp4"), "--env", "hold", "--seed", "100"]) == 0
    assert (tmp_path / "hold.mp4").stat().st_size > 1000

    import yaml

    entry = yaml.safe_load(open(importlib.resources.files("agents") / "configs" / "sac.yaml"))["joint"]
    entry["eval"] = {"freq": 100, "episodes": 1}
    entry["checkpoint_freq"] = 100
    entry["algo_kwargs"]["buffer_size"] = 1000
    config = tmp_path / "hold.yaml"
    config.write_text(yaml.safe_dump({"version": 1, "hold": entry}))
    capsys.readouterr()
    assert main(["train", "--env", "hold", "--timesteps", "120", "--config", str(config), "--out", str(tmp_path / "run")]) == 0
    run = yaml.safe_load(open(tmp_path / "run" / "config.yaml"))
    assert run["env_id"] == "robot_envs/JointHold-v0" and run["controller"] == "computed_torque"
    assert (tmp_path / "run" / "eval.csv").read_text().count("\n") >= 2


def test_training_a_new_env_without_a_config_entry_says_what_to_pass(sixth_env):
    from agents.config import load_config

    with pytest.raises(ValueError, match="no entry for env 'hold'.*--config FILE"):
        load_config("sac", "hold")


@pytest.fixture
def user_controller():
    register_controller("joint", "half_pd_gravity", "tests._sixth_env:HalfStiffPDGravity")
    yield "half_pd_gravity"
    unregister_controller("joint", "half_pd_gravity")


def test_a_registered_controller_is_seen_by_the_env_gains_evaluate_and_the_plots(user_controller, tmp_path, capsys):
    from robot_envs.tools import plot_style

    env = gym.make("robot_envs/JointTracking-v0", controller=user_controller)
    ctrl = env.unwrapped.controller
    reference = baselines_pd_gravity_kp(env)
    np.testing.assert_allclose(ctrl.kp, reference / 2, rtol=1e-12)  # its law: half the spec's stiffness
    env.close()

    assert main(["gains", "--robots", "panda"]) == 0
    line = next(row for row in capsys.readouterr().out.splitlines() if row.startswith(f"- {user_controller}:"))
    assert "N·m/rad (half the spec's)" in line and "kd=" in line

    assert main(["evaluate", "--env", "joint", "--controllers", user_controller, "--robots", "panda", "--cases", "nominal", "--seeds", "100",
                 "--episode-seconds", "0.3", "--workers", "1", "--out", str(tmp_path)]) == 0
    rows = json.load(open(tmp_path / "results.json"))["rows"]
    assert [r["controller"] for r in rows] == [user_controller] and rows[0]["rms_error"] > 0
    assert (tmp_path / "error_vs_time.png").stat().st_size > 0
    style = plot_style.style(user_controller)
    assert style not in plot_style.STYLES.values() and style == plot_style.style(user_controller)


def baselines_pd_gravity_kp(env):
    import baselines

    u = env.unwrapped
    return baselines.make("pd_gravity", u.model, u.physics_dt).kp


def test_a_controller_whose_gains_declare_no_units_is_refused_by_gains_naming_it(capsys):
    register_controller("joint", "no_units", "tests._sixth_env:NoUnits")
    try:
        with pytest.raises(SystemExit):
            main(["gains", "--robots", "panda"])
        assert "NoUnits: its Gains dataclass declares no UNITS" in capsys.readouterr().err
    finally:
        unregister_controller("joint", "no_units")


def test_register_controller_refuses_a_taken_name_and_a_bad_entry_point():
    with pytest.raises(ValueError, match="already has a controller 'pid'"):
        register_controller("joint", "pid", "x:Y")
    with pytest.raises(ValueError, match="'module:Class'"):
        register_controller("joint", "mine", "no_colon")


def test_the_package_root_exports_the_table():
    assert robot_envs.ENVS is ENVS and robot_envs.register_controller is register_controller


def test_a_tier_is_a_registered_configuration_every_command_takes(tmp_path):
    """register_tier: its own id and row, the tier's kwargs under the user's, and evaluate runs the tier's env."""
    from robot_envs.core.env_table import register_tier, tiers_of

    spec = register_tier("joint", "heavy", {"payload_mass": 2.0}, "JointTracking-heavy-v0: an unknown 2 kg payload")
    try:
        assert spec.key == "joint_heavy" and spec.id == "robot_envs/JointTracking-heavy-v0" and spec.tier == "heavy"
        assert spec.controllers is ENVS["joint"].controllers and set(tiers_of("joint")) >= {"default", "heavy"}
        def unknown_mass(**kwargs):
            env = gym.make(spec.id, controller="computed_torque", **kwargs).unwrapped
            mass = lambda model: sum(inertia.mass for inertia in model.pin_model.inertias)  # noqa: E731
            try:
                return mass(env.plant_model) - mass(env.model)
            finally:
                env.close()

        assert unknown_mass() == pytest.approx(2.0, rel=1e-9)
        assert unknown_mass(payload_mass=0.5) == pytest.approx(0.5, rel=1e-9)  # the user's kwargs go over the tier's
        args = ["--controllers", "computed_torque", "--robots", "panda", "--cases", "nominal", "--seeds", "100", "--episode-seconds", "1.0",
                "--workers", "1", "--no-plot"]
        assert main(["evaluate", "--env", "joint", *args, "--out", str(tmp_path / "d")]) == 0
        assert main(["evaluate", "--env", "joint_heavy", *args, "--out", str(tmp_path / "h")]) == 0
        nominal = json.load(open(tmp_path / "d" / "results.json"))["rows"][0]["rms_error"]
        heavy = json.load(open(tmp_path / "h" / "results.json"))["rows"][0]["rms_error"]
        assert heavy > 10 * nominal  # computed torque's model does not know the payload
        with pytest.raises(ValueError, match="identifier other than 'default'"):
            register_tier("joint", "default", {}, "x")
    finally:
        unregister_env("joint_heavy")


def test_a_tier_trains_with_its_envs_packaged_config():
    from agents.config import load_config

    assert ENVS["peg_hard"].base_key == "peg" and ENVS["peg"].base_key == "peg"
    tier, base = load_config("sac", "peg_hard"), load_config("sac", "peg")
    assert tier == base
