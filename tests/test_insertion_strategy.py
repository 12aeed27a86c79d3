"""The insertion strategy's phase machine and set-points (robot_envs.tasks.insertion) against its rules written out:
each transition at its documented threshold from both sides, the spiral's spacing, centre and path speed, the
insert phase's axial lead and lateral following, the press task's point and force. No physics (the env's use of
the strategy: test_peg_env.py, test_peg_strategy.py). Added for the survivors of scripts/mutation.sh insertion."""

from __future__ import annotations

import numpy as np
import pytest

from robot_envs.tasks.insertion import InsertionStrategy, StrategyConfig, strategy_config

HOLE = np.array([0.5, -0.1, 0.25])
YAW = 0.4
DEPTH = 0.04
DT = 0.05


def _frame(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _push(newtons):
    """γ of a peg pushing down on the environment with `newtons` (f_z < 0)."""
    return np.array([0.0, 0.0, -newtons, 0.0, 0.0, 0.0])


def _at(phase, config=StrategyConfig(), task="insert", **kwargs):
    s = InsertionStrategy(config, task, **kwargs)
    s.reset(HOLE, YAW, DEPTH, HOLE + [0.003, 0.002, 0.05])
    s.phase, s.contact_z, s.p = phase, float(HOLE[2]), np.r_[s.target_xy, HOLE[2]]
    return s


def test_the_approach_ends_above_the_estimated_mouth_at_the_approach_height_and_speed():
    c = StrategyConfig()
    s = InsertionStrategy(c, "insert")
    start = HOLE + [0.003, 0.002, 0.05]
    s.reset(HOLE, YAW, DEPTH, start)
    above = HOLE + [0.0, 0.0, c.approach_height]
    sp = s.update(start, 0.0, np.zeros(6), DT)
    assert sp.phase == "approach" and not sp.selection.any()
    np.testing.assert_allclose(sp.v, (above - start) / np.linalg.norm(above - start) * c.approach_speed, rtol=1e-12)
    for _ in range(200):
        sp = s.update(s.p, 0.0, np.zeros(6), DT)
        if sp.phase != "approach":
            break
    assert sp.phase == "descend"
    np.testing.assert_allclose(sp.p, above, atol=1e-9)  # where the descent starts: the approach's end


@pytest.mark.parametrize("task", ["insert", "press"])
def test_the_descent_ends_at_the_contact_force_from_both_sides(task):
    c = StrategyConfig()
    for force, expected in [(0.97 * c.contact_force, "descend"), (1.03 * c.contact_force, "search" if task == "insert" else "press")]:
        s = _at("descend", task=task)
        s.p = s.p + [0.0, 0.0, 0.01]
        tip = s.p - [0.0, 0.0, 0.001]
        sp = s.update(tip, 0.0, _push(force), DT)
        assert sp.phase == expected, (force, sp.phase)
        if expected == "descend":
            np.testing.assert_allclose(sp.v, [0.0, 0.0, -c.descend_speed], rtol=1e-12)
        else:
            assert s.contact_z == pytest.approx(tip[2], abs=1e-15)  # the contact height is the tip's
    # A pull (f_z > 0) is no contact.
    s = _at("descend")
    assert s.update(s.p, 0.0, _push(-2 * c.contact_force), DT).phase == "descend"
    # search="none": a contact goes straight on to insert.
    s = _at("descend", config=StrategyConfig(search="none"))
    assert s.update(s.p, 0.0, _push(2 * c.contact_force), DT).phase == "insert"


@pytest.mark.parametrize("phase", ["descend", "search"])
def test_a_drop_below_the_mouth_by_more_than_drop_starts_the_insertion(phase):
    c = StrategyConfig()
    for depth, expected in [(0.9 * c.drop, phase), (1.1 * c.drop, "insert")]:
        s = _at(phase)
        assert s.update(s.p, depth, _push(c.contact_force / 2), DT).phase == expected, (phase, depth)
    # The press task never inserts: a drop keeps it descending.
    s = _at("descend", task="press")
    assert s.update(s.p, 2 * c.drop, np.zeros(6), DT).phase == "descend"


def test_the_insertion_is_done_at_the_hole_depth_from_both_sides():
    for depth, expected in [(DEPTH - 1e-4, "insert"), (DEPTH + 1e-4, "done")]:
        s = _at("insert")
        assert s.update(s.p, depth, np.zeros(6), DT).phase == expected


def test_the_search_is_an_archimedean_spiral_of_the_pitch_about_the_estimated_centre_at_the_search_speed():
    """r = b θ, b = pitch/2π, in the estimated hole frame (its yaw), at the contact height, with |Δp| = s·dt per step;
    it restarts at the centre beyond search_radius; the axis presses search_force. pitch: 0.8 (clearance + 2 chamfer)."""
    c = StrategyConfig(search_speed=0.002, search_radius=2e-3)
    clearance, chamfer = 2e-4, 5e-4
    s = _at("search", config=c, clearance=clearance, chamfer=chamfer)
    pitch = 0.8 * (clearance + 2 * chamfer)
    b = pitch / (2 * np.pi)
    centre = s.target_xy.copy()
    points, theta_prev = [], 0.0
    for k in range(400):
        sp = s.update(s.p, 0.0, _push(c.search_force), DT)
        assert sp.phase == "search" and sp.selection[2] == 1
        np.testing.assert_allclose(sp.wrench, -c.search_force * np.eye(6)[2], atol=0)  # the axial force, nothing else
        points.append(sp.p + sp.v * DT)  # where this step's set-point goes: the spiral's point of this step
    points = np.array(points)
    np.testing.assert_allclose(points[:, 2], HOLE[2], atol=1e-12)
    local = (points[:, :2] - centre) @ _frame(YAW)  # rows: Rᵀ(p − c), the hole frame
    r = np.linalg.norm(local, axis=1)
    assert r.max() <= c.search_radius + 1e-12
    assert r[0] == pytest.approx(c.search_speed * DT, rel=1e-9)  # it starts at the centre: r = bθ, θ = s·dt/b
    restarts = np.flatnonzero(np.diff(r) < -0.5 * c.search_radius)
    assert len(restarts) >= 1
    np.testing.assert_allclose(r[restarts + 1], 0.0, atol=1e-15)  # the restart is at the centre itself
    first = slice(0, restarts[0] + 1)
    theta = np.unwrap(np.arctan2(local[first, 1], local[first, 0]))
    np.testing.assert_allclose(r[first][3:], b * theta[3:], rtol=1e-9)  # r = bθ, θ counted in the hole frame
    # One turn later the radius has grown by the pitch.
    assert np.interp(theta[5] + 2 * np.pi, theta, r[first]) - r[first][5] == pytest.approx(pitch, rel=1e-6)
    steps = np.linalg.norm(np.diff(points[first], axis=0), axis=1)
    # The chord of each step: s·dt, to the explicit step's error (dθ from the radius at the step's start: ≤ 4 % here).
    np.testing.assert_allclose(steps[5:], c.search_speed * DT, rtol=0.05)


def test_the_insert_phase_leads_the_tip_down_follows_it_laterally_and_pushes_only_while_resisted():
    c = StrategyConfig()
    s = _at("insert")
    s.p = np.array([0.5, -0.1, HOLE[2] - 0.001])
    tip = np.array([0.5003, -0.1002, HOLE[2] - 0.0015])
    sp = s.update(tip, 0.0015, np.zeros(6), DT, tip_yaw=YAW + 0.02)
    np.testing.assert_allclose(sp.p[:2], tip[:2], atol=1e-15)  # follows the tip laterally
    goal_z = min(HOLE[2] - 0.001, tip[2] - c.insert_lead)
    assert sp.v[2] == pytest.approx(max(-c.insert_speed, (goal_z - (HOLE[2] - 0.001)) / DT), rel=1e-12)
    assert sp.v[2] == pytest.approx(-c.insert_speed)  # 2.5 mm to go in 50 ms: the speed limit binds
    assert not sp.selection.any()  # sliding freely: no force loop
    c_yaw = np.cos(YAW + 0.02)
    assert sp.R[0, 0] == pytest.approx(c_yaw, abs=1e-12)  # and in yaw
    # A small step: the lead, not the limit, sets the speed; never below the bottom (depth + overshoot).
    s = _at("insert")
    s.p = np.array([0.5, -0.1, HOLE[2] - DEPTH - c.depth_overshoot + 2e-4])
    tip = s.p + [0.0, 0.0, 1e-4]
    sp = s.update(tip, DEPTH - 1e-3, _push(1.1 * c.contact_force), DT)
    bottom = HOLE[2] - DEPTH - c.depth_overshoot
    assert sp.v[2] == pytest.approx((bottom - sp.p[2]) / DT, rel=1e-9)  # to the bottom, not the lead below the tip
    assert sp.selection[2] == 1  # resisted (> contact_force): pushes, axially only
    np.testing.assert_allclose(sp.wrench, -c.insert_force * np.eye(6)[2], atol=0)
    s = _at("insert")
    sp = s.update(s.p, 0.001, _push(0.97 * c.contact_force), DT)
    assert not sp.selection.any()
    # follow=False holds the estimated axis and yaw.
    s = _at("insert", config=StrategyConfig(follow=False))
    before, R0 = s.p.copy(), s.R.copy()
    sp = s.update(before + [3e-4, -2e-4, 0.0], 0.001, np.zeros(6), DT, tip_yaw=YAW + 0.05)
    np.testing.assert_allclose(sp.p[:2], before[:2], atol=1e-15)
    np.testing.assert_allclose(sp.R, R0, atol=1e-15)


def test_the_press_task_presses_at_its_offset_point_with_the_force_setpoint():
    c = strategy_config("legacy", press_offset=0.02)
    s = InsertionStrategy(c, "press", force_setpoint=12.0)
    s.reset(HOLE, YAW, DEPTH, HOLE + [0.0, 0.0, 0.05])
    np.testing.assert_allclose(s.target_xy, HOLE[:2] + 0.02 * np.array([np.cos(YAW), np.sin(YAW)]), atol=1e-15)
    s.phase, s.p = "descend", np.r_[s.target_xy, HOLE[2] + 1e-3]
    tip = s.p.copy()
    sp = s.update(tip, -1e-3, _push(1.5 * c.contact_force), DT)
    assert sp.phase == "press" and sp.selection[2] == 1
    np.testing.assert_allclose(sp.wrench, -12.0 * np.eye(6)[2], atol=0)
    np.testing.assert_allclose(sp.p, tip, atol=1e-15)
    np.testing.assert_allclose(sp.v, 0.0, atol=0)


def test_the_press_force_defaults_to_ten_newtons_and_a_given_pitch_is_the_spirals():
    s = InsertionStrategy(StrategyConfig(), "press")
    s.reset(HOLE, YAW, DEPTH, HOLE + [0.0, 0.0, 0.05])
    s.phase, s.contact_z = "press", float(HOLE[2])
    assert s.update(s.p, 0.0, _push(10.0), DT).wrench[2] == pytest.approx(-10.0)
    assert InsertionStrategy(StrategyConfig(search_pitch=1e-3), clearance=2e-4, chamfer=5e-4).pitch == 1e-3


@pytest.mark.parametrize("kwargs, message", [
    ({"search_pitch": 0.0}, "strategy search_pitch must be > 0 m"), ({"search_pitch": -1e-3}, "strategy search_pitch must be > 0 m"),
    ({"approach_speed": 0.0}, "strategy approach_speed must be > 0, got 0.0"), ({"drop": -1e-3}, "strategy drop must be > 0, got -0.001"),
    ({"search_force": -1.0}, "strategy search_force must be >= 0, got -1.0"), ({"press_offset": -0.01}, "strategy press_offset must be >= 0, got -0.01"),
])
def test_strategy_fields_are_checked_at_their_bounds(kwargs, message):
    with pytest.raises(ValueError, match=message):
        StrategyConfig(**kwargs)


def test_bounds_are_inclusive_where_the_docs_say_and_errors_name_the_choices():
    StrategyConfig(search_pitch=1e-4, search_force=0.0, insert_force=0.0, depth_overshoot=0.0, press_offset=0.0, drop=1e-5)
    with pytest.raises(ValueError, match="unknown task 'screw'; choose one of: insert, press"):
        InsertionStrategy(task="screw")
    with pytest.raises(ValueError, match=r"valid: approach_height, approach_speed, descend_speed"):
        strategy_config("legacy", pitch=1.0)
