"""`robot-envs tune`: Optuna over a baseline's natural gains on tuning seeds only, never worse than the default there,
resumable, its gains.json loaded by `--gains` and `controller_kwargs`; the objective written out."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest

from robot_envs.core.env_table import ENVS
from robot_envs.tools.cli import main
from robot_envs.tools.tune import TuneConfig, load_gains, objective_value, run_episode, search_space, tune

ENV_KWARGS = {"episode_seconds": 1.0, "payload_mass": 2.0}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune") / "pdg"
    result = tune(TuneConfig(env="joint", controller="pd_gravity", trials=4, episodes=2, env_kwargs=ENV_KWARGS, out=str(out)),
                  echo=lambda _: None)
    return out, result


@pytest.mark.bars
def test_the_tuned_gains_are_at_least_the_default_on_the_tuning_seeds_and_score_what_they_claim(study):
    """gains.json's objective is the objective of its gains re-run on its seeds (an independent run), and it is not
    below the default's, re-run the same way."""
    out, result = study
    assert result["seeds"] == [0, 1] and not set(result["seeds"]) & set(ENVS["joint"].evaluation_seeds)
    gains = load_gains(str(out / "gains.json"), "pd_gravity")
    rerun = [run_episode(ENVS["joint"], "pd_gravity", gains, ENV_KWARGS, s)[0] for s in result["seeds"]]
    default = [run_episode(ENVS["joint"], "pd_gravity", {}, ENV_KWARGS, s)[0] for s in result["seeds"]]
    assert objective_value(ENVS["joint"], rerun) == pytest.approx(result["objective"], rel=1e-12)
    assert objective_value(ENVS["joint"], default) == pytest.approx(result["default_objective"], rel=1e-12)
    assert result["objective"] >= result["default_objective"]  # exact: the objective is max(best trial, default), one float among them
    assert result["trials"] == 4 and result["env_steps"] > 0


@pytest.mark.bars
def test_a_study_resumes_and_refuses_to_be_overwritten_or_set_up_otherwise(study):
    out, first = study
    with pytest.raises(ValueError, match="holds a study: resume it"):
        tune(TuneConfig(env="joint", controller="pd_gravity", trials=5, episodes=2, env_kwargs=ENV_KWARGS, out=str(out)))
    more = tune(TuneConfig(env="joint", controller="pd_gravity", trials=5, episodes=2, env_kwargs=ENV_KWARGS, out=str(out), resume=True),
                echo=lambda _: None)
    assert more["trials"] == 5 and more["env_steps"] > first["env_steps"] and more["objective"] >= first["objective"]
    with pytest.raises(ValueError, match="was set up otherwise"):
        tune(TuneConfig(env="joint", controller="pd_gravity", trials=6, episodes=3, env_kwargs=ENV_KWARGS, out=str(out), resume=True))


def test_evaluation_seeds_and_unknown_controllers_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"seeds \[100\] are evaluation seeds of JointTracking-v0"):
        tune(TuneConfig(env="joint", seeds=(0, 100), out=str(tmp_path / "a")))
    with pytest.raises(ValueError, match="unknown controller 'pdg' for JointTracking-v0; choose one of: pid"):
        tune(TuneConfig(env="joint", controller="pdg", out=str(tmp_path / "b")))


def test_the_objective_written_out():
    peg, joint = ENVS["peg"], ENVS["joint"]
    episodes = [{"success": True, "insert_time": 3.0}, {"success": False, "insert_time": math.nan},
                {"success": True, "insert_time": 5.0}, {"success": False, "insert_time": math.nan}]
    assert objective_value(peg, episodes) == pytest.approx(50.0 - 0.01 * 4.0, rel=1e-15)
    assert objective_value(joint, [{"rms_error": 1e-3}, {"rms_error": 3e-3}]) == pytest.approx(-math.log10(2e-3), rel=1e-15)
    assert objective_value(joint, [{"rms_error": 1e-3}, {"rms_error": math.inf}]) == -math.inf


