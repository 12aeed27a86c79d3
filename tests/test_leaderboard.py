"""robot-envs leaderboard: its stages on a tiny budget (real tuning, real SB3 runs, real episodes), resumption, the
seeds it may and may not run on, its report's verdicts, and bad input."""

import csv
import json
import math
import os

import pytest
import yaml

from agents.leaderboard import (LeaderboardConfig, check, leaderboard, learner_config_file, override, packaged_params, residual_space,
                                scratch_space, tuned_gains, learner_seeds, _trial_seed)
from robot_envs.core import seeds
from robot_envs.core.env_table import ENVS

TINY = {"policy_kwargs": {"net_arch": [16, 16]}, "algo_kwargs": {"batch_size": 32, "buffer_size": 2000},
        "eval": {"freq": 100, "episodes": 1}, "checkpoint_freq": 100}


def tiny(tmp_path, key="joint_hard") -> str:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump({"version": "test", key: TINY}))
    return str(path)


def config(tmp_path, **kw) -> LeaderboardConfig:
    base = dict(env="joint_hard", seeds=1, timesteps=200, eval_episodes=2, tune_budget=1000, tune_episodes=1, scratch_trials=1,
                scratch_episodes=1, config=tiny(tmp_path), env_kwargs={"episode_seconds": 1.0}, out=str(tmp_path / "lb"))
    base.update(kw)
    return LeaderboardConfig(**base)


def test_seed_sets_are_disjoint_and_the_leaderboard_runs_only_benchmark_seeds(tmp_path):
    for spec in ENVS.values():
        sets = [set(spec.tuning_seeds), set(spec.evaluation_seeds), set(spec.validation_seeds), set(spec.benchmark_seeds)]
        assert all(not a & b for i, a in enumerate(sets) for b in sets[i + 1:]), spec.key
        assert len(spec.benchmark_seeds) >= 100
    spec, controller, out, bench = check(config(tmp_path, eval_episodes=100))
    assert controller == "adaptive" and bench == tuple(range(20000, 20100)) and set(bench) == set(seeds.BENCHMARK_SEEDS)


def test_bad_input_names_the_problem(tmp_path):
    with pytest.raises(ValueError, match="unknown stage.*choose from: tune, baselines"):
        check(config(tmp_path, stages=("tune", "train")))
    with pytest.raises(ValueError, match="unknown controller 'ibvs'.*choose one of"):
        check(config(tmp_path, controller="ibvs"))
    with pytest.raises(ValueError, match="seeds must be <= 10"):
        check(config(tmp_path, seeds=11))
    with pytest.raises(ValueError, match="eval_episodes 101: the env has 100 benchmark seeds"):
        check(config(tmp_path, eval_episodes=101))
    with pytest.raises(ValueError, match="tune_episodes 11: the env has 10 tuning seeds"):
        check(config(tmp_path, tune_episodes=11))
    with pytest.raises(ValueError, match="scratch_episodes 11: the env has 10 tuning seeds"):
        check(config(tmp_path, scratch_episodes=11))
    with pytest.raises(ValueError, match="scratch_trials must be <= 30"):
        check(config(tmp_path, scratch_trials=31))
    with pytest.raises(FileNotFoundError, match="run the tune stage first"):
        tuned_gains(str(tmp_path / "nothing"))


def test_learner_studies_score_on_seeds_the_baseline_was_not_tuned_on():
    peg, visual, joint = ENVS["peg_hard"], ENVS["visual_hard"], ENVS["joint_hard"]
    assert learner_seeds(peg, None, range(10)) == tuple(range(10, 30))  # 20 (SUCCESS_LEARNER_EPISODES) after the study's
    assert learner_seeds(visual, 5, [0, 1, 2]) == (3, 4, 5, 6, 7)
    assert learner_seeds(peg, 45, range(10)) == tuple(range(45))  # too few left: the first ones
    assert learner_seeds(joint, None, range(10)) == tuple(range(10))  # a tracking env's ten tuning seeds, all the baseline's
    assert learner_seeds(joint, 3, [0]) == (1, 2, 3)
    assert set(learner_seeds(peg, None, ())) <= set(peg.tuning_seeds)


