"""Residual agents on VisualServo-v0 (agents/, `--env visual`): the untrained residual is ibvs_mean step for step,
with the Box observation and with obs_image=True (MultiInputPolicy, NatureCNN on the image); the metric (success
rate, steps to converge) is the episode's own; short training runs of both observations; save → load round trips."""

from __future__ import annotations

import csv
import json
import time

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

ENV_ID = "robot_envs/VisualServo-v0"
#: The free camera (no arm: ~500 steps/s) converges in ~3 s; 4 s episodes (100 camera frames) leave it the time.
FREE = {"mount": "free", "episode_seconds": 4.0}
#: The image observation at 64×64 px (λ = 64 px: the same field of view as the default 128 px at λ = 128): NatureCNN
#: still fits (64 → 15 → 6 → 4) and its gradient step costs ~1/4 of the default image's.
SMALL_IMAGE = {"obs_image": True, "resolution": [64, 64], "focal_length": 64.0}


def tiny_config(path, env_kwargs: dict, **entry) -> str:
    base = {"env_kwargs": env_kwargs, "policy_kwargs": {"net_arch": [16, 16]},
            "residual": {"learning_starts": 100, "log_std_init": -3.0, "policy_warmup": True, "actor_warmup_steps": 0},
            "algo_kwargs": {"batch_size": 32, "buffer_size": 3000, "train_freq": 4},
            "eval": {"freq": 500, "episodes": 2}, "checkpoint_freq": 500,
            "image": {"policy_kwargs": {"features_extractor_kwargs": {"cnn_output_dim": 16}},
                      "algo_kwargs": {"batch_size": 16, "buffer_size": 2000, "train_freq": 8}}}
    base.update(entry)
    with open(path, "w") as f:
        yaml.safe_dump({"version": "test", "visual": base}, f)
    return str(path)


