"""What a user sees of a run: progress on stderr, figures whose every line is in the legend with one style per
controller everywhere, units on every column, and no PyBullet banner."""

from __future__ import annotations

import importlib.util
import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _run(code: str, **env) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k != "ROBOT_ENVS_PROGRESS"}
    environ.update(env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900, env=environ, cwd=ROOT)


# --- progress -----------------------------------------------------------------------------------------------

@pytest.mark.bars
def test_evaluate_off_a_terminal_prints_one_progress_line_per_group_before_the_table(tmp_path):
    code = ("import sys; from robot_envs.tools.cli import main; "
            "main(['evaluate', '--env', 'joint', '--controllers', 'pd_gravity,computed_torque', '--robots', 'panda', "
            f"'--cases', 'nominal,regulation', '--seeds', '100,101', '--episode-seconds', '0.3', '--workers', '2', '--no-plot', '--out', {str(tmp_path)!r}])")
    environ = {k: v for k, v in os.environ.items() if k != "ROBOT_ENVS_PROGRESS"}
    # stderr merged into stdout, as in `robot-envs evaluate > log 2>&1`: the order is the order a user reads.
    out = subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         timeout=900, env=environ, cwd=ROOT)
    assert out.returncode == 0, out.stdout
    lines = out.stdout.splitlines()
    progress = [i for i, line in enumerate(lines) if line.startswith("evaluate [")]
    table = next(i for i, line in enumerate(lines) if "RMS err (rad)" in line)
    header = next(i for i, line in enumerate(lines) if line.startswith("evaluate: 8 episodes"))
    assert len(progress) == 4, lines  # one per (robot, case, controller) group of 2 seeds
    assert header < min(progress) and max(progress) < table
    groups = {re.search(r"\] (.*): done$", lines[i]).group(1) for i in progress}
    assert groups == {f"panda {case} {c}" for case in ("nominal", "regulation") for c in ("pd_gravity", "computed_torque")}
    counts = sorted(int(re.search(r"\[(\d+)/8 episodes", lines[i]).group(1)) for i in progress)
    # Episodes finish out of group order on 2 workers: when the k-th group completes, at least 2k episodes have.
    assert counts[-1] == 8 and all(c >= 2 * (k + 1) for k, c in enumerate(counts))
    assert all("elapsed, ETA" in lines[i] for i in progress)
    assert "pybullet build time" not in out.stdout  # not in the parent, not in the two workers


def test_progress_bar_on_a_terminal_and_the_forced_modes(monkeypatch):
    from robot_envs.tools.progress import Progress, resolve_mode

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.delenv("ROBOT_ENVS_PROGRESS", raising=False)
    assert resolve_mode(None, Terminal()) == "bar" and resolve_mode(None, io.StringIO()) == "lines"
    monkeypatch.setenv("ROBOT_ENVS_PROGRESS", "bar")
    assert resolve_mode(None, io.StringIO()) == "bar"
    monkeypatch.setenv("ROBOT_ENVS_PROGRESS", "fancy")
    with pytest.raises(ValueError, match="bar, lines, off"):
        resolve_mode(None, io.StringIO())
    monkeypatch.delenv("ROBOT_ENVS_PROGRESS")

    tty = Terminal()
    with Progress(4, "train", unit="steps", stream=tty) as p:
        for k in range(4):
            p.advance(1, f"step {k}")
    text = tty.getvalue()
    assert "\r" in text and "4/4" in text and "100%" in text and "step 3" in text
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", text)  # elapsed<remaining: the ETA

    log = io.StringIO()
    with Progress(4, "train", unit="steps", stream=log) as p:
        p.advance(1)
        p.advance(1, "half")
        p.advance(2, "all")
    rows = log.getvalue().splitlines()
    assert len(rows) == 2 and rows[0].startswith("train [2/4 steps, ") and rows[0].endswith("] half") and "ETA" in rows[0]
    assert rows[1].startswith("train [4/4 steps, ")

    off = io.StringIO()
    with Progress(2, "x", mode="off", stream=off) as p:
        p.advance(2, "done")
    assert off.getvalue() == ""


