"""`robot-envs evaluate --env visual`: one episode's metrics against values computed by hand from its infos, the
per-group summary against hand-computed values, the table's columns and units, and a 2-seed grid through the CLI."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from robot_envs.tools.evaluation import visual


def _info(position, lost=0, depths=(0.5, 0.5), error=(0.0, 0.0), rms=5.0, success=False, all_lost=False):
    return {"camera_pose": np.array([*position, 0.0, 0.0, 0.0]), "features_lost": lost, "min_depth": depths[0], "max_depth": depths[1],
            "camera_pose_error": np.array(error), "feature_error_px": rms, "is_success": success, "all_features_lost": all_lost,
            "unstable": False, "start_draws": 3}


def test_metrics_of_hand_made_infos():
    # Reset at the origin, then 3, 4 and 12 m steps (a 3-4-5 triangle's legs, then straight up): the path is 19 m.
    infos = [_info((0, 0, 0)), _info((3, 0, 0), lost=1, depths=(0.2, 1.6)), _info((3, 4, 0)),
             _info((3, 4, 12), depths=(0.4, 1.5), error=(0.002, math.radians(3.0)), rms=0.5, success=True)]
    m = visual.episode_metrics(infos, control_dt=0.04)
    assert m["path_length"] == pytest.approx(19.0)
    assert (m["success"], m["outcome"], m["steps"], m["converge_steps"]) == (True, "converged", 3, 3.0)
    assert m["converge_time"] == pytest.approx(0.12)
    assert (m["feature_lost"], m["lost_steps"], m["all_lost"]) == (True, 1, False)
    assert (m["min_depth"], m["max_depth"]) == (0.2, 1.6)
    assert m["final_position_error"] == pytest.approx(2.0) and m["final_rotation_error"] == pytest.approx(3.0)
    assert m["final_feature_error"] == 0.5 and m["start_draws"] == 3
    # The reset's info is no step: a point missing there is not a lost feature; a failed episode has no convergence.
    failed = visual.episode_metrics([_info((0, 0, 0), lost=2), _info((0, 0, 1), all_lost=True, rms=math.inf)], 0.04)
    assert (failed["outcome"], failed["feature_lost"], failed["lost_steps"]) == ("all_lost", False, 0)
    assert math.isnan(failed["converge_steps"]) and math.isnan(failed["converge_time"]) and failed["final_feature_error"] == math.inf


def test_metrics_of_a_real_episode_against_its_infos_by_hand():
    """The 170° roll under ibvs with image features: it retreats along the optical axis and loses its points. The
    episode's metrics from run_episode against the same episode stepped here and summed by hand."""
    import gymnasium as gym

    import robot_envs  # noqa: F401

    r = visual.run_episode("ibvs", "panda", "free_roll170", 100, "image", 10.0, keep_traces=True)
    env = gym.make(visual.ENV_ID, mount="free", controller="ibvs", features="image", disable_env_checker=True)
    _, info = env.reset(seed=100, options={"initial_camera_pose": visual.rolled_start(170.0)})
    path, previous, lost, deepest, nearest, steps = 0.0, info["camera_pose"][:3], 0, info["max_depth"], info["min_depth"], 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(6))
        steps += 1
        p = info["camera_pose"][:3]
        path += math.sqrt(sum((a - b) ** 2 for a, b in zip(p, previous)))
        previous = p
        lost += info["features_lost"] > 0
        deepest, nearest = max(deepest, info["max_depth"]), min(nearest, info["min_depth"])
        if terminated or truncated:
            break
    env.close()
    assert r.mount == "free" and r.robot == "none" and r.difficulty == "medium"
    assert r.steps == steps and r.path_length == pytest.approx(path, rel=1e-9)
    assert r.lost_steps == lost and r.feature_lost == (lost > 0) and r.all_lost == info["all_features_lost"]
    assert r.max_depth == pytest.approx(deepest) and r.min_depth == pytest.approx(nearest)
    assert r.final_position_error == pytest.approx(1e3 * info["camera_pose_error"][0])
    assert r.final_rotation_error == pytest.approx(math.degrees(info["camera_pose_error"][1]))
    # The retreat itself (measured: to 1.89 m in 146 frames, where the discs fall under the detector's 3 pixels).
    assert r.outcome == "all_lost" and 1.5 < r.max_depth < 2.5 and not r.success and math.isnan(r.converge_steps)
    pixels = np.asarray(r.traces["pixels"])
    assert pixels.shape == (steps + 1, 4, 2) and r.traces["resolution"] == (128, 128)
    assert np.asarray(r.traces["position"])[:, 2].max() == pytest.approx(deepest, abs=0.01)  # the target's face is z_t = 0