def built(algo: str, tmp_path, env_kwargs: dict):
    """A resolved visual run and its untrained residual model (on ibvs_mean), as train() builds them."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.envs import make_vec_env
    from agents.train import TrainConfig, _build, _normalize_kwargs, resolve

    entry = {"ppo": {"algo_kwargs": {"n_steps": 64, "batch_size": 32}, "residual": {"log_std_init": -2.0},
                     "image": {"policy_kwargs": {"features_extractor_kwargs": {"cnn_output_dim": 16}}}},
             "td3": {"residual": {"learning_starts": 100, "action_noise_std": 0.05}}}.get(algo, {})
    run = resolve(TrainConfig(env="visual", controller="ibvs_mean", algo=algo, timesteps=100,
                              config=tiny_config(tmp_path / "c.yaml", env_kwargs, **entry)))
    venv = make_vec_env(run["env_id"], run["env_kwargs"], 1, 0)
    venv = VecNormalize(venv, **_normalize_kwargs(run["hyperparams"]["normalize"], venv.observation_space))
    return run, _build(run, venv)


def episode(env_kwargs, seed, act):
    from agents.envs import make_env

    env = make_env(ENV_ID, env_kwargs)
    obs, _ = env.reset(seed=seed)
    trace, rewards, infos = [], [], []
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(6, np.float32) if act is None else act(obs))
        state = obs["state"] if isinstance(obs, dict) else obs
        trace.append(np.concatenate([state, info["camera_pose"], [info["time"]]]))
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            env.close()
            return np.array(trace), np.array(rewards), infos


def random_obs(space, n: int, rng):
    if hasattr(space, "spaces"):
        return {k: random_obs(s, n, rng) for k, s in space.spaces.items()}
    if space.dtype == np.uint8:
        return rng.integers(0, 256, (n, *space.shape), dtype=np.uint8)
    return rng.normal(0, 100, (n, *space.shape)).astype(np.float32)


@pytest.mark.parametrize("mount", ["free", "eye_in_hand"])
def test_untrained_residual_agent_is_ibvs_mean_step_for_step(tmp_path, mount):
    """Zero output layer: the deterministic residual is exactly 0, so the episode (features, camera poses, rewards,
    return, steps to converge) is ibvs_mean's, under a 10 % focal error and a 2° hand–eye error."""
    kwargs = {**FREE, "focal_error": 0.1} if mount == "free" else {"mount": "eye_in_hand", "episode_seconds": 4.0, "focal_error": 0.1,
                                                                    "extrinsic_rotation_error": 2.0}
    run, model = built("sac", tmp_path, kwargs)
    obs = random_obs(model.observation_space, 32, np.random.default_rng(0))
    assert np.all(model.predict(obs, deterministic=True)[0] == 0.0)
    act = lambda o: model.predict(o, deterministic=True)[0]  # noqa: E731
    agent_trace, agent_r, agent_infos = episode(run["env_kwargs"], 100, act)
    base_trace, base_r, base_infos = episode(run["env_kwargs"], 100, None)
    assert np.array_equal(agent_trace, base_trace) and np.array_equal(agent_r, base_r) and agent_r.sum() == base_r.sum()
    assert base_infos[-1]["is_success"] and agent_infos[-1]["is_success"]  # converged, in the same number of steps


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_untrained_image_agent_is_the_baseline(tmp_path, algo):
    """obs_image=True: a Dict (uint8 image, state) → MultiInputPolicy with NatureCNN on the image; the zeroed output
    layer still gives exactly 0 on any image and state, and the episode is the baseline's."""
    from stable_baselines3.common.torch_layers import CombinedExtractor, NatureCNN

    run, model = built(algo, tmp_path, {**FREE, **SMALL_IMAGE})
    extractor = model.policy.actor.features_extractor if algo != "ppo" else model.policy.features_extractor
    assert isinstance(extractor, CombinedExtractor) and isinstance(extractor.extractors["image"], NatureCNN)
    assert model.observation_space["image"].shape == (3, 64, 64)  # VecTransposeImage: (C, H, W) for the CNN
    obs = random_obs(model.observation_space, 16, np.random.default_rng(1))
    assert np.all(model.predict(obs, deterministic=True)[0] == 0.0)
    # The env's own (H, W, C) observation, one at a time, as evaluation feeds it.
    act = lambda o: model.predict(o, deterministic=True)[0]  # noqa: E731
    agent_trace, agent_r, _ = episode(run["env_kwargs"], 101, act)
    base_trace, base_r, _ = episode(run["env_kwargs"], 101, None)
    assert np.array_equal(agent_trace, base_trace) and np.array_equal(agent_r, base_r)


def test_visual_metrics_are_the_episodes_own():
    """success and steps_to_converge read by hand off the episode's infos; a failed episode counts the episode's length."""
    from agents.envs import make_env
    from agents.evaluation import run_episode, summarize

    kwargs = {**FREE, "controller": "ibvs_mean"}
    _, _, infos = episode(kwargs, 102, None)
    first = next(i for i, info in enumerate(infos) if info["is_success"])
    env = make_env(ENV_ID, kwargs)
    ok = run_episode(env, None, 102, "visual")
    assert ok["success"] and ok["steps_to_converge"] == first + 1 == len(infos)
    assert ok["time_to_converge"] == pytest.approx((first + 1) / 25.0) and ok["final_error_px"] < 1.0
    short = make_env(ENV_ID, {**kwargs, "episode_seconds": 0.2})  # 5 frames: too short for this start
    assert first + 1 > 5
    failed = run_episode(short, None, 102, "visual")
    assert not failed["success"] and failed["steps_to_converge"] == 5 and np.isnan(failed["time_to_converge"])
    # Losing the target ends an episode early: still counted at the episode's length (losing it is no shortcut).
    away = make_env(ENV_ID, FREE)  # no controller: the action is the camera's twist, here sideways at full speed
    lost = run_episode(away, lambda o: np.array([1, 0, 0, 0, 0, 0], np.float32), 102, "visual")
    assert lost["all_features_lost"] and lost["steps"] < 100 and lost["steps_to_converge"] == 100 and not lost["success"]
    s = summarize([ok, failed], "visual")
    assert s["successes"] == 1 and s["success_rate"] == 50.0 and s["steps_to_converge"] == (first + 1 + 5) / 2
    assert 0 < s["success_low"] < 50 < s["success_high"] < 100


