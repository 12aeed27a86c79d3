"""JointTracking's time figures with all seven controllers: split into panels of ≤ 4 curves (4 + 3, the same split in
every row), each with its own legend beside it, units on the axes, the caption inside the figure, every controller in
its one style; the check itself fails on the old layout (one figure legend, seven curves a panel)."""

from __future__ import annotations

import pytest

from tests._figures import layout_problems

CONTROLLERS = ("pid", "pi_cascade", "feedforward", "pd_gravity", "computed_torque", "robust", "adaptive")


@pytest.fixture(scope="module")
def results():
    from robot_envs.tools.evaluation.joint import run_episode

    return [run_episode("robot_envs/JointTracking-v0", c, "panda", case, 0, 0.5) for case in ("nominal", "payload")
            for c in CONTROLLERS]


@pytest.mark.bars
def test_the_time_figures_hold_at_most_four_curves_a_panel_each_with_its_legend(results):
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex

    from robot_envs.tools import plot_style
    from robot_envs.tools.evaluation import joint

    for name, fig in joint.figures(results).items():
        assert not layout_problems(fig), (name, layout_problems(fig))
        drawn = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                if line.get_label() in CONTROLLERS:
                    drawn.setdefault(line.get_label(), set()).add((to_hex(line.get_color()), line.get_linestyle()))
        assert set(drawn) == set(CONTROLLERS), name  # every controller drawn, in its one style everywhere
        assert all(styles == {tuple(plot_style.STYLES[c])} for c, styles in drawn.items()), name
        columns = 1 if name == "error_vs_time.png" else 2
        assert len(fig.axes) == 2 * columns * 2  # 2 cases × traces × (4 + 3)
        plt.close(fig)


@pytest.mark.bars
def test_the_check_finds_the_old_layout(results):
    """Seven curves in one panel under one figure legend, as error_vs_time.png was drawn: the check names both."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robot_envs.tools import plot_style

    fig, ax = plt.subplots(figsize=(9, 3))
    for r in [r for r in results if r.case == "nominal"]:
        plot_style.draw_seeds(ax, [(r.trace_t, r.trace_error)], r.controller, log=True)
    ax.set_ylabel("RMS over joints of q̄ − q (rad)")
    plot_style.finish(fig, "a caption " * 40, ncol=4)
    problems = layout_problems(fig)
    assert any("7 curves" in p for p in problems) and any("not in its panel's legend" in p for p in problems)
    assert any("past the figure's edge" in p for p in problems)
    plt.close(fig)