def _episode(controller="ibvs", case="free_medium", seed=100, **kw) -> visual.VisualEpisode:
    base = dict(mount="free", difficulty="medium", features="image", success=True, outcome="converged", steps=80, converge_steps=80.0,
                converge_time=3.2, final_feature_error=0.9, final_position_error=5.0, final_rotation_error=1.0, path_length=0.2,
                feature_lost=False, lost_steps=0, all_lost=False, min_depth=0.35, max_depth=0.5, start_draws=1, unstable=False, seconds=1.0)
    base.update(kw)
    return visual.VisualEpisode(controller, "none", case, seed, **base)


def test_summary_of_a_group_against_hand_computed_values():
    group = [_episode(seed=100, converge_steps=60.0, converge_time=2.4, final_feature_error=0.5),
             _episode(seed=101, converge_steps=100.0, converge_time=4.0, final_feature_error=0.8, feature_lost=True, lost_steps=4),
             _episode(seed=102, converge_steps=80.0, converge_time=3.2, final_feature_error=0.9, max_depth=0.7),
             _episode(seed=103, success=False, outcome="all_lost", steps=146, converge_steps=math.nan, converge_time=math.nan,
                      final_feature_error=math.inf, feature_lost=True, lost_steps=9, all_lost=True, min_depth=0.2, max_depth=1.9,
                      final_position_error=1400.0)]
    (row,) = visual.summarize(group)
    z = 1.959963984540054
    p, n = 0.75, 4
    centre, half = (p + z * z / (2 * n)) / (1 + z * z / n), z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert (row["successes"], row["episodes"], row["success_rate"]) == (3, 4, 75.0)
    assert row["success_low"] == pytest.approx(100 * (centre - half)) and row["success_high"] == pytest.approx(100 * (centre + half))
    # Convergence over the successful episodes only: mean 80, t₀.₉₇₅(2)·s/√3 with s = 20.
    assert row["converge_steps"] == pytest.approx(80.0) and row["converge_steps_ci95"] == pytest.approx(4.302652729749464 * 20 / math.sqrt(3))
    assert row["converge_time"] == pytest.approx(3.2)
    assert row["median_final_feature_error"] == pytest.approx(0.85)  # median of 0.5, 0.8, 0.9, inf
    assert row["median_final_position_error"] == pytest.approx(5.0)
    assert (row["lost_episodes"], row["all_lost_episodes"]) == (2, 1)
    assert (row["min_min_depth"], row["max_max_depth"]) == (0.2, 1.9)
    assert row["path_length"] == pytest.approx(0.2) and row["max_depth"] == pytest.approx((0.5 + 0.5 + 0.7 + 1.9) / 4)


