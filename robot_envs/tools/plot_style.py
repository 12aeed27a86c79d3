"""How every plot of the project draws a controller: one fixed (colour, line style) per controller name or
variant label, the same in every panel and figure; seeds as a mean line and a min–max band; one figure
legend that covers every line drawn.

Unknown labels (a user's controller) get a deterministic style from a pool whose colours and line styles
the registry never uses, so they cannot be mistaken for a registered controller.
"""

from __future__ import annotations

import warnings
import zlib
from typing import NamedTuple

import numpy as np


class Style(NamedTuple):
    color: str
    linestyle: str


#: Joint-space controllers (JointTracking): the tab10 hues. pi_cascade is dashed: with the default gains its
#: trajectory can coincide with pid's, and a dashed line over a solid one shows both.
#: Cartesian controllers and their variants (CartesianTracking): hues of their own; a variant of a controller
#: keeps its colour and changes the line style; clik_weighted and clik_dls, which follow clik_pinv closely
#: away from singularities, are dashed and dotted.
#: Interaction controllers (PegInHole): the Dark2 hues, one per controller.
#: Visual controllers (VisualServo): the Set1 hues; ibvs_joint is dashed: with the current L it moves the camera
#: as ibvs does, and a dashed line over a solid one shows both.
STYLES: dict[str, Style] = {
    "pid": Style("#1f77b4", "-"),
    "pi_cascade": Style("#ff7f0e", "--"),
    "feedforward": Style("#2ca02c", "-"),
    "pd_gravity": Style("#d62728", "-"),
    "computed_torque": Style("#9467bd", "-"),
    "robust": Style("#8c564b", "-"),
    "adaptive": Style("#e377c2", "-"),
    "clik_pinv": Style("#08519c", "-"),
    "clik_pinv:ff_accel": Style("#08519c", "--"),
    "clik_weighted": Style("#bcbd22", "--"),
    "clik_dls": Style("#17becf", ":"),
    "clik_nullspace": Style("#238b45", "-"),
    "clik_nullspace:manipulability": Style("#238b45", "-"),
    "clik_nullspace:joint_limits": Style("#fd8d3c", "-"),
    "clik_nullspace:obstacle": Style("#cb181d", "-"),
    "clik_augmented": Style("#6a51a3", "-"),
    "osc_pd_gravity": Style("#f768a1", "-"),
    "osc_inverse_dynamics": Style("#7f7f7f", "-"),
    "impedance": Style("#1b9e77", "-"),
    "impedance_no_ft": Style("#e6ab02", "-"),
    "admittance": Style("#d95f02", "-"),
    "hybrid": Style("#7570b3", "-"),
    "force_explicit": Style("#e7298a", "-"),
    "force_implicit": Style("#66a61e", "-"),
    "position": Style("#a6761d", "-"),
    "ibvs": Style("#e41a1c", "-"),
    "ibvs_desired": Style("#377eb8", "-"),
    "ibvs_mean": Style("#4daf4a", "-"),
    "ibvs_joint": Style("#984ea3", "--"),
    "pbvs": Style("#ff7f00", "-"),
}
#: Reference lines (not controllers): black or grey, thin.
REFERENCE_STYLE = {"color": "k", "lw": 0.8}
FLOOR_STYLE = {"color": "0.45", "lw": 0.8, "linestyle": (0, (1, 2))}

_FALLBACK_COLORS = ("#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd", "#31a354", "#756bb1", "#636363", "#e6550d")
_FALLBACK_STYLES = ("-.", (0, (5, 1, 1, 1, 1, 1)))  # the registry uses "-", "--" and ":" only
_FALLBACK = [Style(c, s) for c in _FALLBACK_COLORS for s in _FALLBACK_STYLES]
assert not {c for c, _ in STYLES.values()} & set(_FALLBACK_COLORS)
assert len(set(STYLES.values())) == len(STYLES) - 1  # clik_nullspace and its default objective share one style


def style(label: str) -> Style:
    """The label's registered style, else a fixed one from the fallback pool (crc32 of the label)."""
    if label in STYLES:
        return STYLES[label]
    return _FALLBACK[zlib.crc32(label.encode()) % len(_FALLBACK)]


def draw_seeds(ax, traces: list[tuple[list, list]], label: str, log: bool = False, floor: float = 1e-9) -> bool:
    """One label's curve over seeds: the mean line and, with more than one seed, the min–max band, in the
    label's style. traces: (t, y) per seed; shorter ones (an episode ended early) are padded with NaN.
    On a log axis values below `floor` are drawn on it; returns whether any was."""
    longest = max(traces, key=lambda tr: len(tr[0]))[0]
    y = np.full((len(traces), len(longest)), np.nan)
    for i, (_, values) in enumerate(traces):
        y[i, :len(values)] = values
    clipped = bool(log and np.any(y[np.isfinite(y)] < floor))
    if log:
        y = np.where(np.isfinite(y), np.maximum(y, floor), y)
    color, linestyle = style(label)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns after an early end: NaN is meant
        ax.plot(longest, np.nanmean(y, axis=0), color=color, linestyle=linestyle, lw=1.1, label=label)
        if len(traces) > 1:
            ax.fill_between(longest, np.nanmin(y, axis=0), np.nanmax(y, axis=0), color=color, alpha=0.15, lw=0)
    if log:
        ax.set_yscale("log")
    return clipped


