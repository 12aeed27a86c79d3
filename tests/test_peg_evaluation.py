"""`robot-envs evaluate --env peg`: the grid end to end through the CLI on a tiny grid, the cases' wiring into the
env, the per-episode metrics and the per-group summary against hand-computed values, and the figures."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from robot_envs.tools.evaluation import peg


def _episode(controller="position", case="c0.5_noise_rigid", seed=0, **kw) -> peg.PegEpisode:
    """A hand-made episode record: the defaults of an uneventful failed insertion, overridden by kw."""
    base = dict(success=False, outcome="time_up", phase="search", insert_time=math.nan, max_force=5.0, max_impulse_force=5.0,
                mean_contact_force=2.0, contact_steps=3, force_limit_exceeded=False, max_penetration=1e-6, penetration_pct=0.2,
                steady_force=math.nan, steady_error=math.nan, settle_time=math.nan, press_start=math.nan, unstable=False, seconds=1.0)
    base.update(kw)
    return peg.PegEpisode(controller, "panda", case, seed, **base)


# --- the grid through the CLI ----------------------------------------------------------------------------

def test_module_imports_neither_matplotlib_nor_torch():
    code = "import sys, robot_envs.tools.evaluation.peg; assert not {'matplotlib', 'torch'} & set(sys.modules), sorted({'matplotlib', 'torch'} & set(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr


@pytest.mark.bars
def test_tiny_grid_runs_end_to_end_through_the_cli_and_writes_consistent_outputs(tmp_path, capsys):
    from robot_envs.tools.cli import main

    main(["evaluate", "--env", "peg", "--controllers", "impedance,position", "--cases", "c0.5_exact_rigid", "--seeds", "100,101",
          "--episode-seconds", "4", "--workers", "1", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "evaluate robot_envs/PegInHole-v0: 4 episodes" in out and "success (%) [95 % Wilson]" in out and "F peak (N)" in out
    folder = tmp_path / "peg"
    for name in ("results.json", "results.csv", "episodes.csv", "peg_traces.png", "peg_success.png"):
        assert (folder / name).stat().st_size > 0, name
    data = json.load(open(folder / "results.json"))
    rows = data["rows"]
    assert [(r["case"], r["controller"], r["episodes"]) for r in rows] == [("c0.5_exact_rigid", "impedance", 2), ("c0.5_exact_rigid", "position", 2)]
    assert data["config"]["episode_seconds"] == 4.0 and data["units"]["success_rate"] == "%" and data["units"]["max_force"] == "N"
    with open(folder / "episodes.csv", encoding="utf-8") as f:
        episodes = list(csv.DictReader(f))
    assert "max_force (N)" in episodes[0] and "max_penetration (m)" in episodes[0] and "insert_time (s)" in episodes[0]
    assert not any(k.startswith("trace") for k in episodes[0])
    for r in rows:
        mine = [e for e in episodes if e["controller"] == r["controller"]]
        assert sorted(int(e["seed"]) for e in mine) == [100, 101]
        k = sum(e["success"] == "True" for e in mine)
        assert r["successes"] == k and r["success_rate"] == pytest.approx(50.0 * k)
        assert r["max_force"] == pytest.approx(np.mean([float(e["max_force (N)"]) for e in mine]))
        for e in mine:
            # Every episode ends by success, the force limit or the 4 s: the recorded time and outcome agree.
            assert e["outcome"] in ("inserted", "force_limit", "unstable", "time_up")
            assert (e["outcome"] == "inserted") == (e["success"] == "True")
            assert float(e["penetration_pct (% of clearance)"]) == pytest.approx(100 * float(e["max_penetration (m)"]) / 5e-4)
            if e["success"] == "True":
                assert 0 < float(e["insert_time (s)"]) <= 4.0
            assert float(e["max_force (N)"]) >= 0.0


def test_all_leaves_peg_out_and_a_selection_runs_only_where_a_controller_runs():
    import importlib

    from robot_envs.core.env_table import ENVS
    from robot_envs.tools.cli import _select, evaluation_grids

    grids = evaluation_grids({env: importlib.import_module(spec.evaluation) for env, spec in ENVS.items()})
    assert "peg" in grids and not ENVS["peg"].in_all
    assert set(_select("all", grids, {})[0]) == {"joint", "cartesian"}
    with pytest.raises(ValueError, match="position runs only in .*rcc_bar_rigid"):
        _select("peg", grids, {"controllers": ("position",), "cases": ("press",)})


def test_a_peg_tuning_seed_warns_with_pegs_own_seed_sets(tmp_path, capsys):
    from robot_envs.tools.cli import main

    main(["evaluate", "--env", "peg", "--controllers", "position", "--cases", "c0.5_exact_rigid", "--seeds", "20",
          "--episode-seconds", "0.1", "--workers", "1", "--no-plot", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert "warning: seed(s) [20] are tuning seeds of PegInHole-v0 (0–49" in err and "evaluation seeds are 100–149" in err


# --- cases ------------------------------------------------------------------------------------------------

def test_case_list_and_who_runs_where():
    inserts = [f"c{c}_{n}_{m}" for c in ("0.5", "0.2", "0.1") for n in ("noise", "exact") for m in ("rigid", "rcc")]
    assert list(peg.CASES) == inserts + ["press", "rcc_bar_rigid", "rcc_bar_rcc"]
    assert peg.CASES["c0.2_exact_rcc"]["env"]["clearance"] == pytest.approx(2e-4)
    assert peg.CASES["c0.2_exact_rcc"]["env"]["hole_position_noise"] == 0.0 and peg.CASES["c0.2_exact_rcc"]["env"]["hole_yaw_noise"] == 0.0
    assert "hole_position_noise" not in peg.CASES["c0.1_noise_rigid"]["env"]  # the env's default σ: 1 mm, 1°
    assert all(peg.runs_in(c, k) for c in peg.CONTROLLERS for k in inserts)
    assert [c for c in peg.CONTROLLERS if peg.runs_in(c, "press")] == ["impedance", "hybrid", "force_explicit", "force_implicit"]
    assert [c for c in peg.CONTROLLERS if peg.runs_in(c, "rcc_bar_rcc")] == ["position"]
    assert peg.Config().seeds == tuple(range(100, 150))


def test_rcc_bar_case_sets_a_1_mm_estimate_error_from_the_seed_with_no_search_and_no_noise():
    import gymnasium as gym

    import robot_envs  # noqa: F401

    options = [peg.hole_error("rcc_bar_rcc", s)["hole_error"] for s in (100, 101)]
    for dx, dy, dyaw in options:
        assert math.hypot(dx, dy) == pytest.approx(1e-3, rel=1e-12) and dyaw == 0.0
    assert options[0] != options[1] and peg.hole_error("rcc_bar_rcc", 100) == peg.hole_error("rcc_bar_rigid", 100)
    assert peg.hole_error("c0.5_noise_rigid", 100) is None
    env = gym.make(peg.ENV_ID, controller="position", disable_env_checker=True, **peg.CASES["rcc_bar_rcc"]["env"])
    try:
        _, info = env.reset(seed=100, options=peg.hole_error("rcc_bar_rcc", 100))
        base = env.unwrapped
        np.testing.assert_allclose(info["hole_error"], options[0], atol=0)
        assert base.strategy_config.search == "none" and not base.strategy_config.follow
        assert base.compliance == "rcc" and base.clearance == pytest.approx(5e-4)
        np.testing.assert_allclose(base.hole_estimate[0][:2] - base.hole_true[0][:2], options[0][:2], atol=1e-15)
    finally:
        env.close()


# --- metrics and summary against hand-computed values ---------------------------------------------------------

def test_episode_metrics_of_an_insertion_written_out():
    t = [0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35]
    force = [0.0, 0.0, 3.0, 5.0, 0.0, 10.0, 0.0]
    info = {"unstable": False, "is_success": True, "force_limit_exceeded": False, "max_force": 12.0, "max_impulse_force": 30.0,
            "max_penetration": 5e-5}
    m = peg.episode_metrics(t, force, [0.0] * 7, ["descend"] * 3 + ["insert"] * 4, info, 2e-4, "insert")
    # In contact at three steps (3, 5 and 10 N): their mean, not the mean over all seven steps (2.57 N).
    assert m["mean_contact_force"] == pytest.approx(6.0) and m["contact_steps"] == 3
    assert m["insert_time"] == 0.35 and m["success"] and m["outcome"] == "inserted" and m["phase"] == "insert"
    assert m["max_force"] == 12.0 and m["max_impulse_force"] == 30.0
    assert m["penetration_pct"] == pytest.approx(25.0)  # 50 µm of a 0.2 mm clearance
    assert math.isnan(m["steady_force"]) and math.isnan(m["settle_time"])
    jammed = peg.episode_metrics(t, [0.0] * 7, [0.0] * 7, ["search"] * 7,
                                 dict(info, is_success=False, force_limit_exceeded=True), 2e-4, "insert")
    assert jammed["outcome"] == "force_limit" and not jammed["success"] and math.isnan(jammed["insert_time"])
    assert math.isnan(jammed["mean_contact_force"]) and jammed["contact_steps"] == 0


def test_episode_metrics_of_a_press_written_out():
    t = np.round(np.arange(1, 61) * 0.05, 10)  # 3 s at 20 Hz
    phases = ["approach" if x < 1.0 else "press" for x in t]  # the press phase begins at t = 1.0 s
    normal = np.where(t < 1.0, 0.0, np.where(t <= 1.5, 8.0, 10.2))  # outside ±0.5 N up to 1.5 s, then inside
    normal[t > 2.0] = np.tile([9.8, 10.4], 10)  # the last second: 20 samples, mean 10.1 N
    info = {"unstable": False, "is_success": True, "force_limit_exceeded": False, "max_force": 11.0, "max_impulse_force": 11.0,
            "max_penetration": 1e-6}
    m = peg.episode_metrics(t, np.full(60, 10.0), normal, phases, info, 5e-4, "press")
    assert m["steady_force"] == pytest.approx(10.1) and m["steady_error"] == pytest.approx(0.1)
    assert m["press_start"] == 1.0
    assert m["settle_time"] == pytest.approx(0.5)  # the last sample outside the band, 1.5 s, after the press began at 1.0 s
    assert m["outcome"] == "time_up" and math.isnan(m["insert_time"])
    never = peg.episode_metrics(t, np.zeros(60), np.zeros(60), ["descend"] * 60, info, 5e-4, "press")
    assert never["settle_time"] == math.inf and never["steady_error"] == pytest.approx(-peg.FORCE_SETPOINT)


def test_summary_wilson_interval_and_metrics_from_hand_made_episodes():
    # 1 success in 29: Newcombe (1998), Table I, Wilson score: 0.0061–0.1718.
    sparse = [_episode("position", seed=s, success=s == 0, insert_time=2.0 if s == 0 else math.nan) for s in range(29)]
    # Four episodes: three succeed (2, 3, 4 s), one hits the force limit; contact in three of them.
    dense = [_episode("impedance", seed=0, success=True, outcome="inserted", insert_time=2.0, max_force=10.0, mean_contact_force=4.0,
                      max_penetration=1e-5, penetration_pct=2.0),
             _episode("impedance", seed=1, success=True, outcome="inserted", insert_time=3.0, max_force=20.0, mean_contact_force=6.0,
                      max_penetration=3e-5, penetration_pct=6.0),
             _episode("impedance", seed=2, success=True, outcome="inserted", insert_time=4.0, max_force=30.0, mean_contact_force=math.nan,
                      contact_steps=0, max_penetration=2e-5, penetration_pct=4.0),
             _episode("impedance", seed=3, outcome="force_limit", force_limit_exceeded=True, max_force=60.0, mean_contact_force=20.0,
                      max_penetration=1e-5, penetration_pct=2.0)]
    rows = {r["controller"]: r for r in peg.summarize(sparse + dense)}
    assert list(rows) == ["impedance", "position"]  # CONTROLLERS' order
    s = rows["position"]
    assert (s["successes"], s["episodes"]) == (1, 29)
    assert (s["success_low"], s["success_high"]) == pytest.approx((0.61, 17.18), abs=5e-3)
    assert s["success_rate"] == pytest.approx(100 / 29)
    d = rows["impedance"]
    assert d["success_rate"] == 75.0 and d["force_limit_violations"] == 1 and d["violation_rate"] == 25.0
    # insert_time over the successful three: mean 3 s, s = 1 s, t₀.₉₇₅(2) = 4.30265273 (tables).
    assert d["insert_time"] == pytest.approx(3.0) and d["insert_time_ci95"] == pytest.approx(4.30265273 / math.sqrt(3), rel=1e-8)
    # mean contact force over the three episodes in contact: (4 + 6 + 20)/3.
    assert d["mean_contact_force"] == pytest.approx(10.0) and d["contact_episodes"] == 3
    assert d["max_force"] == pytest.approx(30.0) and d["worst_max_force"] == 60.0
    assert d["worst_max_penetration"] == 3e-5 and d["worst_penetration_pct"] == 6.0
    # Wilson at 3/4 written out: (p̂ + z²/2n ± z√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n).
    z, n, p = 1.959963984540054, 4, 0.75
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert d["success_low"] == pytest.approx(100 * (p + z * z / (2 * n) - half) / (1 + z * z / n), rel=1e-12)
    assert d["success_high"] == pytest.approx(100 * (p + z * z / (2 * n) + half) / (1 + z * z / n), rel=1e-12)
    table = peg.format_table(peg.summarize(sparse + dense))
    assert "75 [30, 95] 3/4" in table and "1 (25 %)" in table


def test_every_numeric_key_has_a_unit():
    from dataclasses import asdict

    from robot_envs.tools.evaluation import grid

    press = [_episode("hybrid", case="press", seed=s, steady_force=10.0 + s, steady_error=float(s), settle_time=0.5, press_start=1.0)
             for s in range(2)]
    results = press + [_episode(seed=s) for s in range(2)]
    for record in peg.summarize(results) + [{k: v for k, v in asdict(r).items() if not k.startswith("trace")} for r in results]:
        for key, value in record.items():
            if not isinstance(value, (bool, str)) and key != "seed":
                assert grid.unit_of(key, peg.UNITS), key
    row = next(r for r in peg.summarize(results) if r["case"] == "press")
    assert row["steady_force"] == 10.5 and row["worst_steady_error"] == 1.0 and row["worst_settle_time"] == 0.5


# --- figures ----------------------------------------------------------------------------------------------------

def test_figures_draw_every_controller_in_its_style_with_wilson_bars_and_a_legend_for_every_line():
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex

    from robot_envs.tools import plot_style
    from robot_envs.tools.evaluation import grid

    results = []
    for case in [c for c in peg.CASES if c.endswith("_noise_rigid") or c.endswith("_noise_rcc")]:
        for i, controller in enumerate(("impedance", "position")):
            for seed in range(5):
                t = [0.05 * (k + 1) for k in range(10)]
                results.append(_episode(controller, case, seed, success=seed <= i + 1, trace_t=t, trace_force=[float(seed)] * 10,
                                        trace_depth=[1e-3 * k * (i + 1) for k in range(10)], trace_normal_force=[0.0] * 10))
    pressed = [9.0 + 0.1 * k for k in range(10)]
    results += [_episode("hybrid", "press", seed, trace_t=[0.05 * (k + 1) for k in range(10)], trace_force=[1.0] * 10,
                         trace_depth=[0.0] * 10, trace_normal_force=[x + seed for x in pressed]) for seed in (3, 4)]
    figs = peg.figures(results)
    assert set(figs) == {"peg_traces.png", "peg_success.png"}
    for fig in figs.values():
        legend = {t.get_text() for lg in fig.legends for t in lg.get_texts()}
        for ax in fig.axes:
            for line in ax.get_lines():
                assert not line.get_label().startswith("_") and line.get_label() in legend, line.get_label()
                if line.get_label() in plot_style.STYLES:
                    assert (to_hex(line.get_color()), line.get_linestyle()) == tuple(plot_style.STYLES[line.get_label()])
    traces = figs["peg_traces.png"]
    force_ax, depth_ax = traces.axes[:2]
    # One seed (the smallest, 0) per controller: force 0 N; depth in mm.
    assert "seed 0" in traces.texts[0].get_text()
    depth = {ln.get_label(): ln.get_ydata() for ln in depth_ax.get_lines()}
    np.testing.assert_allclose(depth["position"], [2.0 * k for k in range(10)])
    np.testing.assert_allclose({ln.get_label(): ln.get_ydata() for ln in force_ax.get_lines()}["impedance"], 0.0)
    press_ax = traces.axes[2]
    assert "press" in press_ax.get_title() and "seed 3" in traces.texts[0].get_text()  # press: its own smallest seed
    np.testing.assert_allclose(next(ln for ln in press_ax.get_lines() if ln.get_label() == "hybrid").get_ydata(), [x + 3 for x in pressed])
    assert any(ln.get_label().startswith("force set-point 10 N") for ln in press_ax.get_lines())
    success = figs["peg_success.png"]
    (rigid, rcc) = success.axes
    assert "rigid" in rigid.get_title() and "rcc" in rcc.get_title()
    line = next(ln for ln in rigid.get_lines() if ln.get_label() == "impedance")
    np.testing.assert_allclose(line.get_ydata(), [40.0] * 3)  # 2 of 5 at every clearance
    low, high = grid.wilson_ci(2, 5)
    segments = next(c for c in rigid.collections if to_hex(c.get_colors()[0]) == plot_style.STYLES["impedance"].color).get_segments()
    for seg in segments:
        assert sorted(seg[:, 1]) == pytest.approx([100 * low, 100 * high])
    assert sorted(np.round(line.get_xdata(), 1)) == [0.1, 0.2, 0.5]
    for fig in figs.values():
        plt.close(fig)


# --- README tables ----------------------------------------------------------------------------------------------

def test_readme_tables_print_the_peg_tables_and_the_rcc_bar_from_the_outputs(tmp_path):
    import importlib.util
    import os

    from robot_envs.tools.evaluation import grid

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    spec = importlib.util.spec_from_file_location("readme_tables", os.path.join(root, "scripts", "readme_tables.py"))
    tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tables)
    # The rigid peg jams on seeds 0–17 and inserts on 18, 19; the RCC inserts on all but 0 and 5.
    results = ([_episode(case="rcc_bar_rigid", seed=s, success=s >= 18) for s in range(20)]
               + [_episode(case="rcc_bar_rcc", seed=s, success=s not in (0, 5)) for s in range(20)]
               + [_episode("hybrid", case="press", seed=s, steady_force=10.0, steady_error=0.0, settle_time=math.inf, press_start=1.0)
                  for s in range(2)])
    config = peg.Config(out_dir=str(tmp_path / "evaluate" / "peg"))
    grid.write_outputs(config, peg.summarize(results), results, 0.0, peg.UNITS)
    made = tables.peg_tables(str(tmp_path))
    assert set(made) == {"peg-bars", "peg-results", "peg-press"}
    bar = next(line for line in made["peg-bars"].splitlines() if line.startswith("| RCC bar"))
    assert "RCC 90 [70, 97] (18/20) vs rigid 10 [3, 30] (2/20)" in bar and "on 16 of the 18 seeds" in bar and bar.endswith("| yes |")
    assert "| rcc_bar_rigid | `position` | 10 [3, 30] | 2/20 |" in made["peg-results"]
    assert "| `hybrid` | 10 |" in made["peg-press"] and "| ∞ | ∞ |" in made["peg-press"]  # never settled: null in results.json
    # --write puts them between their markers in docs/peg_in_hole.md, each under its heading.
    page = os.path.join("docs", "peg_in_hole.md")
    pages = {p: open(os.path.join(root, p), encoding="utf-8").read() for p in (page, "README.md")}
    filled = tables.fill_tables(pages, made)[page]
    assert (filled.index("### Bars") < filled.index(made["peg-bars"]) < filled.index("### Insertion") < filled.index(made["peg-results"])
            < filled.index("### Press") < filled.index(made["peg-press"]))
    assert all(re.search(r"\(.+\)", cell) for cell in made["peg-results"].splitlines()[0].strip("|").split("|")[2:])