def test_scratch_search_reaches_the_config_entry(tmp_path):
    space = scratch_space("peg_hard")
    assert {"algo_kwargs.gamma", "algo_kwargs.learning_rate", "policy_kwargs.net_arch", "env_kwargs.success_bonus"} <= set(space)
    params = {"algo_kwargs.gamma": 0.95, "policy_kwargs.net_arch": "256x256", "env_kwargs.action_weight": 0.01}
    assert override(params) == {"algo_kwargs": {"gamma": 0.95}, "policy_kwargs": {"net_arch": [256, 256]}, "env_kwargs": {"action_weight": 0.01}}
    path = learner_config_file(config(tmp_path), ENVS["joint_hard"], params, str(tmp_path / "s" / "c.yaml"))
    from agents.config import load_config

    entry = load_config("sac", "joint_hard", path)
    # the trial's values over the packaged entry and the user's tiny one; γ also VecNormalize's, its other keys kept
    assert entry["algo_kwargs"]["gamma"] == 0.95 and entry["algo_kwargs"]["batch_size"] == 32 and entry["policy_kwargs"]["net_arch"] == [256, 256]
    assert entry["normalize"]["gamma"] == 0.95 and entry["normalize"]["norm_obs"] is True
    assert entry["env_kwargs"]["action_weight"] == 0.01 and entry["env_kwargs"]["residual_scale"] == 0.2
    # a trial's training seed is kept with its parameters, so a stopped trial continues the same run
    where = str(tmp_path / "st")
    os.makedirs(where)
    first, second = _trial_seed(where, "aaaa"), _trial_seed(where, "bbbb")
    assert (first, second) == (10, 11) and _trial_seed(where, "aaaa") == 10


def test_each_learner_study_starts_from_the_packaged_configuration(tmp_path):
    """The first trial of a study: the packaged entry's values (agents/configs/sac.yaml), an env kwarg the entry leaves
    unset taken from the tier, else the env's signature; a value outside the space is left to the sampler."""
    import inspect

    import yaml as _yaml

    from robot_envs.envs.peg_in_hole import PegInHoleEnv

    packaged = _yaml.safe_load(open(os.path.join(os.path.dirname(__file__), "..", "agents", "configs", "sac.yaml")))["peg"]
    cfg = LeaderboardConfig(env="peg_hard")
    got = packaged_params(cfg, ENVS["peg_hard"], residual_space("peg_hard"))
    assert got["env_kwargs.residual_scale"] == pytest.approx(packaged["env_kwargs"]["residual_scale"], rel=1e-12)
    assert got["algo_kwargs.gamma"] == pytest.approx(packaged["algo_kwargs"]["gamma"], rel=1e-12)
    assert got["policy_kwargs.net_arch"] == "x".join(str(w) for w in packaged["policy_kwargs"]["net_arch"])
    default = inspect.signature(PegInHoleEnv).parameters["success_bonus"].default
    assert "success_bonus" not in packaged["env_kwargs"] and got["env_kwargs.success_bonus"] == pytest.approx(default, rel=1e-12)
    assert got["env_kwargs.action_gains"] is False  # the env's default: the packaged entry does not set it
    assert got["residual.actor_warmup_steps"] == packaged["residual"]["actor_warmup_steps"] == 2500
    assert override({"residual.actor_warmup_steps": 1000}) == {"residual": {"actor_warmup_steps": 1000}}
    visual = packaged_params(cfg, ENVS["visual_hard"], residual_space("visual_hard"))
    assert visual["env_kwargs.residual_mode"] == "relative" and "env_kwargs.residual_mode" not in scratch_space("visual_hard")
    # every residual space holds the residual's range; scratch's never the residual's (it has no controller)
    for key in ("joint_hard", "cartesian_hard", "peg_hard", "visual_hard"):
        assert "env_kwargs.residual_scale" in residual_space(key)
    # a packaged value outside the space is not enqueued (the tiny user config's 16x16 network is no choice)
    assert "policy_kwargs.net_arch" not in packaged_params(config(tmp_path), ENVS["joint_hard"], residual_space("joint_hard"))
    assert packaged_params(config(tmp_path), ENVS["joint_hard"], residual_space("joint_hard"))["env_kwargs.residual_scale"] == pytest.approx(0.2)