def test_grid_covers_mounts_difficulties_calibration_and_the_roll():
    config = visual.Config(seeds=(100, 101, 102))
    work = visual.jobs(config, visual.CONTROLLERS)
    cells = {group for group, _ in work}
    # Per arm mount 3 difficulties and the calibration case, 5 controllers; free's 4 cases with 4; the roll once with 4.
    assert len(cells) == 8 * 5 + 4 * 4 + 4 and len(work) == 3 * (8 * 5 + 4 * 4) + 4
    assert not any(c == "ibvs_joint" and case.startswith("free") for _, case, c in cells)
    assert {s for (_, case, _), (_, _, _, s, *_) in work if case == "free_roll170"} == {100}
    assert visual.CASES["eye_in_hand_calibration"]["env"] == {"mount": "eye_in_hand", "difficulty": "medium", "focal_error": 0.1,
                                                              "extrinsic_rotation_error": 2.0}
    assert visual.CASES["free_calibration"]["env"] == {"mount": "free", "difficulty": "medium", "focal_error": 0.1}
    kept = [(case, c, s) for (_, case, c), (_, _, _, s, _, _, keep, *_) in work if keep]
    assert sorted({case for case, _, _ in kept}) == ["eye_in_hand_medium", "free_roll170"] and {s for *_, s in kept} == {100}
    assert visual.Config().seeds == tuple(range(100, 200)) and visual.Config().features == "image"
    # The roll's start: the desired pose turned 170° about its own optical axis (same centre, z_c unchanged).
    from robot_envs.tasks.visual_task import DEFAULT_DESIRED
    from robot_envs.vision import pose_matrix

    start = pose_matrix(visual.rolled_start(170.0)[:3], visual.rolled_start(170.0)[3:])
    relative = np.linalg.inv(DEFAULT_DESIRED) @ start
    assert np.allclose(relative[:3, 3], 0) and np.allclose(relative[:3, 2], [0, 0, 1])
    assert math.degrees(math.atan2(relative[1, 0], relative[0, 0])) == pytest.approx(170.0)


def test_table_headers_carry_units_and_every_numeric_key_has_one():
    rows = visual.summarize([_episode(controller=c, seed=s) for c in ("ibvs", "pbvs") for s in (100, 101)]
                            + [_episode(controller="ibvs", case="free_roll170")])
    text = visual.format_table(rows)
    lines = text.splitlines()
    headers = [h.strip() for h in lines[0].strip("|").split("|")]
    assert headers == [c.header for c in visual.COLUMNS]
    for h in headers[3:]:
        assert re.search(r"\((%|px|m|mm, deg|s|frames|episodes)[^)]*\)", h), h
    assert lines[1].count("|") == lines[0].count("|") == lines[2].count("|") == len(headers) + 1
    assert "free_roll170 (start: the desired pose turned 170° about the optical axis)" in text
    assert "| max depth (m) |" in text and "| ibvs | yes |" in text
    numeric = [k for k, v in {**rows[0], **{k: v for k, v in vars(_episode()).items() if k != "traces"}}.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "seed"]
    from robot_envs.tools.evaluation.grid import unit_of

    assert [k for k in numeric if unit_of(k, visual.UNITS) is None] == []


