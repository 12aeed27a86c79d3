"""`robot-envs evaluate`: every baseline on every registered environment, nominal and under uncertainty.

Metrics per episode (from `info`, sampled at every env step inside the window):
  rms_error   √(mean over joints and samples of tracking_error²)  (rad)
  max_error   max |tracking_error|                                   (rad)
  torque_rms  √(mean of torque²)                                     (N·m)
  torque_tv   Σ torque_variation (total variation of τ over physics steps: chattering)  (N·m)
  settle_time time after which max |error| stays ≤ 1e-3 rad          (s; regulation case only; inf: never;
              null in results.json where it is not defined or never reached)
  seconds     wall-clock time of the episode                         (s)
Each (controller, robot, case) row reports the mean over seeds and a 95 % t-interval half-width.
Units: in the printed table's headers, in every CSV column name ("rms_error (rad)"), and in results.json's
"units" map (its keys stay bare: rms_error, rms_error_ci95, ...).
Figures: error_vs_time.png (RMS over joints of q̄ − q, the quantity whose RMS over the window the table
reports) and torque_vs_time.png (RMS over joints of τ, likewise for τ RMS; τ TV per env step, whose sum over
the window is τ TV); every seed as a mean line and
a min–max band, the scoring window shaded, one colour and line style per controller (robot_envs.plot_style).
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field

import numpy as np

from robot_envs.seeds import EVALUATION_SEEDS

#: Cases: env kwargs, reset options, and where the metric window starts, as a fraction of the episode
#: (the payload case measures the last half: after the adaptive controller's transient). Regulation
#: episodes last 3 s whatever --episode-seconds says (the bar: within 1e-3 rad in 3 s).
CASES = {
    "nominal": dict(env={}, options=None, window=0.0),
    "payload": dict(env={"payload_mass": 2.0}, options=None, window=0.5),
    "regulation": dict(env={"trajectory_kwargs": {"amplitude": 0.0}, "episode_seconds": 3.0}, options={"initial_error": 0.2}, window=0.0),
}
SETTLE_TOLERANCE = 1e-3
#: The unit of every numeric column of the rows and episodes (derived keys: <key>_ci95, max_<key>, worst_<key>,
#: <key>_max take their key's unit; booleans and names have none).
UNITS = {"episodes": "count", "unstable": "episodes", "rms_error": "rad", "max_error": "rad", "torque_rms": "N·m",
         "torque_tv": "N·m", "settle_time": "s", "seconds": "s"}


@dataclass
class EvalConfig:
    controllers: tuple[str, ...] = ()
    robots: tuple[str, ...] = ("panda", "kuka_iiwa", "panda_pybullet_data")  # the built-in robots; ur5 by --robots
    cases: tuple[str, ...] = ("nominal", "payload", "regulation")
    seeds: tuple[int, ...] = EVALUATION_SEEDS  # held out: no gain was chosen on them (robot_envs.seeds)
    episode_seconds: float = 10.0
    env_id: str = "robot_envs/JointTracking-v0"
    out_dir: str = "runs/evaluate"
    workers: int = 2
    plot: bool = True
    #: Overrides of the closed-loop spec for every controller (None: each robot's default).
    omega_n: float | None = None
    zeta: float | None = None


@dataclass
class EpisodeResult:
    controller: str
    robot: str
    case: str
    seed: int
    rms_error: float
    max_error: float
    torque_rms: float
    torque_tv: float
    settle_time: float
    seconds: float
    unstable: bool
    trace_t: list = field(default_factory=list, repr=False)
    trace_error: list = field(default_factory=list, repr=False)
    trace_torque: list = field(default_factory=list, repr=False)
    trace_torque_tv: list = field(default_factory=list, repr=False)  # per env step: its sum over the window is torque_tv


def run_episode(env_id: str, controller: str, robot: str, case: str, seed: int, episode_seconds: float,
                spec_overrides: dict | None = None) -> EpisodeResult:
    import gymnasium as gym

    import robot_envs  # noqa: F401  (registers the envs in a worker process)

    spec = CASES[case]
    kwargs = {"episode_seconds": episode_seconds, **spec["env"]}
    window = spec["window"] * kwargs["episode_seconds"]
    env = gym.make(env_id, robot=robot, controller=controller, controller_kwargs=spec_overrides or None,
                   disable_env_checker=True, **kwargs)
    try:
        env.reset(seed=seed, options=spec["options"])
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        times, errors, torques, variation, tv = [], [], [], [], 0.0
        start = time.perf_counter()
        while True:
            _, _, terminated, truncated, info = env.step(zero)
            times.append(info["time"])
            errors.append(info["tracking_error"])
            torques.append(info["torque"])
            variation.append(info["torque_variation"])
            if info["time"] > window:
                tv += info["torque_variation"]
            if terminated or truncated:
                break
        seconds = time.perf_counter() - start
    finally:
        env.close()
    t = np.array(times)
    err = np.array(errors)
    tau = np.array(torques)
    inside = t > window
    we, wt = err[inside], tau[inside]
    settle = _settle_time(t, err) if case == "regulation" else math.nan
    unstable = bool(info["unstable"])
    return EpisodeResult(
        controller, robot, case, seed,
        rms_error=float(np.sqrt(np.mean(we**2))) if not unstable else math.inf,
        max_error=float(np.abs(we).max()) if not unstable else math.inf,
        torque_rms=float(np.sqrt(np.mean(wt**2))),
        torque_tv=float(tv), settle_time=settle, seconds=seconds, unstable=unstable,
        # Per sample, the RMS over joints: its RMS over the window is the table's rms_error (torque_rms).
        trace_t=t.tolist(), trace_error=np.sqrt(np.mean(err**2, axis=1)).tolist(),
        trace_torque=np.sqrt(np.mean(tau**2, axis=1)).tolist(), trace_torque_tv=variation,
    )


def _settle_time(t: np.ndarray, err: np.ndarray) -> float:
    """The time of the last sample with max |error| > SETTLE_TOLERANCE (0 if none; ∞ if it is the last)."""
    outside = np.nonzero(~(np.abs(err).max(axis=1) <= SETTLE_TOLERANCE))[0]
    if len(outside) == 0:
        return 0.0
    return float(t[outside[-1]]) if outside[-1] + 1 < len(t) else math.inf


def _mean_ci(values) -> tuple[float, float]:
    from scipy import stats

    v = np.asarray(values, float)
    if np.all(np.isnan(v)):
        return math.nan, math.nan
    if len(v) < 2 or not np.all(np.isfinite(v)):
        return float(np.mean(v)), float("nan")
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))


def summarize(results: list[EpisodeResult]) -> list[dict]:
    rows = []
    keys = sorted({(r.robot, r.case, r.controller) for r in results}, key=lambda k: (k[0], list(CASES).index(k[1]), k[2]))
    for robot, case, controller in keys:
        group = [r for r in results if (r.robot, r.case, r.controller) == (robot, case, controller)]
        row = {"robot": robot, "case": case, "controller": controller, "episodes": len(group),
               "unstable": sum(r.unstable for r in group)}
        for metric in ("rms_error", "max_error", "torque_rms", "torque_tv", "settle_time", "seconds"):
            mean, ci = _mean_ci([getattr(r, metric) for r in group])
            row[metric], row[metric + "_ci95"] = mean, ci
        row["settle_time_max"] = max(r.settle_time for r in group)
        rows.append(row)
    return rows


def format_table(rows: list[dict]) -> str:
    w = max([5] + [len(r["robot"]) for r in rows])
    head = (f"{'robot':{w}s} {'case':10s} {'controller':16s} {'RMS err (rad) ±95 %':>22s} {'max err (rad)':>13s} {'τ RMS (N·m)':>11s} "
            f"{'τ TV (N·m)':>10s} {'settle (s)':>10s} {'wall (s)':>8s} {'unstable':>8s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        ci = r["rms_error_ci95"]
        rms = f"{r['rms_error']:.3e}" + (f" ±{ci:.1e}" if np.isfinite(ci) else "")
        settle = "-" if math.isnan(r["settle_time"]) else format(r["settle_time"], ".3f")
        lines.append(
            f"{r['robot']:{w}s} {r['case']:10s} {r['controller']:16s} {rms:>22s} {r['max_error']:13.3e} {r['torque_rms']:11.2f} "
            f"{r['torque_tv']:10.1f} {settle:>10s} {r['seconds']:8.2f} {str(r['unstable']) + '/' + str(r['episodes']):>8s}"
        )
    return "\n".join(lines)


def _time_figure(results: list[EpisodeResult], columns: list[tuple[str, str, bool]], what: str):
    """One row per (robot, case), one column per (trace, y label, log scale): every controller's trace over
    time (mean and min–max over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robot_envs import plot_style

    panels = sorted({(r.robot, r.case) for r in results}, key=lambda k: (k[0], list(CASES).index(k[1])))
    fig, axes = plt.subplots(len(panels), len(columns), figsize=(9 * len(columns), 3.0 * len(panels) + 1.6), squeeze=False)
    seeds = sorted({r.seed for r in results})
    floor = []
    for row, (robot, case) in enumerate(panels):
        group = [r for r in results if (r.robot, r.case) == (robot, case)]
        for ax, (trace, ylabel, log) in zip(axes[row], columns):
            for controller in sorted({r.controller for r in group}, key=_style_order):
                traces = [(r.trace_t, getattr(r, trace)) for r in group if r.controller == controller]
                if plot_style.draw_seeds(ax, traces, controller, log=log) and ax not in floor:
                    floor.append(ax)
            window = CASES[case]["window"]
            if window > 0:
                end = max(r.trace_t[-1] for r in group if r.trace_t)
                ax.axvspan(window * end, end, color="0.85", alpha=0.5, lw=0, zorder=0,
                           label=f"scoring window (last {(1 - window) * end:g} s)")
            ax.set_title(f"{robot} — {case}", fontsize=10)
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", alpha=0.3)
    for ax in floor:
        ax.axhline(1e-9, **plot_style.FLOOR_STYLE, label="plot floor 1e-9 (smaller values drawn on it)")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    caption = f"{what}: {plot_style.seeds_caption(seeds)}"
    notes = plot_style.coincidence_notes(fig, width=130 * len(columns))
    caption += ("\n" + notes) if notes else ""
    plot_style.finish(fig, caption, ncol=4 * len(columns))
    return fig


def _style_order(label: str):
    from robot_envs.plot_style import STYLES

    order = list(STYLES)
    return (order.index(label) if label in order else len(order), label)


def error_figure(results: list[EpisodeResult]):
    """error_vs_time.png: RMS over joints of the tracking error q̄ − q (rad), log scale."""
    return _time_figure(results, [("trace_error", "RMS over joints of q̄ − q (rad)", True)], "JointTracking tracking error")


def torque_figure(results: list[EpisodeResult]):
    """torque_vs_time.png: RMS over joints of the applied τ (N·m; its RMS over the window is the table's τ RMS)
    and τ's total variation per env step (N·m; its sum over the window is the table's τ TV: chattering)."""
    return _time_figure(results, [("trace_torque", "RMS over joints of τ (N·m)", False),
                                  ("trace_torque_tv", "τ TV per env step, Σ|Δτ| (N·m)", True)], "JointTracking applied torque")


def figures(results: list[EpisodeResult]) -> dict:
    """Every figure `evaluate` writes: file name → matplotlib Figure."""
    return {"error_vs_time.png": error_figure(results), "torque_vs_time.png": torque_figure(results)}


def run_grid(config, jobs: list, episode, summarize_fn, table_fn, figures_fn, units: dict, group_of, echo=print) -> list[dict]:
    """Run episode(*job) for every job (on config.workers processes) with a progress report on stderr (one line
    per finished group_of(job), e.g. (robot, case, controller), when it is not a terminal), print
    table_fn(summarize_fn(results)), write the outputs and, with config.plot, every figure of
    figures_fn(results) (file name → Figure) under config.out_dir. Returns the rows."""
    from collections import Counter

    from robot_envs.progress import Progress

    start = time.perf_counter()
    left = Counter(group_of(job) for job in jobs)
    results: list = [None] * len(jobs)
    with Progress(len(jobs), "evaluate", unit="episodes") as progress:
        def finished(i: int, result) -> None:
            results[i] = result
            key = group_of(jobs[i])
            left[key] -= 1
            progress.advance(1, f"{' '.join(map(str, key))}: done" if left[key] == 0 else None)

        if config.workers > 1:
            with ProcessPoolExecutor(config.workers) as pool:
                futures = {pool.submit(episode, *job): i for i, job in enumerate(jobs)}
                for future in as_completed(futures):
                    finished(futures[future], future.result())
        else:
            for i, job in enumerate(jobs):
                finished(i, episode(*job))
    rows = summarize_fn(results)
    echo(table_fn(rows))
    write_outputs(config, rows, results, start, units)
    names = []
    if config.plot:
        import matplotlib.pyplot as plt

        for name, fig in figures_fn(results).items():
            fig.savefig(os.path.join(config.out_dir, name), dpi=100)
            plt.close(fig)
            names.append(name)
    echo(f"wrote {config.out_dir}/" + ", ".join(["results.json", "results.csv", "episodes.csv"] + names)
         + f" in {time.perf_counter() - start:.0f} s")
    return rows


def unit_of(key: str, units: dict) -> str | None:
    """The unit of a row or episode key: its own, or that of the metric it is derived from (x_ci95, max_x,
    worst_x, x_max)."""
    for k in (key, key.removesuffix("_ci95"), key.removesuffix("_max"), key.removeprefix("max_"), key.removeprefix("worst_")):
        if k in units:
            return units[k]
    return None


def _column(key: str, value, units: dict) -> str:
    """A CSV column name: the key, with its unit in parentheses (booleans and names have none)."""
    unit = None if isinstance(value, (bool, str)) else unit_of(key, units)
    return f"{key} ({unit})" if unit else key


def write_outputs(config, rows: list[dict], results: list, start: float, units: dict) -> None:
    """results.json (config, rows, their units, wall time; strict JSON: NaN — no value, e.g. settle time outside
    regulation — and ∞ — never settled — become null), results.csv (rows) and episodes.csv (one line per
    episode, traces left out) under config.out_dir; CSV column names carry their units."""
    os.makedirs(config.out_dir, exist_ok=True)
    with open(os.path.join(config.out_dir, "results.json"), "w") as f:
        clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()} for r in rows]
        row_units = {k: unit_of(k, units) for k in rows[0] if _column(k, rows[0][k], units) != k}
        json.dump({"config": asdict(config), "units": row_units, "rows": clean, "wall_seconds": time.perf_counter() - start},
                  f, indent=1, allow_nan=False, ensure_ascii=False)
    episodes = [{k: v for k, v in asdict(r).items() if not k.startswith("trace") and k != "traces"} for r in results]
    for name, table in (("results.csv", rows), ("episodes.csv", episodes)):
        with open(os.path.join(config.out_dir, name), "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow([_column(k, v, units) for k, v in table[0].items()])
            writer.writerows(list(r.values()) for r in table)


def evaluate(config: EvalConfig = EvalConfig(), echo=print) -> list[dict]:
    """Run the grid, print the table, write results.json, results.csv, episodes.csv, error_vs_time.png and torque_vs_time.png."""
    from robot_envs.control import JOINT_CONTROLLERS

    from robot_envs.robots import robot_spec

    controllers = config.controllers or tuple(JOINT_CONTROLLERS)
    for robot in config.robots:
        robot_spec(robot)  # raises here, naming the valid robots, rather than inside a worker
    if config.workers < 1:
        raise ValueError(f"workers must be >= 1, got {config.workers}")
    if len(set(config.seeds)) != len(config.seeds):
        raise ValueError(f"seeds must be distinct (repeated seeds are not independent episodes), got {config.seeds}")
    if not config.episode_seconds > 0:
        raise ValueError(f"episode_seconds must be > 0, got {config.episode_seconds}")
    unknown = [c for c in controllers if c not in JOINT_CONTROLLERS]
    if unknown:
        raise ValueError(f"unknown controller(s) {unknown}; choose from: {', '.join(JOINT_CONTROLLERS)}")
    bad_cases = [c for c in config.cases if c not in CASES]
    if bad_cases:
        raise ValueError(f"unknown case(s) {bad_cases}; choose from: {', '.join(CASES)}")
    overrides = {k: v for k, v in (("omega_n", config.omega_n), ("zeta", config.zeta)) if v is not None}
    jobs = [(config.env_id, c, robot, case, seed, config.episode_seconds, overrides)
            for robot in config.robots for case in config.cases for c in controllers for seed in config.seeds]
    echo(f"evaluate: {len(jobs)} episodes ({len(controllers)} controllers × {len(config.robots)} robots × "
         f"{len(config.cases)} cases × {len(config.seeds)} seeds) on {config.workers} worker(s)")
    return run_grid(config, jobs, run_episode, summarize, format_table, figures, UNITS,
                    lambda job: (job[2], job[3], job[1]), echo)
