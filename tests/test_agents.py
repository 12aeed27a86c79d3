"""Residual agents on Stable-Baselines3 (agents/): the residual start is the baseline, train → load round trips,
the `train` and `evaluate --agent` commands end to end on every env, and bad input named."""

from __future__ import annotations

import csv
import math
import os

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

#: Short episodes and tiny networks, so a run costs seconds: JointTracking 1 s (50 steps), CartesianTracking one lap
#: at 1 Hz (50 steps), PegInHole 1 s (20 steps).
SHORT = {"joint": {"episode_seconds": 1.0}, "cartesian": {"cycles": 1, "frequency": 1.0}, "peg": {"episode_seconds": 1.0}}


def tiny_config(path, env: str, **entry) -> str:
    base = {"env_kwargs": SHORT[env], "policy_kwargs": {"net_arch": [16, 16]}, "algo_kwargs": {"batch_size": 32, "buffer_size": 5000},
            "eval": {"freq": 200, "episodes": 1}, "checkpoint_freq": 200}
    base.update(entry)
    with open(path, "w") as f:
        yaml.safe_dump({"version": "test", env: base}, f)
    return str(path)


def built(env: str, algo: str, tmp_path, controller=None, **entry):
    """A resolved run and its untrained model (the residual start applied when there is a controller)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.envs import make_vec_env
    from agents.train import TrainConfig, _build, resolve

    if algo == "ppo":
        entry.setdefault("algo_kwargs", {"n_steps": 64, "batch_size": 32})
    run = resolve(TrainConfig(env=env, controller=controller, algo=algo, timesteps=100, config=tiny_config(tmp_path / "c.yaml", env, **entry)))
    venv = make_vec_env(run["env_id"], run["env_kwargs"], 1, 0)
    venv = VecNormalize(venv, **run["hyperparams"]["normalize"])
    return run, _build(run, venv)


def episode(env_id, env_kwargs, seed, act):
    from agents.envs import make_env

    env = make_env(env_id, env_kwargs)
    obs, _ = env.reset(seed=seed)
    trace, rewards = [], []
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32) if act is None else act(obs))
        trace.append(np.concatenate([np.ravel(obs), [info["time"]]]))
        rewards.append(r)
        if term or trunc:
            env.close()
            return np.array(trace), np.array(rewards)


@pytest.mark.parametrize("env, algo", [("joint", "sac"), ("joint", "td3"), ("joint", "ppo"), ("cartesian", "sac"), ("peg", "sac")])
def test_untrained_residual_agent_is_the_baseline_step_for_step(tmp_path, env, algo):
    """Zero output layer: the deterministic action is exactly 0 on any observation (large ones too), so the
    episode — observations, rewards, return — is the baseline's (zero residual, same seed) exactly."""
    import torch as th

    run, model = built(env, algo, tmp_path)
    rng = np.random.default_rng(0)
    obs = rng.normal(0, 100, (32, *model.observation_space.shape)).astype(np.float32)
    assert np.all(model.predict(obs, deterministic=True)[0] == 0.0)
    if algo == "td3":  # the target actor starts as the actor: the critic's first targets are the baseline's actions
        target = model.actor_target.state_dict()
        assert all(th.equal(v, target[k]) for k, v in model.actor.state_dict().items())
    agent_trace, agent_r = episode(run["env_id"], run["env_kwargs"], 100, lambda o: model.predict(o, deterministic=True)[0])
    base_trace, base_r = episode(run["env_id"], run["env_kwargs"], 100, None)
    assert np.array_equal(agent_trace, base_trace) and np.array_equal(agent_r, base_r)
    assert agent_r.sum() == base_r.sum()


def test_scratch_agent_is_not_zero_initialised(tmp_path):
    """The residual start is a choice of residual runs: from scratch, SB3's own init acts (the test above would fail)."""
    _, model = built("joint", "sac", tmp_path, controller="none")
    obs = np.random.default_rng(0).normal(0, 1, (8, *model.observation_space.shape)).astype(np.float32)
    assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 1e-3