@pytest.fixture(scope="module")
def box_run(tmp_path_factory):
    from robot_envs.tools.cli import main

    d = tmp_path_factory.mktemp("visual_box")
    start = time.perf_counter()
    main(["train", "--env", "visual", "--controller", "ibvs_mean", "--algo", "sac", "--timesteps", "1500", "--seed", "1",
          "--config", tiny_config(d / "c.yaml", FREE), "--env-kwargs", '{"focal_error": 0.1}', "--out", str(d / "run")])
    return d / "run", time.perf_counter() - start


@pytest.fixture(scope="module")
def image_run(tmp_path_factory):
    from robot_envs.tools.cli import main

    d = tmp_path_factory.mktemp("visual_image")
    start = time.perf_counter()
    main(["train", "--env", "visual", "--algo", "sac", "--timesteps", "1000", "--seed", "2",
          "--config", tiny_config(d / "c.yaml", {**FREE, **SMALL_IMAGE}, eval={"freq": 500, "episodes": 1}), "--out", str(d / "run")])
    return d / "run", time.perf_counter() - start


@pytest.mark.bars
def test_short_box_training_run(box_run):
    """1.5k steps on the free camera: the run directory, the visual metric in eval.csv, the residual trained."""
    run, _ = box_run
    config = yaml.safe_load(open(run / "config.yaml"))
    assert config["env_id"] == ENV_ID and config["env_kwargs"]["controller"] == "ibvs_mean"
    assert config["eval_seeds"] == [5000, 5001] and config["train_env_seeds"] == [1100]
    rows = list(csv.DictReader(open(run / "eval.csv")))
    assert [int(r["timesteps"]) for r in rows] == [0, 500, 1000, 1500]
    assert set(rows[0]) >= {"success_rate", "steps_to_converge", "steps_to_converge_ci95", "return"}
    assert float(rows[0]["success_rate"]) == 100.0  # the untrained residual is ibvs_mean, which converges on both
    assert json.load(open(run / "train.json"))["timesteps_done"] == 1500
    # No wall-time bound: the machines are noisy (a loaded machine took 116 s, an idle one < 60 s); speed is the
    # benchmark's (scripts/train_throughput.py), and .ci/run's total its budget.


@pytest.mark.bars
def test_short_image_training_run(image_run):
    """1k steps with obs_image=True: MultiInputPolicy, VecNormalize on "state" only (the uint8 image unscaled),
    the image block of the config applied."""
    import pickle

    run, _ = image_run
    hp = yaml.safe_load(open(run / "config.yaml"))["hyperparams"]
    assert hp["algo_kwargs"]["batch_size"] == 16 and hp["policy_kwargs"]["features_extractor_kwargs"] == {"cnn_output_dim": 16}
    assert "image" not in hp
    norm = pickle.load(open(run / "vecnormalize.pkl", "rb"))
    assert norm.norm_obs_keys == ["state"] and set(norm.obs_rms) == {"state"}
    assert np.any(norm.obs_rms["state"].var > 0)
    assert len(list(csv.DictReader(open(run / "eval.csv")))) == 3