def test_bench_reports_its_repeats(tmp_path, monkeypatch, capsys):
    from robot_envs.tools.benchmark import BenchConfig, bench

    monkeypatch.setenv("ROBOT_ENVS_PROGRESS", "lines")
    bench(BenchConfig(steps=10, repeats=3, peer=False, out_dir=str(tmp_path)), echo=lambda *_: None)
    err = capsys.readouterr().err.splitlines()
    repeats = [line for line in err if line.startswith("bench [")]
    assert [line.split(",")[0] for line in repeats] == [f"bench [{k}/3 repeats" for k in (1, 2, 3)]
    assert all("env / floor" in line for line in repeats)


# --- figures ------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def joint_results():
    from robot_envs.tools.evaluation.joint import run_episode

    return [run_episode("robot_envs/JointTracking-v0", c, "panda", case, seed, 1.0)
            for case in ("nominal", "payload", "regulation") for c in ("pid", "pi_cascade", "computed_torque") for seed in (0, 1)]


@pytest.fixture(scope="module")
def cartesian_results():
    from robot_envs.tools.evaluation.cartesian import run_episode, runs_in

    return [run_episode(label, "panda", case, seed) for case in ("obstacle", "noisy")
            for label in ("clik_pinv", "clik_nullspace:obstacle", "clik_pinv:ff_accel") if runs_in(label, case) for seed in (0,)]


def _legend_texts(fig) -> set[str]:

    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return {t.get_text() for legend in legends for t in legend.get_texts()}


@pytest.mark.bars
def test_every_line_drawn_is_in_the_legend_and_every_controller_keeps_its_style(joint_results, cartesian_results):
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex

    from robot_envs.tools import plot_style
    from robot_envs.tools.evaluation import cartesian as cart
    from robot_envs.tools.evaluation import joint

    figures = {**joint.figures(joint_results), **cart.figures(cartesian_results)}
    assert set(figures) == {"error_vs_time.png", "torque_vs_time.png", "cartesian.png"}
    seen: dict[str, tuple] = {}
    drawn: dict[str, set] = {}
    for name, fig in figures.items():
        legend = _legend_texts(fig)
        styles_here = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label()
                assert not label.startswith("_"), f"{name}: an unlabelled line in {ax.get_title()}"
                assert label in legend, f"{name}: {label} drawn in {ax.get_title()} but not in the legend"
                if label in plot_style.STYLES:
                    got = (to_hex(line.get_color()), line.get_linestyle())
                    want = plot_style.STYLES[label]
                    assert got == tuple(want), (name, label)
                    assert seen.setdefault(label, got) == got, f"{label} changes style in {name}"
                    styles_here[label] = got
                    drawn.setdefault(name, set()).add((ax.get_title(), label))
        assert len(set(styles_here.values())) == len(styles_here), f"{name}: two controllers share a style"
        from tests._figures import layout_problems

        assert not layout_problems(fig), (name, layout_problems(fig))
        plt.close(fig)
    # Every label of every panel is drawn there: the obstacle objective and the ff_accel variant included.
    assert ("panda — obstacle", "clik_nullspace:obstacle") in drawn["cartesian.png"]
    assert ("panda — noisy", "clik_pinv:ff_accel") in drawn["cartesian.png"]
    assert ("panda — noisy", "clik_nullspace:obstacle") not in drawn["cartesian.png"]
    assert {label for _, label in drawn["error_vs_time.png"]} == {"pid", "pi_cascade", "computed_torque"}
    assert len(drawn["error_vs_time.png"]) == 9
    assert plot_style.STYLES["pid"].linestyle != plot_style.STYLES["pi_cascade"].linestyle