@pytest.mark.parametrize("algo, std", [("sac", np.tanh(np.exp(-3.0))), ("ppo", np.exp(-2.0))])
def test_residual_exploration_is_sized_by_log_std_init(tmp_path, algo, std):
    """SAC: tanh(N(0, e^−3)) has std ≈ 0.0497 (the tanh barely bends it); PPO: N(0, e^−2), std 0.135."""
    _, model = built("joint", algo, tmp_path)
    obs = np.zeros((4000, *model.observation_space.shape), np.float32)
    actions = model.predict(obs, deterministic=False)[0]
    assert abs(actions.mean()) < 0.01 and actions.std() == pytest.approx(std, rel=0.05)


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_residual_warm_up_is_the_policy_not_uniform(tmp_path, algo):
    """Before learning_starts SB3 draws uniform actions in [-1, 1] (|a| up to 1, std 0.58); the residual's warm-up
    draws from the policy: zero plus its small noise (SAC σ ≈ 0.05; TD3 action noise σ 0.05)."""
    residual = {"learning_starts": 1000, "policy_warmup": True, **({"log_std_init": -3.0} if algo == "sac" else {"action_noise_std": 0.05})}
    _, model = built("joint", algo, tmp_path, residual=residual)
    model.learn(150)
    actions = model.replay_buffer.actions[:150]
    assert actions.std() == pytest.approx(0.05, rel=0.15) and np.abs(actions).max() < 0.35


@pytest.mark.bars
def test_actor_warm_up_holds_the_actor_and_the_entropy_coefficient_while_the_critic_learns(tmp_path):
    """actor_warmup_steps: the actor's and SAC's α's learning rates are 0 for that many gradient steps, so the output
    layer stays zero and α stays at its start (1.0); after them both move."""
    import torch as th

    _, model = built("joint", "sac", tmp_path, residual={"learning_starts": 50, "actor_warmup_steps": 30})
    critic_before = [p.clone() for p in model.critic.parameters()]
    model.learn(150)  # ~25 gradient steps (train_freq 4): all inside the warm-up
    assert 0 < model._n_updates < 30
    assert th.count_nonzero(model.actor.mu.weight) == 0 and float(model.log_ent_coef.detach()) == 0.0
    assert any(not th.equal(a, b) for a, b in zip(critic_before, model.critic.parameters()))
    model.learn(100, reset_num_timesteps=False)
    assert model._n_updates > 30
    assert th.count_nonzero(model.actor.mu.weight) > 0 and float(model.log_ent_coef.detach()) != 0.0


def test_target_entropy_initial_is_the_starting_policys_entropy(tmp_path):
    """target_entropy "initial": dim · (log σ₀ + ½ ln 2πe) = 7 · (−3 + 1.4189) on JointTracking's 7 joints; it is the
    measured entropy −E[log π] of the starting policy within a few %; a string other than "initial" raises."""
    import math

    import torch as th

    _, model = built("joint", "sac", tmp_path, residual={"learning_starts": 50, "log_std_init": -3.0, "target_entropy": "initial"})
    assert model.target_entropy == pytest.approx(7 * (-3.0 + 0.5 * math.log(2 * math.pi * math.e)), abs=1e-12)
    obs = th.zeros((4000, *model.observation_space.shape))
    with th.no_grad():
        _, log_prob = model.actor.action_log_prob(obs)
    assert float(-log_prob.mean()) == pytest.approx(model.target_entropy, rel=0.03)
    (tmp_path / "b").mkdir()
    with pytest.raises(ValueError, match="target_entropy must be 'initial' or a number"):
        built("joint", "sac", tmp_path / "b", residual={"learning_starts": 50, "target_entropy": "auto"})