@pytest.mark.bars
def test_a_tiny_leaderboard_end_to_end_and_resumed(tmp_path, capsys):
    cfg = config(tmp_path)
    result = leaderboard(cfg, echo=print)
    out = cfg.out
    rows = {r["policy"]: r for r in result["rows"]}
    assert set(rows) == {"default", "tuned", "residual", "scratch"}
    gains = tuned_gains(out)
    baselines = json.load(open(os.path.join(out, "baselines.json")))
    assert baselines["tuned"]["gains"] == gains and [e["seed"] for e in baselines["tuned"]["episodes"]] == [20000, 20001]
    assert set(baselines) == {"default", "tuned", "nominal_default", "nominal_tuned"} and baselines["nominal_tuned"]["env"] == "joint"
    # The residual sits on the *tuned* gains: its untrained policy (the first periodic evaluation, on validation seed
    # 5000) is that baseline exactly, recomputed here from an env built by hand with those gains.
    import gymnasium as gym
    import numpy as np

    from agents.evaluation import run_episode

    with open(os.path.join(out, "residual", "s0", "eval.csv")) as f:
        first = next(csv.DictReader(f))
    assert int(first["timesteps"]) == 0
    env = gym.make("robot_envs/JointTracking-hard-v0", controller="adaptive", controller_kwargs=gains or None, episode_seconds=1.0,
                   disable_env_checker=True)
    by_hand = run_episode(env, None, seeds.VALIDATION_SEEDS[0], "joint_hard")["rms_error"]
    env.close()
    assert float(first["rms_error"]) == pytest.approx(by_hand, rel=1e-9)
    run = yaml.safe_load(open(os.path.join(out, "residual", "s0", "config.yaml")))
    assert run["eval_seeds"] == [5000] and run["env_kwargs"]["controller_kwargs"] == gains
    scratch = yaml.safe_load(open(os.path.join(out, "scratch", "s0", "config.yaml")))
    assert scratch["controller"] is None and scratch["seed"] == 0
    trial = json.load(open(os.path.join(out, "scratch_tune", "best.json")))
    assert trial["trials"] == 1 and trial["seeds"] == [1]  # not the baseline study's seed 0 (tune_episodes=1)
    # The residual's study: its first trial is the packaged configuration (the values inside its space), and the
    # residual's runs train with the configuration it chose, on the tuned gains.
    study = json.load(open(os.path.join(out, "residual_tune", "best.json")))
    first = study["trials_table"][0]
    assert first["packaged"] and study["packaged_objective"] == pytest.approx(first["objective"], rel=1e-12)
    packaged = packaged_params(cfg, ENVS["joint_hard"], residual_space("joint_hard"))  # the tiny config's 16x16: not a choice
    assert {k: first["params"][k] for k in packaged} == packaged and set(first["params"]) == set(residual_space("joint_hard"))
    assert run["env_kwargs"]["residual_scale"] == pytest.approx(study["params"]["env_kwargs.residual_scale"], rel=1e-12)
    # the learner rows are the means of the runs' benchmark episodes
    bench = json.load(open(os.path.join(out, "residual", "s0", "benchmark.json")))
    assert rows["residual"]["mean"] == pytest.approx(np.median([e["rms_error"] for e in bench["episodes"]]), rel=1e-12)
    assert any("Headroom" in v for v in result["verdicts"]) and any("Residual against the tuned baseline" in v for v in result["verdicts"])
    # a run's minutes: its steps at the rate its train.json measured; the budget verdict quotes the mean and the longest
    status = json.load(open(os.path.join(out, "residual", "s0", "train.json")))
    assert rows["residual"]["minutes"] == pytest.approx(status["timesteps_done"] / status["steps_per_second"] / 60, rel=1e-12)
    budget = [v for v in result["verdicts"] if v.startswith("Residual runs' budget")]
    assert len(budget) == 1 and "200 env steps" in budget[0] and budget[0].endswith("**met**.")
    # Started again: nothing is trained or tuned again, and the table is the same.
    stamp = os.path.getmtime(os.path.join(out, "residual", "s0", "model.zip"))
    capsys.readouterr()
    again = leaderboard(cfg, echo=print)
    printed = capsys.readouterr().out
    assert "tune: done" in printed and "scratch_tune: done" in printed and "residual_tune: done" in printed
    assert os.path.getmtime(os.path.join(out, "residual", "s0", "model.zip")) == stamp
    assert [r["mean"] for r in again["rows"]] == pytest.approx([r["mean"] for r in result["rows"]], rel=1e-12)
    # Runs of the packaged configuration kept as residual_packaged/ are a row of their own, with their own verdict.
    import shutil

    from agents.leaderboard_report import report

    shutil.copytree(os.path.join(out, "residual"), os.path.join(out, "residual_packaged"))
    kept = report(out)
    both = {r["policy"]: r for r in kept["rows"]}
    assert both["residual_packaged"]["mean"] == pytest.approx(both["residual"]["mean"], rel=1e-12)
    assert any(v.startswith("Residual with the packaged config against") for v in kept["verdicts"])
    assert "residual_packaged" in kept["curves"]
    with pytest.raises(ValueError, match="set up otherwise"):
        leaderboard(config(tmp_path, timesteps=300), echo=print)