def seeds_caption(seeds) -> str:
    """How the figure shows its seeds, for the caption."""
    seeds = sorted(seeds)
    if len(seeds) == 1:
        return f"seed {seeds[0]}"
    return f"line = mean over seeds {', '.join(map(str, seeds))}, band = min–max over seeds"


def coinciding(fig, rtol: float = 0.01) -> dict[tuple[str, str], list[str]]:
    """Pairs of labels (in drawing order) whose lines agree to `rtol` (relative, at every sample) → the titles
    of the panels where they do: there the later line hides the earlier, which the caption must say."""
    found: dict[tuple[str, str], list[str]] = {}
    for ax in fig.axes:
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        for i, a in enumerate(lines):
            for b in lines[i + 1:]:
                ya, yb = np.asarray(a.get_ydata(), float), np.asarray(b.get_ydata(), float)
                if ya.shape == yb.shape and len(ya) > 2 and np.allclose(ya, yb, rtol=rtol, atol=0.0, equal_nan=True):
                    found.setdefault((a.get_label(), b.get_label()), []).append(ax.get_title())
    return found


def coincidence_notes(fig, width: int = 130) -> str:
    """Caption lines naming every pair of lines that hide one another, where, and how they are told apart."""
    import textwrap

    notes = []
    for (under, over), where in coinciding(fig).items():
        how = {"-": "", "--": "dashed ", ":": "dotted "}.get(style(over).linestyle, "")
        panels = ", ".join(dict.fromkeys(w.replace(" — ", "/") for w in where))  # a title once, if two columns share it
        notes.append(textwrap.fill(f"{under} and {over} agree within 1 % in {panels}: {over} drawn {how}over {under}", width))
    return "\n".join(notes)


def finish(fig, caption: str, ncol: int = 5) -> None:
    """One legend for the whole figure, built from every labelled line and patch of every panel (so it
    covers all that is drawn), with `caption` above it; panels laid out below."""
    handles: dict[str, object] = {}
    for ax in fig.axes:
        for artist in list(ax.get_lines()) + list(ax.patches) + list(ax.collections):
            label = artist.get_label()
            if not label.startswith("_"):
                handles.setdefault(label, artist)
    order = list(STYLES)
    labels = sorted(handles, key=lambda k: (order.index(k) if k in order else len(order), k))
    width, height = fig.get_size_inches()
    ncol = min(ncol, max(1, int(width / 2.4)))
    caption_lines = caption.count("\n") + 1
    legend_top = 0.12 + 0.17 * caption_lines  # inches below the figure's top edge
    fig.text(0.5, 1 - 0.08 / height, caption, ha="center", va="top", fontsize=8.5)
    fig.legend([handles[k] for k in labels], labels, loc="upper center", ncol=ncol, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 1 - legend_top / height))
    header = legend_top + 0.2 * -(-len(labels) // ncol) + 0.15
    fig.tight_layout(rect=(0, 0, 1, 1 - header / height))


#: At most this many curves share a panel (issue 23: seven overlapping controllers could not be told apart).
MAX_CURVES = 4


def groups(labels, size: int = MAX_CURVES) -> list[list[str]]:
    """The labels (in STYLES' order) split into as few panels' worth as hold ≤ `size` each, as even as can be:
    seven joint controllers give 4 + 3."""
    order = list(STYLES)
    labels = sorted(dict.fromkeys(labels), key=lambda k: (order.index(k) if k in order else len(order), k))
    if not labels:
        return []
    n = -(-len(labels) // size)
    cut = [round(i * len(labels) / n) for i in range(n + 1)]
    return [labels[cut[i]:cut[i + 1]] for i in range(n)]


def panel_legend(ax, fontsize: float = 7.5) -> None:
    """The panel's own legend, every labelled line and band of it, outside the axes on the right (it covers no curve)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=fontsize, frameon=False,
                  borderaxespad=0.0)


def wrap_caption(caption: str, width_inches: float, fontsize: float = 8.5) -> str:
    """The caption with each line wrapped to the figure's width (a character of DejaVu Sans at `fontsize` pt is
    ~0.55 × fontsize points wide on average; 90 % of the width used)."""
    import textwrap

    chars = max(20, int(0.9 * width_inches * 72 / (0.55 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) if line else line for line in caption.split("\n"))


def finish_panels(fig, caption: str, fontsize: float = 8.5) -> None:
    """A caption wrapped to the figure's width at its top, each panel's legend beside it (panel_legend), and the
    panels laid out below the caption."""
    width, height = fig.get_size_inches()
    caption = wrap_caption(caption, width, fontsize)
    fig.text(0.5, 1 - 0.08 / height, caption, ha="center", va="top", fontsize=fontsize)
    for ax in fig.axes:
        if ax.get_visible():
            panel_legend(ax)
    header = 0.2 + fontsize / 72 * 1.25 * (caption.count("\n") + 1)
    fig.tight_layout(rect=(0, 0, 1, 1 - header / height))