@pytest.mark.bars
def test_error_plot_draws_what_the_table_reports_over_every_seed(joint_results):
    import matplotlib.pyplot as plt

    from robot_envs.tools.evaluation import joint

    fig = joint.error_figure(joint_results)
    axes = {ax.get_title(): ax for ax in fig.axes}
    for r in joint_results:
        # The plotted trace is the per-sample RMS over joints: its RMS over the scoring window is the table's.
        t, e, tau = np.array(r.trace_t), np.array(r.trace_error), np.array(r.trace_torque)
        inside = t > joint.CASES[r.case]["window"] * t[-1]
        assert np.sqrt(np.mean(e[inside] ** 2)) == pytest.approx(r.rms_error, rel=1e-9)
        assert np.sqrt(np.mean(tau[inside] ** 2)) == pytest.approx(r.torque_rms, rel=1e-9)
        assert np.sum(np.array(r.trace_torque_tv)[inside]) == pytest.approx(r.torque_tv, rel=1e-9)
    nominal = axes["panda — nominal"]
    ct = [r for r in joint_results if (r.case, r.controller) == ("nominal", "computed_torque")]
    line = next(ln for ln in nominal.get_lines() if ln.get_label() == "computed_torque")
    np.testing.assert_allclose(line.get_ydata(), np.mean([np.maximum(r.trace_error, 1e-9) for r in ct], axis=0))
    assert len(nominal.collections) == 3  # one min–max band per controller (2 seeds)
    band = nominal.collections[[ln.get_label() for ln in nominal.get_lines()].index("computed_torque")]
    lo, hi = np.min([r.trace_error for r in ct], axis=0), np.max([r.trace_error for r in ct], axis=0)
    ys = band.get_paths()[0].vertices[:, 1]
    assert ys.min() == pytest.approx(lo.min(), rel=1e-9) and ys.max() == pytest.approx(hi.max(), rel=1e-9)
    assert "RMS over joints" in nominal.get_ylabel() and "(rad)" in nominal.get_ylabel()
    # Payload: the scoring window (last half of the 1 s episode) shaded and named.
    (span,) = [p for p in axes["panda — payload"].patches if "scoring window" in p.get_label()]
    xs = span.get_path().transformed(span.get_patch_transform()).vertices[:, 0]
    assert (xs.min(), xs.max()) == pytest.approx((0.5, 1.0), abs=1e-9)
    assert not [p for p in nominal.patches if "scoring window" in p.get_label()]
    # Regulation: computed_torque goes below the 1e-9 floor within 3 s; the floor is drawn and named there only.
    assert min(min(r.trace_error) for r in joint_results if r.case == "regulation" and r.controller == "computed_torque") < 1e-9
    assert any("floor" in ln.get_label() for ln in axes["panda — regulation"].get_lines())
    assert not any("floor" in ln.get_label() for ln in nominal.get_lines())
    plt.close(fig)


def test_lines_that_hide_each_other_are_named_in_the_caption():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robot_envs.tools import plot_style

    fig, (a, b) = plt.subplots(2, 1)
    t = np.linspace(0, 1, 50)
    for ax, shift in ((a, 0.0), (b, 0.5)):
        ax.set_title(f"panel {shift}")
        plot_style.draw_seeds(ax, [(t, 1 + t)], "pid")
        plot_style.draw_seeds(ax, [(t, 1 + t + shift * t)], "pi_cascade")
        plot_style.draw_seeds(ax, [(t, 3 + t)], "computed_torque")
    assert plot_style.coinciding(fig) == {("pid", "pi_cascade"): ["panel 0.0"]}
    assert plot_style.coincidence_notes(fig) == "pid and pi_cascade agree within 1 % in panel 0.0: pi_cascade drawn dashed over pid"
    plt.close(fig)


def test_unknown_labels_get_a_fixed_style_no_registered_controller_has():
    from robot_envs.tools.plot_style import STYLES, style

    registered = set(STYLES.values())
    for label in ("my_controller", "clik_pinv:other", "residual_sac", "x"):
        assert style(label) == style(label) and style(label) not in registered
        assert style(label).color not in {s.color for s in registered}


# --- units --------------------------------------------------------------------------------------------------