def test_report_verdicts_follow_the_bars(tmp_path):
    from agents.leaderboard_report import _verdicts

    spec = ENVS["peg_hard"]
    rows = {"tuned": {"mean": 30.0, "low": 20.0, "high": 41.0, "second": 5.0},
            "residual": {"mean": 52.0, "low": 40.0, "high": 60.0, "runs": 5, "planned": 5, "second": 4.5}}
    text = " ".join(_verdicts(spec, rows, {}, None))
    assert "Headroom" in text and "30 % [20, 41] — **met**" in text and "+22.0 points" in text and text.endswith("**met**.")
    rows["residual"]["mean"] = 45.0
    assert _verdicts(spec, rows, {}, None)[-1].endswith("**not met**.")
    visual = ENVS["visual"]
    rows = {"tuned": {"mean": 80.0, "low": 70.0, "high": 88.0, "second": 40.0},
            "residual": {"mean": 82.0, "low": 75.0, "high": 90.0, "runs": 3, "planned": 5, "second": 29.0}}
    last = _verdicts(visual, rows, {}, None)[-1]
    assert "-28 % frames" in last and "(3 of 5 runs so far)" in last and last.endswith("**met**.")
    joint = ENVS["joint_hard"]
    rows = {"tuned": {"mean": 1e-2, "low": 9e-3, "high": 1.1e-2}, "residual": {"mean": 4e-3, "low": 3e-3, "high": 6e-3, "runs": 5, "planned": 5}}
    last = _verdicts(joint, rows, {}, None)[-1]
    assert "2.5× on the mean over runs; 1.67×" in last and last.endswith("**met**.")
    assert math.isclose(1e-2 / 6e-3, 1.6667, rel_tol=1e-3)


@pytest.mark.slow
def test_a_reduced_leaderboard_on_the_peg_tier(tmp_path):
    """One tier judged by success, few seeds, few steps: every stage, the success rows with Wilson intervals."""
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump({"version": "test", "peg_hard": {**TINY, "eval": {"freq": 100, "episodes": 1}}}))
    cfg = LeaderboardConfig(env="peg_hard", seeds=2, timesteps=200, eval_episodes=4, tune_budget=600, tune_episodes=2, scratch_trials=2,
                            scratch_episodes=2, config=str(path), out=str(tmp_path / "lb"))
    result = leaderboard(cfg, echo=print)
    rows = {r["policy"]: r for r in result["rows"]}
    assert set(rows) == {"default", "tuned", "residual", "scratch"} and rows["residual"]["runs"] == 2
    baselines = json.load(open(os.path.join(cfg.out, "baselines.json")))
    k = sum(bool(e["success"]) for e in baselines["tuned"]["episodes"])
    from robot_envs.tools.evaluation.grid import wilson_ci

    low, high = wilson_ci(k, 4)
    assert rows["tuned"]["mean"] == pytest.approx(25.0 * k) and rows["tuned"]["low"] == pytest.approx(100 * low)
    assert rows["tuned"]["high"] == pytest.approx(100 * high)
    assert any(v.startswith("Headroom (the tuned baseline succeeds 20–70 %)") for v in result["verdicts"])
    for variant in ("residual", "scratch"):  # scored on tuning seeds 2, 3: not the baseline study's 0, 1
        assert json.load(open(os.path.join(cfg.out, f"{variant}_tune", "best.json")))["seeds"] == [2, 3]


def test_median_interval_is_the_order_statistics_and_survives_a_diverged_episode():
    import numpy as np

    from agents.leaderboard_report import median_ci

    rng = np.random.default_rng(0)
    values = list(rng.permutation(np.arange(1.0, 101.0)))
    values[3] = math.inf  # the value 100 (or whichever) replaced by a diverged episode: the largest either way
    median, low, high = median_ci(values)
    ranked = sorted(values)
    assert (low, high) == (ranked[39], ranked[60])  # x(40), x(61) for n = 100 (binomial(100, ½) 2.5 % quantile: 40)
    assert median == pytest.approx(np.median(ranked)) and math.isfinite(median)
    # coverage of the interval for the median of a continuous law, by simulation: ≥ 95 %
    hits = 0
    for _ in range(400):
        sample = rng.exponential(size=100)
        _, lo, hi = median_ci(sample)
        hits += lo <= math.log(2) <= hi
    assert hits / 400 >= 0.93


def test_at_bounds_flags_a_gain_the_tune_left_at_its_search_edge():
    """A tuned gain within 5 % of its range's edge (log-scaled for a log range) is flagged with its edge; interior
    gains, switches and choices are not."""
    from agents.leaderboard_report import at_bounds

    tune = {"gains": {"omega_n": 190.3, "zeta": 0.52, "adaptation_rate": 10.0, "friction": True},
            "space": {"omega_n": ["log", 3.0, 192.0], "zeta": ["float", 0.5, 2.0], "adaptation_rate": ["log", 1.0, 100.0],
                      "friction": ["choice", [False, True]]}}
    assert at_bounds(tune) == [("omega_n", 190.3, "upper", 192.0), ("zeta", 0.52, "lower", 0.5)]
    assert at_bounds({**tune, "gains": {"omega_n": 150.0, "zeta": 1.0}}) == []  # log(150/3)/log(64) = 0.94: inside
    assert at_bounds({"gains": {}, "space": tune["space"]}) == [] and at_bounds({"gains": {"omega_n": 47.7}}) == []
