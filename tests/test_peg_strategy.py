"""PegInHole's named strategies: the "twist" strategy's phase logic against its written-out rule
(robot_envs.tasks.insertion, no physics), the legacy default, the names' errors, and a reduced bar on evaluation
seeds (slow)."""

from __future__ import annotations

import numpy as np
import pytest

import robot_envs  # noqa: F401
from robot_envs.envs.peg_in_hole import PegInHoleEnv
from robot_envs.tasks.insertion import STRATEGIES, InsertionStrategy, StrategyConfig, peg_down_rotation, strategy_config

HOLE = np.array([0.5, 0.0, 0.25])
YAW = 0.3
DT = 0.05
PUSH = np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])  # the peg pushes 5 N down (γ convention: f_z < 0)


def test_legacy_is_the_default_and_twist_only_turns_the_peg():
    assert STRATEGIES["legacy"] == {}
    assert strategy_config() == StrategyConfig() == strategy_config("legacy")
    twist = strategy_config("twist")
    assert twist.yaw_offset == pytest.approx(np.radians(1.0))
    # Every other field is the legacy one.
    assert strategy_config("twist", yaw_offset=0.0) == StrategyConfig()
    env = PegInHoleEnv(controller="impedance")
    try:
        assert env.strategy_config == StrategyConfig()
    finally:
        env.close()


@pytest.mark.parametrize("name, overrides, message", [
    ("spiral", {}, "unknown strategy 'spiral'; choose one of: legacy, twist"),
    ("legacy", {"pitch": 1.0}, r"unknown strategy_kwargs field\(s\) \['pitch'\]; valid: approach_height"),
    ("twist", {"yaw_offset": float("nan")}, "yaw_offset must be finite"),
])
def test_errors_name_the_problem_and_the_choices(name, overrides, message):
    with pytest.raises(ValueError, match=message):
        strategy_config(name, **overrides)
    with pytest.raises(ValueError, match=message):
        PegInHoleEnv(controller="impedance", strategy=name, strategy_kwargs=overrides)


def _phases(config: StrategyConfig, contact_depth: float | None, tip_yaw: float):
    """Drive the strategy with the tip on its set-point; a contact (5 N) once the tip is contact_depth below the
    mouth (None: never), and the tip dropping into the hole after 5 search steps; return the (phase, R) of each step."""
    s = InsertionStrategy(config, clearance=1e-4, chamfer=1e-3)
    s.reset(HOLE, YAW, 0.04, HOLE + [0.004, -0.003, 0.05])
    tip, out = s.p.copy(), []
    for _ in range(400):
        depth = HOLE[2] - tip[2]
        touching = contact_depth is not None and depth >= contact_depth
        sp = s.update(tip, depth, PUSH if touching else np.zeros(6), DT, tip_yaw=tip_yaw)
        out.append((sp.phase, sp.R))
        if sp.phase == "insert":
            break
        tip = sp.p + sp.v * DT
        if sum(p == "search" for p, _ in out) >= 5:
            tip[2] = HOLE[2] - config.drop - 1e-4  # the spiral found the hole: the tip drops
    return out


@pytest.mark.parametrize("contact_depth", [None, 2e-4])
def test_twist_turns_the_peg_by_the_offset_until_insert_frees_its_yaw(contact_depth):
    """Written-out rule of "twist": approach, descend and search hold R = peg_down(ψ̂ + yaw_offset) (ψ̂ the estimated
    yaw); every transition is the legacy one (a drop below the mouth without contact: insert; a contact: search);
    insert follows the tip's yaw."""
    config = strategy_config("twist")
    legacy = _phases(strategy_config("legacy"), contact_depth, tip_yaw=YAW + 0.01)
    twist = _phases(config, contact_depth, tip_yaw=YAW + 0.01)
    assert [p for p, _ in twist] == [p for p, _ in legacy]  # the same phase sequence, step for step
    phases = [p for p, _ in twist]
    assert phases[-1] == "insert" and ("search" in phases) == (contact_depth is not None)
    for phase, R in twist[:-1]:
        np.testing.assert_allclose(R, peg_down_rotation(YAW + config.yaw_offset), atol=1e-12)
    for phase, R in legacy[:-1]:
        np.testing.assert_allclose(R, peg_down_rotation(YAW), atol=1e-12)
    # Insert: the tip's yaw, in both.
    np.testing.assert_allclose(twist[-1][1], peg_down_rotation(YAW + 0.01), atol=1e-12)
    np.testing.assert_allclose(legacy[-1][1], peg_down_rotation(YAW + 0.01), atol=1e-12)


@pytest.mark.bars
def test_twist_in_the_env_turns_the_real_peg_before_contact():
    """In PyBullet: after the approach, the true tip's yaw differs from the true hole's by ≈ yaw_offset (exact estimate),
    and by ≈ 0 under the legacy strategy."""
    out = {}
    for name in ("legacy", "twist"):
        env = PegInHoleEnv(controller="impedance", strategy=name, hole_position_noise=0.0, hole_yaw_noise=0.0)
        try:
            env.reset(seed=100)
            for _ in range(20):  # 1 s: the approach is over, no contact yet
                _, _, _, _, info = env.step(np.zeros(4))
            assert info["phase"] == "descend" and np.linalg.norm(info["contact_force"]) == 0
            _, R = env.plant_model.forward_kinematics(env.robot.state()[0])
            out[name] = (np.arctan2(R[1, 0], R[0, 0]) - env.hole_true[1] + np.pi) % (2 * np.pi) - np.pi
        finally:
            env.close()
    assert abs(out["legacy"]) < np.radians(0.05)
    assert abs(out["twist"] - np.radians(1.0)) < np.radians(0.05)


@pytest.mark.slow
def test_reduced_bar_twist_inserts_at_a_tenth_of_a_millimetre_with_an_exact_estimate():
    """The bar on 10 evaluation seeds (docs/benchmark.md quotes 50): impedance under "twist", exact estimate, 0.1 mm
    clearance, inserts at least 8 of 10 (the legacy strategy: 8 % on seeds 100–149)."""
    from tests._peg import successes

    assert successes(range(100, 110), strategy="twist", clearance=1e-4, hole_position_noise=0.0, hole_yaw_noise=0.0) >= 8
