"""Determinism as Gymnasium's own env checks test it, over every row of the env table: two envs reset with the same
seed and given the same actions give the same rollout bit for bit — side by side in one process (stepped in turn, so
no state is shared between them), in a fresh Python process (`subprocess`), and as the sub-envs of
`gymnasium.make_vec(..., vectorization_mode="sync" | "async")` with 1 and 2 of them (reset(seed=s) seeds sub-env i
with s + i, so sub-env i must be the single env of seed s + i). A different seed gives a different rollout: the
comparison can fail. docs/development.md, "What is bit-identical, and where", says what holds beyond one machine.

Short episodes and a few steps per env (PegInHole and VisualServo are the slow ones); VisualServo free-flying with
exact features, where the point is the env's determinism, not the renderer's."""

from __future__ import annotations

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from robot_envs.core.env_table import default_rows

import robot_envs  # noqa: F401  (registers the envs)
from robot_envs import ENVS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: Per env: kwargs that keep make/reset cheap (episodes far longer than STEPS: no truncation, no autoreset).
KWARGS = {
    "joint": {"episode_seconds": 1.0},
    "cartesian": {"cycles": 1},
    "peg": {"episode_seconds": 1.0},
    "visual": {"mount": "free", "features": "exact", "episode_seconds": 2.0},
}
STEPS = {"joint": 6, "cartesian": 6, "peg": 4, "visual": 5}
SEED = 7


def _actions(space: gym.spaces.Box, steps: int) -> np.ndarray:
    """The same action sequence for every run: seeded, not drawn from the env's space (whose RNG is the env's); a fifth of the range."""
    rng = np.random.default_rng(12345)
    return (0.2 * rng.uniform(space.low, space.high, size=(steps, *space.shape))).astype(space.dtype)  # small: no divergence


def _flat(obs) -> np.ndarray:
    """An observation as one array (a Dict space's blocks in key order)."""
    if isinstance(obs, dict):
        return np.concatenate([np.asarray(obs[k], dtype=np.float64).ravel() for k in sorted(obs)])
    return np.asarray(obs, dtype=np.float64).ravel()


def rollout(key: str, seed: int = SEED) -> dict[str, np.ndarray]:
    """One env of row `key` reset with `seed`, stepped with _actions: observations (reset's first), rewards, flags."""
    env = gym.make(ENVS[key].id, **KWARGS[key])
    try:
        obs, _ = env.reset(seed=seed)
        observations, rewards, flags = [_flat(obs)], [], []
        for action in _actions(env.action_space, STEPS[key]):
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(_flat(obs))
            rewards.append(float(reward))
            flags.append((bool(terminated), bool(truncated)))
    finally:
        env.close()
    return {"obs": np.array(observations), "reward": np.array(rewards), "flags": np.array(flags)}


def _assert_identical(a: dict, b: dict, what: str) -> None:
    # exact: the same code on the same inputs in the same engine; any difference is a determinism bug
    for name in ("obs", "reward", "flags"):
        assert a[name].shape == b[name].shape, (what, name)
        assert a[name].tobytes() == b[name].tobytes(), f"{what}: {name} differs, max |Δ| = {np.abs(a[name] - b[name]).max()}"


@pytest.fixture(scope="module")
def reference():
    """The single-env rollouts of seeds SEED and SEED + 1, per row (computed once per row)."""
    cache: dict = {}

    def get(key: str, seed: int = SEED) -> dict:
        if (key, seed) not in cache:
            cache[key, seed] = rollout(key, seed)
        return cache[key, seed]

    return get


@pytest.mark.parametrize("key", list(default_rows()))
def test_two_envs_side_by_side_with_the_same_seed_give_the_same_rollout(key, reference):
    """Two envs alive at once, stepped in turn: nothing one does moves the other (no shared global state); each is the
    single env's rollout; another seed gives another rollout (so the comparison has power)."""
    envs = [gym.make(ENVS[key].id, **KWARGS[key]) for _ in range(2)]
    try:
        runs = [{"obs": [_flat(e.reset(seed=SEED)[0])], "reward": [], "flags": []} for e in envs]
        for action in _actions(envs[0].action_space, STEPS[key]):
            for env, run in zip(envs, runs):
                obs, reward, terminated, truncated, _ = env.step(action)
                run["obs"].append(_flat(obs))
                run["reward"].append(float(reward))
                run["flags"].append((bool(terminated), bool(truncated)))
    finally:
        for e in envs:
            e.close()
    runs = [{k: np.array(v) for k, v in r.items()} for r in runs]
    _assert_identical(runs[0], runs[1], f"{key}: two envs side by side")
    _assert_identical(runs[0], reference(key), f"{key}: side by side vs alone")
    other = reference(key, SEED + 1)
    assert not np.array_equal(other["obs"], runs[0]["obs"]), f"{key}: seed {SEED + 1} gave seed {SEED}'s rollout"


@pytest.mark.parametrize("key", list(default_rows()))
@pytest.mark.bars
def test_a_rollout_in_a_fresh_process_is_the_same_bit_for_bit(key, reference, tmp_path):
    """The rollout re-run by another Python interpreter (fresh imports, fresh PyBullet, its own hash seed)."""
    out = tmp_path / f"{key}.npz"
    code = ("import numpy as np; from tests.test_determinism import rollout; "
            f"np.savez({str(out)!r}, **rollout({key!r}, {SEED}))")
    env = {**os.environ, "PYTHONHASHSEED": "random"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with np.load(out) as saved:
        theirs = {k: saved[k] for k in ("obs", "reward", "flags")}
    _assert_identical(theirs, reference(key), f"{key}: subprocess vs this process")


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("num_envs", [1, 2])
@pytest.mark.parametrize("key", list(default_rows()))
def test_make_vec_sub_env_i_is_the_single_env_of_seed_plus_i(key, num_envs, mode, reference):
    """gymnasium.make_vec(id, num_envs, vectorization_mode=mode); reset(seed=SEED) seeds sub-env i with SEED + i;
    every sub-env given the same actions must be the single env's rollout of its seed, bit for bit (async: each
    sub-env in its own worker process)."""
    vec = gym.make_vec(ENVS[key].id, num_envs=num_envs, vectorization_mode=mode, **KWARGS[key])
    try:
        obs, _ = vec.reset(seed=SEED)
        observations, rewards, flags = [[_flat(_sub(obs, i))] for i in range(num_envs)], [[] for _ in range(num_envs)], [[] for _ in range(num_envs)]
        for action in _actions(vec.single_action_space, STEPS[key]):
            obs, reward, terminated, truncated, _ = vec.step(np.stack([action] * num_envs))
            for i in range(num_envs):
                observations[i].append(_flat(_sub(obs, i)))
                rewards[i].append(float(reward[i]))
                flags[i].append((bool(terminated[i]), bool(truncated[i])))
    finally:
        vec.close()
    for i in range(num_envs):
        got = {"obs": np.array(observations[i]), "reward": np.array(rewards[i]), "flags": np.array(flags[i])}
        _assert_identical(got, reference(key, SEED + i), f"{key}: make_vec {mode} x{num_envs}, sub-env {i}")


def _sub(obs, i: int):
    """Sub-env i's observation out of a batched one (a Dict space batches per key)."""
    return {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]