@pytest.fixture(scope="module")
def joint_run(tmp_path_factory):
    from robot_envs.tools.cli import main

    d = tmp_path_factory.mktemp("joint")
    out = d / "run"
    main(["train", "--env", "joint", "--controller", "computed_torque", "--algo", "sac", "--timesteps", "1000", "--seed", "3",
          "--config", tiny_config(d / "c.yaml", "joint"), "--env-kwargs", '{"payload_mass": 1.0}', "--out", str(out)])
    return out


@pytest.mark.bars
def test_train_writes_the_documented_run_directory(joint_run):
    import agents

    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "replay_buffer.pkl", "train.json", "eval.csv",
                 "checkpoints/rl_model_1000_steps.zip", "checkpoints/rl_model_replay_buffer_1000_steps.pkl",
                 "checkpoints/rl_model_vecnormalize_1000_steps.pkl", "logs/progress.csv"):
        assert (joint_run / name).is_file(), name
    assert any(n.startswith("events.out.tfevents") for n in os.listdir(joint_run / "logs"))
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "train.json", "eval.csv", "checkpoints/", "logs/"):
        assert name in agents.__doc__
    config = yaml.safe_load(open(joint_run / "config.yaml"))
    assert config["env_kwargs"] == {"residual_scale": 0.2, "episode_seconds": 1.0, "payload_mass": 1.0, "controller": "computed_torque"}
    assert config["hyperparams"]["policy_kwargs"] == {"net_arch": [16, 16]} and config["hyperparams"]["algo_kwargs"]["train_freq"] == 4
    assert config["config_version"] == [yaml.safe_load(open(os.path.join(os.path.dirname(__file__), "..", "agents", "configs", "sac.yaml")))["version"], "test"] and config["train_env_seeds"] == [1300] and config["eval_seeds"] == [5000]
    for key in ("python", "torch", "stable_baselines3", "robot_envs", "git_commit"):
        assert key in config["versions"]
    rows = list(csv.DictReader(open(joint_run / "eval.csv")))
    assert [int(r["timesteps"]) for r in rows] == [0, 200, 400, 600, 800, 1000]


@pytest.mark.bars
def test_load_reproduces_the_trained_policy(joint_run, tmp_path):
    """The last row of eval.csv was computed in memory at the end of training; the loaded agent on its rebuilt env
    (saved normalization applied) gives that return exactly; a save → load round trip gives identical actions."""
    import agents
    from agents.evaluation import run_episode

    agent = agents.load(str(joint_run))
    assert agent.env_id == "robot_envs/JointTracking-v0" and agent.env_kwargs["payload_mass"] == 1.0 and agent.controller == "computed_torque"
    env = agents.make_env(agent)
    seed = agent.config["eval_seeds"][0]  # the periodic evaluation's (validation) seed
    assert seed == 5000
    result = run_episode(env, lambda o: agent.predict(o)[0], seed, "joint")
    last = list(csv.DictReader(open(joint_run / "eval.csv")))[-1]
    assert result["return"] == pytest.approx(float(last["return"]), rel=1e-9)
    obs = np.random.default_rng(1).normal(0, 1, (16, *agent.observation_space.shape)).astype(np.float32)
    actions = agent.predict(obs)[0]
    assert np.abs(actions).max() > 0  # trained: no longer the zero residual
    agent.model.save(tmp_path / "again.zip")
    (tmp_path / "config.yaml").write_bytes((joint_run / "config.yaml").read_bytes())
    (tmp_path / "vecnormalize.pkl").write_bytes((joint_run / "vecnormalize.pkl").read_bytes())
    assert np.array_equal(agents.load(str(tmp_path / "again.zip")).predict(obs)[0], actions)
    # A checkpoint loads with its own normalization statistics.
    assert agents.load(str(joint_run / "checkpoints" / "rl_model_1000_steps.zip")).predict(obs)[0].shape == actions.shape


