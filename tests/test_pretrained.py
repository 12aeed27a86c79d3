"""The agents shipped in pretrained/: small, the policy and its run's metadata only, each with a README giving the
command that trained it; each loads from the repository root and acts on its env."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = pathlib.Path(__file__).resolve().parents[1]
PRETRAINED = sorted(p for p in (ROOT / "pretrained").iterdir() if p.is_dir())
#: What a shipped agent holds: no replay buffer, checkpoints or TensorBoard logs. peg_warmup.yaml: the --config it trained with.
FILES = {"model.zip", "vecnormalize.pkl", "config.yaml", "train.json", "eval.csv", "README.md"}


def test_shipped_agents_are_small_and_hold_the_policy_and_metadata_only():
    assert [p.name for p in PRETRAINED] == ["joint_payload2_computed_torque_sac", "peg_impedance_sac", "visual_ibvs_mean_sac"]
    total = 0
    for agent in PRETRAINED:
        names = {p.name for p in agent.iterdir()}
        assert FILES <= names and names - FILES <= {"peg_warmup.yaml"}, (agent.name, names)
        assert all(p.is_file() for p in agent.iterdir()), agent.name  # no checkpoints/ or logs/
        assert (agent / "model.zip").stat().st_size < 1_000_000
        total += sum(p.stat().st_size for p in agent.iterdir())
    assert total < 3_000_000


@pytest.mark.parametrize("agent", PRETRAINED, ids=[p.name for p in PRETRAINED])
def test_shipped_agent_loads_and_acts_on_its_env(agent, monkeypatch):
    """From the repository root, as the README's `robot-envs evaluate --agent pretrained/<name>`: the path loads, its
    env is rebuilt, and one env step of the trained policy is a bounded residual that is not the zero of an
    untrained one."""
    import agents

    monkeypatch.chdir(ROOT)
    loaded = agents.load(f"pretrained/{agent.name}")
    env = agents.make_env(loaded)
    try:
        obs, _ = env.reset(seed=100)
        action, _ = loaded.predict(obs)
        assert action in env.action_space and np.abs(action).max() > 1e-3
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.all(np.isfinite(obs)) and np.isfinite(reward) and not info["unstable"]
    finally:
        env.close()


@pytest.mark.parametrize("agent", PRETRAINED, ids=[p.name for p in PRETRAINED])
def test_shipped_agent_readme_gives_its_training_and_evaluation_commands(agent):
    import yaml

    text = (agent / "README.md").read_text()
    config = yaml.safe_load((agent / "config.yaml").read_text())
    assert "robot-envs train" in text and f"robot-envs evaluate --agent pretrained/{agent.name}" in text
    assert f"--timesteps {config['timesteps']}" in text and f"--seed {config['seed']}" in text