@pytest.mark.bars
def test_two_seed_grid_through_the_cli(tmp_path, capsys):
    from robot_envs.tools.cli import main

    main(["evaluate", "--env", "visual", "--controllers", "ibvs,ibvs_mean,ibvs_joint", "--cases", "eye_in_hand_medium,free_roll170",
          "--seeds", "100-101", "--features", "exact", "--workers", "1", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "evaluate robot_envs/VisualServo-v0: 8 episodes on 1 worker(s), features exact" in out
    folder = tmp_path / "visual"
    for name in ("results.json", "results.csv", "episodes.csv", "results.md", "visual_image_paths.png", "visual_camera_paths.png"):
        assert (folder / name).stat().st_size > 0, name
    data = json.load(open(folder / "results.json"))
    rows = data["rows"]
    assert [(r["robot"], r["case"], r["controller"], r["episodes"]) for r in rows] == [
        ("none", "free_roll170", "ibvs", 1), ("none", "free_roll170", "ibvs_mean", 1),
        ("panda", "eye_in_hand_medium", "ibvs", 2), ("panda", "eye_in_hand_medium", "ibvs_mean", 2),
        ("panda", "eye_in_hand_medium", "ibvs_joint", 2)]
    assert data["config"]["features"] == "exact" and data["units"]["path_length"] == "m" and data["units"]["converge_time"] == "s"
    with open(folder / "episodes.csv", encoding="utf-8") as f:
        episodes = list(csv.DictReader(f))
    assert {"path_length (m)", "final_position_error (mm)", "final_rotation_error (deg)", "max_depth (m)", "converge_steps (camera frames)"} <= set(episodes[0])
    assert not any(k.startswith("trace") for k in episodes[0]) and {e["features"] for e in episodes} == {"exact"}
    for r in rows:
        mine = [e for e in episodes if (e["case"], e["controller"]) == (r["case"], r["controller"])]
        k = sum(e["success"] == "True" for e in mine)
        assert r["successes"] == k and r["max_max_depth"] == pytest.approx(max(float(e["max_depth (m)"]) for e in mine))
    roll = {r["controller"]: r for r in rows if r["case"] == "free_roll170"}
    # Exact features: ibvs retreats along the optical axis until the 10 s are up (measured: to 3.0 m, no point lost);
    # ibvs_mean turns in place and converges (measured: 130 frames).
    assert roll["ibvs"]["successes"] == 0 and 2.5 < roll["ibvs"]["max_max_depth"] < 3.5 and roll["ibvs"]["lost_episodes"] == 0
    assert roll["ibvs_mean"]["successes"] == 1 and roll["ibvs_mean"]["max_max_depth"] < 0.51
    assert (folder / "results.md").read_text(encoding="utf-8").startswith("| robot | case | controller | success (%)")


def test_bad_input_names_the_choices(tmp_path):
    from robot_envs.tools.cli import _seeds, main

    with pytest.raises(ValueError, match="ibvs_joint needs an arm"):
        visual.evaluate(visual.Config(controllers=("ibvs_joint",), cases=("free_medium",), workers=1), echo=lambda *_: None)
    with pytest.raises(ValueError, match="unknown features 'pixels'; choose one of: image, exact"):
        visual.evaluate(visual.Config(features="pixels", workers=1), echo=lambda *_: None)
    with pytest.raises(ValueError, match="do not apply to VisualServo"):
        visual.evaluate(visual.Config(omega_n=10.0, workers=1), echo=lambda *_: None)
    with pytest.raises(SystemExit):
        main(["evaluate", "--env", "joint", "--features", "exact", "--out", str(tmp_path)])
    assert _seeds("100-103,110") == (100, 101, 102, 103, 110)


def test_figures_draw_every_line_in_the_legend_with_units_on_the_axes():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import to_hex

    from robot_envs.tools import plot_style

    results = [visual.run_episode(c, "panda", "free_roll170", 100, "exact", 1.0, keep_traces=True) for c in ("ibvs", "ibvs_mean")]
    figures = visual.figures(results)
    assert sorted(figures) == ["visual_camera_paths.png", "visual_image_paths.png"]
    for name, fig in figures.items():
        (legend,) = fig.legends
        entries = {t.get_text() for t in legend.get_texts()}
        assert {"ibvs", "ibvs_mean", "start"} <= entries, name
        styles = {(plot_style.style(c).color, plot_style.style(c).linestyle) for c in ("ibvs", "ibvs_mean")}
        for ax in fig.axes:
            if not ax.get_visible():
                continue
            assert re.search(r"\((px|m)\)", ax.get_xlabel()) and re.search(r"\((px|m)\)", ax.get_ylabel()), (name, ax.get_xlabel())
            for line in ax.get_lines():
                if len(line.get_xdata()) == 0:
                    continue
                if line.get_label() in entries:
                    continue
                # Unlabelled: another point of a labelled controller (its colour and style), or an end marker in its colour.
                colour = to_hex(line.get_color())
                if line.get_linestyle() == "None":
                    assert line.get_marker() == "x" and colour in {c for c, _ in styles} and "end (in the line's colour)" in entries
                else:
                    assert (colour, line.get_linestyle()) in styles, (name, line.get_label())
