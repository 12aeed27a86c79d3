"""`robot-envs tune`: a baseline's gains tuned with Optuna on an env's tuning seeds, with a budget in env steps.

The search is over the gains a control engineer tunes, in natural units: the closed-loop ω_n (rad/s, log-uniform from
a quarter to sixteen times the robot's spec, `OMEGA_N_RANGE`) and ζ (0.5–2) of every law built on a robot's spec, the constant gain λ
(1/s, log-uniform up to 0.9/dt) of the visual laws, and whatever a controller's `Gains` adds in a `SEARCH` class
attribute (name → ("log" | "float", low, high), or ("choice", values) for a switch such as a law's friction terms). The sampler is Optuna's TPE (seeded); a trial runs the baseline
with zero residual on the tuning seeds one at a time and reports its running objective after each, so Optuna's
median pruner stops a trial that is already worse than the median of the trials before it. The default gains are run first on
the same seeds (outside the study, with no override at all); gains.json holds the best trial's gains only where they
beat the default's objective, otherwise the default (an empty override), so tuning never ships worse gains.

Objective (higher is better): for an env judged by a success rate, the rate (%) minus 0.01 × the mean second metric
(insertion time s, frames to converge: a tie-break between equal rates); otherwise −log10 of the mean metric (a
tracking error), so a halving of the error is worth the same at any scale. An unstable episode scores the metric's
worst (no success, infinite error).

Budget: `budget_steps` env steps in all (the default: trials × seeds × episode length), the residual's budget when a
baseline is compared with a learner. The study is kept in an SQLite file in the output directory, so a stopped
study resumes where it was (`--resume`); the best gains go to `gains.json`, which `controller_kwargs=load_gains(path)`
in Python and `--gains` on the command line load.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

#: The file the best gains are written to in a study's directory.
GAINS_FILE = "gains.json"
STUDY_FILE = "study.db"
#: ω_n's search range as factors of the robot's spec (12 rad/s on both robots: 3–192 rad/s). It was (1/4, 4) until
#: every CartesianTracking tune and the payload case's ended at its ceiling (CartesianTracking-hard's `osc_pd_gravity`
#: at 46 of 48 rad/s, while the
#: same law at 150 rad/s has a fifth of the error there): a tuned baseline must not be held back by the search's edge.
#: Gains past the stability limit score an unstable episode (the objective's worst) and are pruned.
OMEGA_N_RANGE = (0.25, 16.0)


@dataclass
class TuneConfig:
    """env: an env key or id; controller: one of its controllers (default: its default); trials: how many (None:
    as many as budget_steps allows); budget_steps: env steps in all (None: trials × episodes); seeds: the tuning seeds
    of a trial (default: the first `episodes` of the env's tuning seeds); env_kwargs: the env's (a tier's) arguments;
    out: the study's directory (default runs/tune/<env>_<controller>); resume: continue the study there; sampler_seed."""

    env: str
    controller: str | None = None
    trials: int | None = 20
    budget_steps: int | None = None
    episodes: int = 5
    seeds: tuple[int, ...] | None = None
    env_kwargs: dict = field(default_factory=dict)
    out: str | None = None
    resume: bool = False
    sampler_seed: int = 0


def search_space(controller_cls, controller) -> dict[str, tuple]:
    """name → (kind, low, high), or ("choice", values), of the gains to tune for a controller class (an instance gives
    the robot's spec)."""
    fields = {f.name for f in dataclasses.fields(controller_cls.Gains)}
    space: dict[str, tuple[str, float, float]] = {}
    if {"omega_n", "zeta"} <= fields and hasattr(controller, "spec"):
        w = float(controller.spec.omega_n)
        space.update(omega_n=("log", w * OMEGA_N_RANGE[0], w * OMEGA_N_RANGE[1]), zeta=("float", 0.5, 2.0))
    if "gain" in fields and "adaptive" in fields:
        space["gain"] = ("log", 1.0, 0.9 / controller.dt)
    space.update(getattr(controller_cls.Gains, "SEARCH", {}))
    if not space:
        raise ValueError(f"{controller_cls.__name__} has no gains to tune: its Gains has neither omega_n/zeta nor gain, and declares no SEARCH")
    for name, entry in space.items():
        if entry[0] == "choice":
            if len(entry) != 2 or len(entry[1]) < 2:
                raise ValueError(f"search choice of {name!r}: {entry} (('choice', values) with at least two values)")
            continue
        kind, low, high = entry
        if kind not in ("log", "float") or not 0 <= low < high or (kind == "log" and low <= 0):
            raise ValueError(f"search range of {name!r}: {entry} (kind 'log' or 'float', 0 <= low < high, or 'choice')")
    return space


def suggest(trial, space: dict) -> dict:
    """A trial's gains from a search space (search_space's entries)."""
    return {name: trial.suggest_categorical(name, list(entry[1])) if entry[0] == "choice"
            else trial.suggest_float(name, entry[1], entry[2], log=entry[0] == "log") for name, entry in space.items()}


def objective_value(spec, episodes: list[dict]) -> float:
    """The objective of a set of episodes (module docstring): higher is better."""
    if spec.success:
        rate = 100.0 * np.mean([bool(e["success"]) for e in episodes])
        second = spec.second_metric
        values = [e[second.name] for e in episodes if second is not None and math.isfinite(e.get(second.name, math.nan))]
        return float(rate - 0.01 * (np.mean(values) if values else 0.0))
    errors = [e[spec.metric.name] for e in episodes]
    mean = float(np.mean(errors))
    return -math.log10(mean) if math.isfinite(mean) and mean > 0 else -math.inf


def run_episode(spec, controller: str, gains: dict, env_kwargs: dict, seed: int) -> tuple[dict, int]:
    """One zero-residual episode of the baseline with `gains`: its metrics (the evaluation module's agent_metrics) and
    its env steps."""
    import importlib

    import gymnasium as gym

    import robot_envs  # noqa: F401  (registers the envs)

    env = gym.make(spec.id, controller=controller, controller_kwargs=gains or None, disable_env_checker=True, **env_kwargs)
    try:
        env.reset(seed=seed)
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        infos = []
        while True:
            _, _, terminated, truncated, info = env.step(zero)
            infos.append(info)
            if terminated or truncated:
                break
        metrics = importlib.import_module(spec.evaluation).agent_metrics(infos, env)
    finally:
        env.close()
    if metrics.get("unstable"):
        metrics = {**metrics, "success": False} if spec.success else {**metrics, spec.metric.name: math.inf}
    return metrics, len(infos)


def read_gains(path: str) -> dict:
    """A gains.json of `robot-envs tune`, checked: its env, controller and gains."""
    try:
        with open(path) as f:
            data = json.load(f)
        data["env"], data["controller"], dict(data["gains"])
    except FileNotFoundError:
        raise FileNotFoundError(f"no gains file at {path} (robot-envs tune writes one: <out>/{GAINS_FILE})") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path} is not a gains file of robot-envs tune ({type(exc).__name__}: {exc})") from None
    return data


def load_gains(path: str, controller: str | None = None) -> dict:
    """The gains of a tune study's gains.json, for controller_kwargs; with `controller`, check it is the controller they
    were tuned for."""
    data = read_gains(path)
    if controller is not None and data["controller"] != controller:
        raise ValueError(f"{path} holds gains of {data['controller']!r} ({data['env']}), not of {controller!r}")
    return dict(data["gains"])


def tune(config: TuneConfig, echo=print) -> dict:
    """Run (or resume) the study; write gains.json; return its content."""
    try:
        import optuna
    except ImportError:
        raise ImportError("robot-envs tune needs Optuna: pip install 'robot_envs[tune]' (in a checkout: pip install -e '.[tune]')") from None

    from robot_envs.core.control import load_entry_point
    from robot_envs.core.env_table import env_spec
    from robot_envs.tools.progress import Progress

    spec = env_spec(config.env)
    controller = config.controller or spec.default_controller
    if controller not in spec.controllers:
        raise ValueError(f"unknown controller {controller!r} for {spec.name}; choose one of: {', '.join(spec.controllers)}")
    seeds = tuple(config.seeds) if config.seeds else spec.tuning_seeds[: config.episodes]
    leaked = sorted(set(seeds) & set(spec.evaluation_seeds))
    if leaked:
        raise ValueError(f"seeds {leaked} are evaluation seeds of {spec.name}: tune on tuning seeds only ({spec.tuning_seeds[0]}–{spec.tuning_seeds[-1]})")
    if config.trials is None and config.budget_steps is None:
        raise ValueError("give trials, budget_steps or both")
    cls = load_entry_point(spec.controllers[controller])
    probe = _probe(spec, controller, config.env_kwargs)
    space = search_space(cls, probe)
    out = config.out or os.path.join("runs", "tune", f"{spec.key}_{controller}")
    study_path = os.path.join(out, STUDY_FILE)
    if os.path.exists(study_path) and not config.resume:
        raise ValueError(f"{out} holds a study: resume it (--resume) or choose another --out")
    os.makedirs(out, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name=f"{spec.key}_{controller}", storage=f"sqlite:///{os.path.abspath(study_path)}",
                                load_if_exists=True, direction="maximize",
                                sampler=optuna.samplers.TPESampler(seed=config.sampler_seed),
                                pruner=optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=0))
    setup = {"env": spec.key, "controller": controller, "seeds": list(seeds), "env_kwargs": config.env_kwargs,
             "space": {k: json.loads(json.dumps(v)) for k, v in space.items()}}
    if "setup" not in study.user_attrs:
        episodes = [run_episode(spec, controller, {}, config.env_kwargs, seed) for seed in seeds]
        study.set_user_attr("setup", setup)
        study.set_user_attr("default", {"objective": objective_value(spec, [m for m, _ in episodes]), "env_steps": sum(n for _, n in episodes)})
    elif study.user_attrs["setup"] != json.loads(json.dumps(setup)):
        raise ValueError(f"the study in {out} was set up otherwise ({study.user_attrs['setup']}), not as {setup}: choose another --out")
    default = study.user_attrs["default"]
    used = default["env_steps"] + sum(t.user_attrs.get("env_steps", 0) for t in study.trials)

    def objective(trial):
        nonlocal used
        gains = suggest(trial, space)
        episodes, steps = [], 0
        for k, seed in enumerate(seeds):
            metrics, n = run_episode(spec, controller, gains, config.env_kwargs, seed)
            episodes.append(metrics)
            steps += n
            trial.set_user_attr("env_steps", steps)
            trial.report(objective_value(spec, episodes), k)
            if trial.should_prune():
                used += steps
                raise optuna.TrialPruned()
        used += steps
        return objective_value(spec, episodes)

    done = len([t for t in study.trials if t.state.is_finished()])
    total = config.trials if config.trials is not None else 10_000
    # The bar counts what ends the study: its trials, or (with no trial count) its env steps.
    by_steps = config.trials is None
    remaining = max(config.budget_steps - used, 0) if by_steps else max(total - done, 0)
    with Progress(remaining, f"tune {spec.key} {controller}", unit="env steps" if by_steps else "trials") as progress:
        while done < total and (config.budget_steps is None or used < config.budget_steps):
            before = used
            study.optimize(objective, n_trials=1, catch=())
            done += 1
            best = study.best_trial
            progress.advance(min(used, config.budget_steps) - min(before, config.budget_steps) if by_steps else 1,
                             f"trial {done}: best {best.value:.4g} ({_fmt(best.params)}), {used} env steps")
    best = study.best_trial
    better = best.value > default["objective"]
    result = {"env": spec.key, "env_id": spec.id, "controller": controller, "gains": best.params if better else {},
              "objective": max(best.value, default["objective"]), "default_objective": default["objective"],
              "best_trial": {"params": best.params, "objective": best.value}, "seeds": list(seeds), "env_kwargs": config.env_kwargs,
              "trials": done, "env_steps": used, "space": setup["space"]}
    with open(os.path.join(out, GAINS_FILE), "w") as f:
        json.dump(result, f, indent=1)
    verdict = f"tuned {best.value:.4g} ({_fmt(best.params)})" if better else f"no trial beat it (best {best.value:.4g}): the default kept"
    echo(f"tune {spec.name} {controller}: {done} trials, {used} env steps on tuning seeds {seeds[0]}–{seeds[-1]}; objective "
         f"default {default['objective']:.4g} → {verdict}; {os.path.join(out, GAINS_FILE)}")
    return result


def _probe(spec, controller: str, env_kwargs: dict):
    """The default controller as the env builds it (for its spec and dt)."""
    import gymnasium as gym

    import robot_envs  # noqa: F401

    env = gym.make(spec.id, controller=controller, disable_env_checker=True, **env_kwargs)
    try:
        return env.unwrapped.controller
    finally:
        env.close()


def _fmt(params: dict) -> str:
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())