@pytest.mark.bars
def test_evaluate_agent_reports_the_agent_and_its_baseline(joint_run, tmp_path, capsys):
    import json

    from robot_envs.tools.cli import main

    main(["evaluate", "--agent", str(joint_run), "--seeds", "100,101", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "sac residual on computed_torque" in out and "computed_torque (zero residual)" in out and "rms_error" in out
    result = json.load(open(tmp_path / "agents" / "run" / "results.json"))
    assert result["seeds"] == [100, 101] and set(result["summaries"]) == {"agent", "baseline"}
    base = result["summaries"]["baseline"]
    # The baseline's row is the env's own zero-residual episode: computed torque under a 1 kg payload, 1 s.
    assert 1e-4 < base["rms_error"] < 1e-1 and base["unstable"] == 0
    assert result["improvement"] == pytest.approx(base["rms_error"] / result["summaries"]["agent"]["rms_error"])


@pytest.mark.bars
def test_resume_continues_from_the_latest_state(joint_run, tmp_path):
    import json
    import shutil

    import agents
    from robot_envs.tools.cli import main

    run = tmp_path / "run"
    shutil.copytree(joint_run, run)
    main(["train", "--resume", str(run), "--timesteps", "1200"])
    assert yaml.safe_load(open(run / "config.yaml"))["timesteps"] == 1200
    assert json.load(open(run / "train.json"))["timesteps_done"] == 1200
    assert agents.load(str(run)).model.num_timesteps == 1200
    assert (run / "logs" / "from_1000" / "progress.csv").is_file()
    # The replay buffer carried over: 1000 transitions from the first segment, 200 from the second.
    model = agents.load(str(run)).model
    model.load_replay_buffer(str(run / "replay_buffer.pkl"))
    assert model.replay_buffer.size() == 1200
    with pytest.raises(SystemExit):
        main(["train", "--resume", str(run), "--timesteps", "1200"])  # nothing left to do


@pytest.mark.parametrize("env, algo, n_envs, timesteps", [("cartesian", "sac", 1, 1000), ("peg", "sac", 1, 1000), ("joint", "td3", 2, 1000),
                                                          ("joint", "ppo", 1, 1024)])
@pytest.mark.bars
def test_train_runs_end_to_end_on_every_env(tmp_path, env, algo, n_envs, timesteps, capsys):
    import agents
    from robot_envs.tools.cli import main

    entry = {"algo_kwargs": {"n_steps": 256, "batch_size": 64}} if algo == "ppo" else {}
    out = tmp_path / "run"
    main(["train", "--env", env, "--algo", algo, "--timesteps", str(timesteps), "--n-envs", str(n_envs),
          "--config", tiny_config(tmp_path / "c.yaml", env, **entry), "--out", str(out)])
    agent = agents.load(str(out), env=env)
    assert agent.model.num_timesteps >= timesteps and agent.controller == {"cartesian": "clik_pinv", "peg": "impedance", "joint": "computed_torque"}[env]
    main(["evaluate", "--agent", str(out), "--seeds", "100", "--out", str(tmp_path / "ev")])
    out_text = capsys.readouterr().out
    assert {"joint": "rms_error", "cartesian": "rms_position_error", "peg": "success"}[env] in out_text


@pytest.mark.parametrize("argv, message", [
    (["--env", "joint", "--algo", "dqn"], "invalid choice: 'dqn'"),
    (["--env", "walker"], "invalid choice: 'walker'"),
    (["--env", "joint", "--controller", "clik_pinv"], "unknown controller 'clik_pinv' for --env joint; choose one of: pid, pi_cascade"),
    (["--env", "peg", "--controller", "computed_torque"], "impedance, impedance_no_ft, admittance"),
    (["--env", "joint", "--timesteps", "0"], "timesteps must be an int >= 1, got 0"),
    (["--env", "joint", "--timesteps", "-5"], "timesteps must be an int >= 1"),
    (["--env", "joint", "--n-envs", "0"], "n_envs must be an int >= 1"),
    (["--env", "joint", "--env-kwargs", "{payload"], "--env-kwargs must be a JSON object"),
    (["--timesteps", "10"], "--env is required"),
    (["--env", "joint", "--config", "/nonexistent.yaml"], "config file /nonexistent.yaml does not exist"),
], ids=["algo", "env", "controller", "peg-controller", "timesteps-0", "timesteps-negative", "n-envs", "env-kwargs", "no-env", "config"])
def test_train_rejects_bad_input_naming_the_valid_choices(tmp_path, capsys, argv, message):
    from robot_envs.tools.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["train", *argv, "--out", str(tmp_path / "run")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_train_rejects_unknown_config_keys(tmp_path):
    from agents.train import TrainConfig, resolve

    with pytest.raises(ValueError, match="unknown keys \\['learning_rate'\\]; an entry has: env_kwargs"):
        resolve(TrainConfig(env="joint", config=tiny_config(tmp_path / "c.yaml", "joint", learning_rate=1.0)))
    with pytest.raises(ValueError, match="unknown keys \\['log_std_init'\\] for td3; valid: action_noise_std"):
        resolve(TrainConfig(env="joint", algo="td3", config=tiny_config(tmp_path / "c.yaml", "joint", residual={"log_std_init": -3})))
    with pytest.raises(ValueError, match="no entry for env 'peg' \\(it has: joint\\)"):
        resolve(TrainConfig(env="peg", config=tiny_config(tmp_path / "c.yaml", "joint")))


@pytest.mark.bars
def test_load_rejects_missing_corrupt_and_foreign_agents(joint_run, tmp_path):
    import shutil

    import gymnasium as gym

    import agents

    with pytest.raises(FileNotFoundError, match="no agent at"):
        agents.load(str(tmp_path / "nothing"))
    run = tmp_path / "run"
    shutil.copytree(joint_run, run)
    (run / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="model.zip is not a readable sac model"):
        agents.load(str(run))
    (run / "model.zip").unlink()
    with pytest.raises(FileNotFoundError, match="model.zip is missing"):
        agents.load(str(run))
    (tmp_path / "bare").mkdir()
    shutil.copy(joint_run / "model.zip", tmp_path / "bare" / "model.zip")
    with pytest.raises(FileNotFoundError, match="config.yaml is missing"):
        agents.load(str(tmp_path / "bare"))
    # Another env, by name and as an env object.
    with pytest.raises(ValueError, match="trained on robot_envs/JointTracking-v0, not robot_envs/CartesianTracking-v0"):
        agents.load(str(joint_run), env="cartesian")
    other = gym.make("robot_envs/PegInHole-v0", controller="impedance", disable_env_checker=True)
    with pytest.raises(ValueError, match="not robot_envs/PegInHole-v0"):
        agents.load(str(joint_run), env=other)
    other.close()
    # Same id, other spaces: both named.
    env = gym.make("robot_envs/JointTracking-v0", controller="computed_torque", disable_env_checker=True)
    narrow = gym.wrappers.TransformObservation(env, lambda o: o[:35], gym.spaces.Box(-np.inf, np.inf, (35,), np.float32))
    with pytest.raises(ValueError, match=r"observation_space is Box\(-inf, inf, \(42,\), float32\), the env's is Box\(-inf, inf, \(35,\)"):
        agents.load(str(joint_run), env=narrow)
    env.close()


@pytest.mark.bars
def test_evaluate_agent_of_another_env_is_an_error(joint_run, capsys):
    from robot_envs.tools.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--agent", str(joint_run), "--env", "cartesian"])
    assert exc.value.code == 2 and "trained on robot_envs/JointTracking-v0, not robot_envs/CartesianTracking-v0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--agent", "/nonexistent/run"])
    assert "no agent at /nonexistent/run" in capsys.readouterr().err


@pytest.mark.slow
def test_residual_sac_lowers_the_payload_tracking_error_on_unseen_seeds(tmp_path):
    """JointTracking, Panda, computed_torque under a 2 kg payload it does not know: the default SAC config's residual,
    100k env steps (293 s of training on 2 loaded cores), lowers the RMS tracking error over the last half of each
    10 s episode on the evaluation seeds 100–102 (never trained on) by ≥ 2× (the issue's bar). Measured with this
    seed: 9.17e-2 → 2.09e-2 rad, 4.39× (`robot-envs train --env joint --controller computed_torque --timesteps 100000
    --seed 0 --env-kwargs '{"payload_mass": 2.0}'`, then `robot-envs evaluate --agent <run>`)."""
    from agents.evaluation import evaluate_agent
    from agents.train import TrainConfig, train

    run = train(TrainConfig(env="joint", controller="computed_torque", algo="sac", timesteps=100_000, seed=0,
                            env_kwargs={"payload_mass": 2.0}, out=str(tmp_path / "run"), progress="off"))
    result = evaluate_agent(run, echo=lambda *_: None)
    assert result["summaries"]["baseline"]["rms_error"] > 0.05  # the payload hurts computed torque
    assert result["improvement"] >= 2.0, result["improvement"]


@pytest.mark.bars
def test_compare_tables_baseline_residual_and_scratch_over_training_seeds(tmp_path, capsys):
    import json

    from robot_envs.tools.cli import main

    out = tmp_path / "cmp"
    main(["compare", "--env", "joint", "--timesteps", "400", "--seeds", "2", "--eval-seeds", "100,101",
          "--config", tiny_config(tmp_path / "c.yaml", "joint"), "--out", str(out)])
    result = json.load(open(out / "compare.json"))
    rows = {r["variant"].split()[0]: r for r in result["rows"]}
    assert set(rows) == {"baseline", "residual", "scratch"} and rows["residual"]["runs"] == 2
    for variant in ("residual", "scratch"):
        per_seed = rows[variant]["per_seed"]
        assert len(per_seed) == 2 and rows[variant]["mean"] == pytest.approx(np.mean(per_seed))
        assert result["runs"][f"{variant}/s1"]["summary"]["episodes"] == 2
    # Scratch's 400 steps of raw torque are far from a computed-torque baseline (~1e-4 rad).
    assert rows["scratch"]["mean"] > 10 * rows["baseline"]["mean"]
    assert (out / "learning_curves.png").stat().st_size > 0 and (out / "compare.csv").is_file()
    assert (out / "residual" / "s1" / "model.zip").is_file() and (out / "scratch" / "s0" / "eval.csv").is_file()


@pytest.mark.bars
def test_agent_metrics_are_the_baseline_evaluations_own():
    """A zero-residual episode scored by agents.evaluation gives what `robot-envs evaluate` reports for that
    episode: JointTracking's payload case (RMS over the last half), PegInHole's c0.5_noise_rigid case."""
    from agents.envs import make_env
    from agents.evaluation import run_episode
    from robot_envs.tools.evaluation import joint, peg

    env = make_env("robot_envs/JointTracking-v0", {"controller": "computed_torque", "payload_mass": 2.0, "episode_seconds": 1.0})
    mine = run_episode(env, None, 100, "joint")
    theirs = joint.run_episode(joint.ENV_ID, "computed_torque", "panda", "payload", 100, 1.0)
    assert mine["rms_error"] == theirs.rms_error and mine["max_error"] == theirs.max_error
    env = make_env(peg.ENV_ID, {"controller": "impedance", "episode_seconds": 1.0, **peg.CASES["c0.5_noise_rigid"]["env"]})
    mine = run_episode(env, None, 101, "peg")
    theirs = peg.run_episode("impedance", "panda", "c0.5_noise_rigid", 101, 1.0)
    for key in ("success", "outcome", "max_force", "mean_contact_force", "max_penetration"):
        assert mine[key] == theirs.__dict__[key] or (mine[key] != mine[key] and theirs.__dict__[key] != theirs.__dict__[key]), key


def test_compare_second_metric_is_the_mean_over_runs_of_each_runs_mean():
    """PegInHole's insertion time beside the success rate: the baseline's own mean and interval, each variant's mean
    over the runs that inserted at all, with a t-interval (t₀.₉₇₅(2) = 4.303 for 3 runs), written out."""
    from agents.compare import add_second_metric

    rows = [{"variant": "baseline"}, {"variant": "residual"}, {"variant": "scratch"}]
    baseline = {"insert_time": 3.5, "insert_time_ci95": 0.1}
    residual = [{"insert_time": t} for t in (3.0, 3.2, 3.4)]
    scratch = [{"insert_time": math.nan}, {"insert_time": 4.0}, {}]
    add_second_metric(rows, baseline, [residual, scratch], "peg")
    assert rows[0]["second_mean"] == 3.5 and rows[0]["second_ci95"] == 0.1 and rows[0]["second_unit"] == "s"
    assert rows[1]["second_mean"] == pytest.approx(3.2) and rows[1]["second_runs"] == 3
    assert rows[1]["second_ci95"] == pytest.approx(4.302653 * 0.2 / math.sqrt(3), rel=1e-6)
    assert rows[2]["second_mean"] == 4.0 and rows[2]["second_runs"] == 1 and math.isnan(rows[2]["second_ci95"])
    assert add_second_metric([{"variant": "baseline"}], {}, [], "joint") == [{"variant": "baseline"}]


@pytest.mark.bars
def test_compare_variants_residual_alone_and_bad_variants(tmp_path):
    """--variants residual trains the residual runs only (no scratch directory, no scratch row); a set without the
    residual, or an unknown name, raises naming the valid ones."""
    import json

    from agents.compare import CompareConfig, compare
    from robot_envs.tools.cli import main

    out = tmp_path / "cmp"
    main(["compare", "--env", "joint", "--timesteps", "200", "--seeds", "1", "--eval-seeds", "100", "--variants", "residual",
          "--config", tiny_config(tmp_path / "c.yaml", "joint"), "--out", str(out)])
    rows = json.load(open(out / "compare.json"))["rows"]
    assert [r["variant"].split()[0] for r in rows] == ["baseline", "residual"]
    assert (out / "residual" / "s0" / "model.zip").is_file() and not (out / "scratch").exists()
    for bad, message in ((("scratch",), "residual must be among them"), (("residual", "resid"), "unknown variant.s. resid; choose from: "
                         "residual, scratch"), ((), "residual must be among them"), (("residual", "residual"), "names a variant twice")):
        with pytest.raises(ValueError, match=message):
            compare(CompareConfig(env="joint", variants=bad, out=str(tmp_path / "x")))


def test_actor_lr_scale_slows_the_actor_after_the_warm_up(tmp_path):
    """actor_lr_scale 0.1: after the warm-up the actor's optimizer runs at 0.1 × the learning rate, the critic's at
    1 ×; a scale outside (0, 1] raises."""
    _, model = built("joint", "sac", tmp_path, residual={"learning_starts": 50, "actor_warmup_steps": 5, "actor_lr_scale": 0.1},
                     algo_kwargs={"batch_size": 32, "buffer_size": 5000, "learning_rate": 1e-3})
    model.learn(150)
    assert model._n_updates > 5
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4, rel=1e-12)
    assert model.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3, rel=1e-12)
    (tmp_path / "b").mkdir()
    with pytest.raises(ValueError, match=r"actor_lr_scale must be a number in \(0, 1\]"):
        built("joint", "sac", tmp_path / "b", residual={"learning_starts": 50, "actor_lr_scale": 0.0})