def test_the_search_is_over_natural_gains_around_the_default():
    env = gym.make("robot_envs/JointTracking-v0", controller="computed_torque", disable_env_checker=True)
    ctrl = env.unwrapped.controller
    space = search_space(type(ctrl), ctrl)
    w = ctrl.spec.omega_n
    assert space == {"omega_n": ("log", pytest.approx(w / 4), pytest.approx(16 * w)), "zeta": ("float", 0.5, 2.0)}
    env.close()
    visual = gym.make("robot_envs/VisualServo-v0", controller="ibvs_mean", mount="free", features="exact", disable_env_checker=True)
    law = visual.unwrapped.controller
    assert search_space(type(law), law) == {"gain": ("log", 1.0, pytest.approx(0.9 / 0.04))}
    visual.close()


@pytest.mark.bars
def test_gains_files_are_loaded_by_evaluate_and_checked(study, tmp_path, capsys):
    out, result = study
    gains_path = str(out / "gains.json")
    with pytest.raises(ValueError, match="holds gains of 'pd_gravity' \\(joint\\), not of 'pid'"):
        load_gains(gains_path, "pid")
    with pytest.raises(FileNotFoundError, match="no gains file at"):
        load_gains(str(tmp_path / "none.json"))
    args = ["evaluate", "--env", "joint", "--controllers", "pd_gravity", "--robots", "panda", "--cases", "payload", "--seeds", "100",
            "--episode-seconds", "1.0", "--workers", "1", "--no-plot"]
    assert main(args + ["--out", str(tmp_path / "default")]) == 0
    assert main(args + ["--gains", gains_path, "--out", str(tmp_path / "tuned")]) == 0
    default = json.load(open(tmp_path / "default" / "results.json"))["rows"][0]["rms_error"]
    tuned = json.load(open(tmp_path / "tuned" / "results.json"))["rows"][0]["rms_error"]
    env = gym.make("robot_envs/JointTracking-v0", controller="pd_gravity", controller_kwargs=load_gains(gains_path), payload_mass=2.0,
                   episode_seconds=1.0, disable_env_checker=True)
    env.reset(seed=100)
    errors = []
    for _ in range(50):
        _, _, _, truncated, info = env.step(np.zeros(7, dtype=np.float32))
        errors.append(info["tracking_error"])
    env.close()
    late = np.array(errors[25:])  # the payload case's window: the second half
    assert tuned == pytest.approx(float(np.sqrt(np.mean(late**2))), rel=1e-9)
    assert (tuned == default) == (result["gains"] == {})
    with pytest.raises(SystemExit):
        main(["evaluate", "--env", "cartesian", "--gains", gains_path, "--seeds", "100", "--out", str(tmp_path / "x")])
    assert "holds gains tuned on --env joint, not cartesian" in capsys.readouterr().err


def test_the_adaptive_law_searches_its_rates_and_the_friction_switch():
    """AdaptiveGains.SEARCH: the adaptation rates (log) and the friction terms as a choice, which a trial draws as a
    bool that reaches the law's Gains; a choice of fewer than two values is refused."""
    import optuna

    from baselines.joint import AdaptiveInverseDynamics
    from robot_envs.tools.tune import suggest

    env = gym.make("robot_envs/JointTracking-hard-v0", controller="adaptive", disable_env_checker=True)
    ctrl = env.unwrapped.controller
    space = search_space(type(ctrl), ctrl)
    env.close()
    assert space["friction"] == ("choice", (False, True)) and space["friction_adaptation_rate"][0] == "log"
    assert set(space) == {"omega_n", "zeta", "adaptation_rate", "friction", "friction_adaptation_rate"}
    trial = optuna.trial.FixedTrial({"omega_n": 14.0, "zeta": 1.0, "adaptation_rate": 5.0, "friction": True, "friction_adaptation_rate": 50.0})
    gains = suggest(trial, space)
    assert gains["friction"] is True
    env = gym.make("robot_envs/JointTracking-hard-v0", controller="adaptive", controller_kwargs=gains, disable_env_checker=True)
    law = env.unwrapped.controller
    assert law.gains.friction is True and law.gamma_f == pytest.approx(50.0) and law.pi0.size == law.model.parameters().size + 2 * law.n
    env.close()

    class Broken(AdaptiveInverseDynamics):
        class Gains(AdaptiveInverseDynamics.Gains):
            SEARCH = {"friction": ("choice", (True,))}

    with pytest.raises(ValueError, match="at least two values"):
        search_space(Broken, ctrl)
