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
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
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
        times, errors, torques, tv = [], [], [], 0.0
        start = time.perf_counter()
        while True:
            _, _, terminated, truncated, info = env.step(zero)
            times.append(info["time"])
            errors.append(info["tracking_error"])
            torques.append(info["torque"])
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
        trace_t=t.tolist(), trace_error=np.linalg.norm(err, axis=1).tolist(),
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
    head = f"{'robot':{w}s} {'case':10s} {'controller':16s} {'RMS err (rad)':>22s} {'max err':>10s} {'τ RMS':>8s} {'τ TV':>10s} {'settle s':>8s} {'ep s':>6s} {'unst':>4s}"
    lines = [head, "-" * len(head)]
    for r in rows:
        ci = r["rms_error_ci95"]
        rms = f"{r['rms_error']:.3e}" + (f" ±{ci:.1e}" if np.isfinite(ci) else "")
        lines.append(
            f"{r['robot']:{w}s} {r['case']:10s} {r['controller']:16s} {rms:>22s} {r['max_error']:10.3e} {r['torque_rms']:8.2f} "
            f"{r['torque_tv']:10.1f} {'-' if math.isnan(r['settle_time']) else format(r['settle_time'], '8.3f'):>8s} {r['seconds']:6.2f} {r['unstable']:4d}"
        )
    return "\n".join(lines)


def plot(results: list[EpisodeResult], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = sorted({(r.robot, r.case) for r in results}, key=lambda k: (k[0], list(CASES).index(k[1])))
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 3.2 * len(panels)), squeeze=False)
    first_seed = min(r.seed for r in results)
    for ax, (robot, case) in zip(axes[:, 0], panels):
        for r in sorted(results, key=lambda r: r.controller):
            if (r.robot, r.case, r.seed) == (robot, case, first_seed):
                ax.semilogy(r.trace_t, np.maximum(r.trace_error, 1e-9), label=r.controller, lw=1)
        ax.set_title(f"{robot} — {case} (seed {first_seed})")
        ax.set_ylabel("‖q̄ − q‖ (rad)")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_grid(config, jobs: list, episode, summarize_fn, table_fn, plot_fn, plot_name: str, echo=print) -> list[dict]:
    """Run episode(*job) for every job (on config.workers processes), print table_fn(summarize_fn(results)),
    write the outputs and, with config.plot, plot_fn(results, <out_dir>/plot_name). Returns the rows."""
    start = time.perf_counter()
    if config.workers > 1:
        with ProcessPoolExecutor(config.workers) as pool:
            results = list(pool.map(episode, *zip(*jobs)))
    else:
        results = [episode(*job) for job in jobs]
    rows = summarize_fn(results)
    echo(table_fn(rows))
    write_outputs(config, rows, results, start)
    if config.plot:
        plot_fn(results, os.path.join(config.out_dir, plot_name))
    echo(f"wrote {config.out_dir}/results.json, results.csv, episodes.csv" + (f", {plot_name}" if config.plot else "")
         + f" in {time.perf_counter() - start:.0f} s")
    return rows


def write_outputs(config, rows: list[dict], results: list, start: float) -> None:
    """results.json (config, rows, wall time; strict JSON: NaN — no value, e.g. settle time outside
    regulation — and ∞ — never settled — become null), results.csv (rows) and episodes.csv (one line per
    episode, traces left out) under config.out_dir."""
    os.makedirs(config.out_dir, exist_ok=True)
    with open(os.path.join(config.out_dir, "results.json"), "w") as f:
        clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()} for r in rows]
        json.dump({"config": asdict(config), "rows": clean, "wall_seconds": time.perf_counter() - start}, f, indent=1, allow_nan=False)
    with open(os.path.join(config.out_dir, "results.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    with open(os.path.join(config.out_dir, "episodes.csv"), "w", newline="") as f:
        fields = [k for k in asdict(results[0]) if not k.startswith("trace")]
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows({k: v for k, v in asdict(r).items() if k in fields} for r in results)


def evaluate(config: EvalConfig = EvalConfig(), echo=print) -> list[dict]:
    """Run the grid, print the table, write results.json, results.csv, episodes.csv and error_vs_time.png."""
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
    return run_grid(config, jobs, run_episode, summarize, format_table, plot, "error_vs_time.png", echo)