@pytest.mark.bars
def test_every_numeric_column_has_a_unit(joint_results, cartesian_results, tmp_path):
    from dataclasses import asdict

    from robot_envs.tools.evaluation import cartesian as cart
    from robot_envs.tools.evaluation import grid, joint

    for module, results in ((joint, joint_results), (cart, cartesian_results)):
        rows = module.summarize(results)
        episodes = [{k: v for k, v in asdict(r).items() if not k.startswith("trace")} for r in results]
        for record in (rows[0], episodes[0]):
            for key, value in record.items():
                if not isinstance(value, (bool, str)) and key != "seed":
                    assert grid.unit_of(key, module.UNITS), f"{module.__name__}: no unit for {key}"
        head = module.format_table(rows).splitlines()[0]
        for unit in ("(rad)", "(s)", "(N·m"):
            assert unit in head
        config = module.Config(out_dir=str(tmp_path / module.__name__))
        grid.write_outputs(config, rows, results, 0.0, module.UNITS)
        header = open(tmp_path / module.__name__ / "results.csv", encoding="utf-8").readline().strip().split(",")
        assert [h for h in header if "(" not in h] == ["robot", "case", "controller"] + (["path_reachable"] if module is cart else [])
        data = json.load(open(tmp_path / module.__name__ / "results.json"))
        assert set(data["units"]) == {h.split(" (")[0] for h in header if "(" in h}
        assert "rms_error" in data["rows"][0] or "rms_position" in data["rows"][0]  # keys stay bare
    assert "(m)" in cart.format_table(cart.summarize(cartesian_results)).splitlines()[0]


def test_wilson_interval_matches_newcombes_published_values():
    """Newcombe (1998), Statistics in Medicine 17:857, Table I, method 3 (Wilson score, no continuity
    correction), to his 4 decimals; and the interval stays inside [0, 1] where p̂ ± z√(p̂(1 − p̂)/n) cannot."""
    from robot_envs.tools.evaluation.grid import wilson_ci

    for (k, n), published in {(81, 263): (0.2553, 0.3662), (15, 148): (0.0624, 0.1605), (0, 20): (0.0, 0.1611),
                              (1, 29): (0.0061, 0.1718)}.items():
        assert wilson_ci(k, n) == pytest.approx(published, abs=5e-5), (k, n)
    low, high = wilson_ci(50, 50)
    # high is 1 in exact arithmetic (centre + half = 1 at k = n), clipped to ≤ 1: not compared bit for bit with 1.0
    assert high <= 1.0 and high == pytest.approx(1.0, rel=0, abs=1e-12) and low == pytest.approx(0.9287, abs=5e-5)  # 1 − 0.0713: the k = 0 interval mirrored
    with pytest.raises(ValueError, match="successes <= trials"):
        wilson_ci(51, 50)


def test_mean_ci_is_the_student_t_half_width():
    from robot_envs.tools.evaluation.grid import mean_ci

    # Three values 1, 2, 3: mean 2, s = 1, t₀.₉₇₅(2) = 4.30265273 (tables), half-width t·s/√3.
    assert mean_ci([1.0, 2.0, 3.0]) == pytest.approx((2.0, 4.30265273 / np.sqrt(3)), rel=1e-8)
    mean, ci = mean_ci([1.0, np.inf])
    assert mean == np.inf and np.isnan(ci)


def test_readme_tables_read_unit_columns_and_print_units():
    spec = importlib.util.spec_from_file_location("readme_tables", os.path.join(ROOT, "scripts", "readme_tables.py"))
    tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tables)
    for _, title in tables.CARTESIAN_COLUMNS:
        assert re.search(r"\(.+\)", title), title
    head = tables.results_table([]).splitlines()[0]
    assert all(re.search(r"\(.+\)", cell) for cell in head.strip("|").split("|")[3:])
    assert tables._key("min_manipulability (m³)") == "min_manipulability" and tables._key("robot") == "robot"


# --- PyBullet's banner --------------------------------------------------------------------------------------

def test_the_sim_layer_imports_pybullet_without_its_banner_and_restores_stderr():
    bare = _run("import pybullet")
    assert "pybullet build time" in bare.stderr  # the banner this test is about exists
    quiet = _run("import os, robot_envs.sim; os.write(2, b'after-import')")
    assert quiet.returncode == 0, quiet.stderr
    assert "pybullet build time" not in quiet.stderr and "after-import" in quiet.stderr


def test_pybullet_is_imported_only_by_the_sim_layer():
    hits = []
    for folder in ("robot_envs", "baselines", "agents", "scripts"):
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            for f in files:
                if f.endswith(".py"):
                    path = os.path.join(dirpath, f)
                    if re.search(r"^\s*(import pybullet\b|from pybullet\b)", open(path).read(), re.M):
                        hits.append(os.path.relpath(path, ROOT))
    assert hits == [os.path.join("robot_envs", "sim", "bullet.py")]