@pytest.mark.parametrize("which", ["box_run", "image_run"])
@pytest.mark.bars
def test_load_reproduces_the_trained_visual_policy(which, request, tmp_path):
    """The loaded agent on its rebuilt env reproduces the last evaluation's return exactly (its normalization of the
    state, SB3's VecNormalize's own); save → load gives identical deterministic actions."""
    from stable_baselines3.common.vec_env import VecNormalize

    import agents
    from agents.envs import make_vec_env
    from agents.evaluation import run_episode

    run, _ = request.getfixturevalue(which)
    agent = agents.load(str(run), env="visual")
    env = agents.make_env(agent)
    last = list(csv.DictReader(open(run / "eval.csv")))[-1]
    returns = [run_episode(env, lambda o: agent.predict(o)[0], seed, "visual")["return"] for seed in agent.config["eval_seeds"]]
    assert np.mean(returns) == pytest.approx(float(last["return"]), rel=1e-12)
    raw = agents.make_env(agent).unwrapped
    obs, _ = raw.reset(seed=103)
    for _ in range(5):
        obs, *_ = raw.step(np.zeros(6, np.float32))
    reference = VecNormalize.load(str(run / "vecnormalize.pkl"), make_vec_env(agent.env_id, agent.env_kwargs, 1, 0))
    ours, theirs = agent.normalize_obs(obs), reference.normalize_obs(obs)
    if isinstance(obs, dict):
        assert np.array_equal(ours["image"], obs["image"]) and np.allclose(ours["state"], theirs["state"], atol=1e-6)
        assert not np.allclose(ours["state"], obs["state"])
    else:
        assert np.allclose(ours, theirs, atol=1e-6)
    obs = ours
    batch = {k: np.repeat(v[None], 4, 0) for k, v in obs.items()} if isinstance(obs, dict) else np.repeat(obs[None], 4, 0)
    actions = agent.predict(batch)[0]
    assert np.abs(actions).max() > 0  # trained: no longer the zero residual
    agent.model.save(tmp_path / "again.zip")
    for name in ("config.yaml", "vecnormalize.pkl"):
        (tmp_path / name).write_bytes((run / name).read_bytes())
    assert np.array_equal(agents.load(str(tmp_path / "again.zip")).predict(batch)[0], actions)


@pytest.mark.bars
def test_evaluate_agent_reports_success_and_steps_to_converge(box_run, tmp_path, capsys):
    from robot_envs.tools.cli import main

    run, _ = box_run
    main(["evaluate", "--agent", str(run), "--seeds", "100,101", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "sac residual on ibvs_mean" in out and "ibvs_mean (zero residual)" in out and "steps to converge" in out
    result = json.load(open(tmp_path / "agents" / "run" / "results.json"))
    assert result["metric"] == "success_rate" and result["summaries"]["baseline"]["success_rate"] == 100.0
    rows = list(csv.DictReader(open(tmp_path / "agents" / "run" / "episodes.csv")))
    steps = {(r["policy"], r["seed"]): int(r["steps_to_converge"]) for r in rows}
    diff = [steps["agent", s] - steps["baseline", s] for s in ("100", "101")]
    assert result["paired"]["mean"] == pytest.approx(np.mean(diff)) and result["paired"]["n"] == 2


@pytest.mark.bars
def test_image_agent_on_the_box_env_is_rejected(image_run):
    import agents
    from agents.envs import make_env

    run, _ = image_run
    agent = agents.load(str(run))
    with pytest.raises(ValueError, match="observation_space"):
        agent.check_env(make_env(ENV_ID, FREE))


def test_visual_metrics_agree_with_the_baseline_evaluation():
    """A zero-residual episode scored by agents.evaluation gives what `robot-envs evaluate --env visual` reports for
    it (free_calibration: focal_error 0.1): success, the frames to converge, the final pixel error."""
    from agents.envs import make_env
    from agents.evaluation import run_episode
    from robot_envs.tools.evaluation import visual

    case = visual.CASES["free_calibration"]["env"]
    env = make_env(ENV_ID, {"controller": "ibvs_mean", "features": "image", "episode_seconds": 4.0, **case})
    mine = run_episode(env, None, 100, "visual")
    theirs = visual.run_episode("ibvs_mean", "panda", "free_calibration", 100, "image", 4.0)
    assert mine["success"] == theirs.success is True
    assert mine["steps_to_converge"] == theirs.converge_steps and mine["final_error_px"] == theirs.final_feature_error
