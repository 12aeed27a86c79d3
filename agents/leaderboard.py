"""`robot-envs leaderboard`: on one env (a hard tier), who wins — the baseline at its default gains, the baseline tuned
with a learner's budget, the residual on the tuned baseline, and RL from scratch tuned with a budget of its own.

Stages, in order, each resumable (the same command with the same --out continues where a stop left it):

    tune          `robot-envs tune`'s study of the baseline (Optuna TPE, on the env's tuning seeds, a budget of one
                  training run's env steps) → <out>/tune/gains.json
    baselines     the baseline with its default and with its tuned gains, zero residual, on the benchmark seeds (and,
                  for a tier, the same two on the env it is a tier of: its nominal error) → <out>/baselines.json
    residual_tune Optuna TPE over the residual's γ, learning rate, network width, the env's reward weights and the
                  residual's range (residual_scale), on the tuned baseline: `scratch_trials` runs of `scratch_timesteps`
                  each on training seeds 10, 11, …, each scored at its end on tuning seeds the baseline's study did
                  not choose on (learner_seeds; robot_envs.tools.tune's objective); its first trial is the packaged configuration (agents/configs:
                  those of its values inside the space) → <out>/residual_tune/{study.db, config.yaml, best.json}
    residual      `seeds` runs of the residual with residual_tune's configuration on the tuned baseline, training
                  seeds 0 … seeds − 1 → <out>/residual/s<k>/, each then run on the benchmark seeds (benchmark.json)
    scratch_tune  the same study for RL from scratch (no controller; its action range where the env has one), the
                  same budget → <out>/scratch_tune/
    scratch       `seeds` runs from scratch with the tuned configuration → <out>/scratch/s<k>/ (as residual)
    table         leaderboard.json and leaderboard.png in <out>; with `docs`, their copies in docs/results/leaderboard/
                  and docs/leaderboard_<env>.png, and docs/benchmark.md's generated section (agents.leaderboard_report)

Seeds: the benchmark seeds (robot_envs.core.seeds.BENCHMARK_SEEDS, ≥ 100) are run by nothing else — not by tuning,
not by a training run's periodic evaluation (the validation seeds), not by the other tables. A policy's figure over the
benchmark seeds is its success rate (Wilson's 95 % interval) or, for a tracking env, its median error (an episode
that diverges scores inf and is counted apart; the median's distribution-free 95 % interval); a learner's row is the
mean of its runs' figures with the t-interval over training seeds (agents.leaderboard_report).

Budgets: the tuned baseline's study spends `tune_budget` env steps (default: `timesteps`, one run's); each learner's
study the same `scratch_trials` × `scratch_timesteps` (default 8 trials of half a run: four runs' worth), starting
from the env's packaged configuration (agents/configs/<algo>.yaml, chosen on the default env by hand: docs/agents.md),
each study's first trial; every learner run of the table has `timesteps`. A directory `residual_packaged/`
(runs of the packaged configuration, kept from before the residual had a study) is reported as a row of its own.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass

import yaml

from robot_envs.core.env_table import ENVS, env_spec
from robot_envs.tasks.tiers import (
    BEST_BASELINES,  # the baseline tuned and put under the residual unless told otherwise
)
from robot_envs.tools import parallel

STAGES = ("tune", "baselines", "residual_tune", "residual", "scratch_tune", "scratch", "table")


#: Scratch's search: name → (kind, choices or (low, high)); the dotted name is where the value goes in a config entry.
SCRATCH_COMMON = {
    "algo_kwargs.gamma": ("choice", (0.9, 0.95, 0.98, 0.99)),
    "algo_kwargs.learning_rate": ("log", (1e-4, 1e-3)),
    "policy_kwargs.net_arch": ("choice", ("64x64", "256x256")),
}
#: The reward weights of each env (and, for the torque-driven envs, the action's range: without a controller a torque
#: of residual_scale × the effort limit may not even hold the arm against gravity).
SCRATCH_ENV = {
    "joint": {"env_kwargs.action_weight": ("log", (1e-5, 1e-1)), "env_kwargs.residual_scale": ("float", (0.2, 1.0))},
    "cartesian": {"env_kwargs.action_weight": ("log", (1e-5, 1e-1)), "env_kwargs.residual_scale": ("float", (0.1, 1.0))},
    "peg": {"env_kwargs.success_bonus": ("float", (10.0, 300.0)), "env_kwargs.force_weight": ("log", (0.1, 10.0))},
    "visual": {"env_kwargs.step_cost": ("float", (0.0, 2.0)), "env_kwargs.progress_weight": ("float", (0.0, 2.0))},
}
#: The residual's search beyond SCRATCH_COMMON, every env: the critic's warm-up (gradient steps with the actor held at
#: the baseline: Johannink et al., "Residual reinforcement learning for robot control", ICRA 2019) — JointTracking-hard's
#: packaged residual (no warm-up) drifted from 1.6 to 43 mrad in its first 10k steps, on a critic not yet learnt.
RESIDUAL_COMMON = {"residual.actor_warmup_steps": ("choice", (0, 1000, 2500, 5000))}
#: The residual's search beyond those: the env's reward weights and the residual's range, per base env (a range
#: that holds the packaged value: the study's first trial). The tracking envs' range reaches 1e-3 of the effort limit
#: (it was 0.01–0.3): on JointTracking-hard SAC's training noise (σ ≈ 0.09 at its entropy target) alone takes the tuned
#: adaptive law's 1.03 mrad (median, tuning seeds 0–9) to 154 mrad at residual_scale 0.2, 1.17 at 0.05, 1.04 at 0.01
#: (scripts/residual_exploration.py, docs/benchmark.md): the range's mass belongs where exploration does not wreck it.
RESIDUAL_ENV = {
    "joint": {"env_kwargs.action_weight": ("log", (1e-5, 1e-1)), "env_kwargs.residual_scale": ("log", (1e-3, 0.3))},
    "cartesian": {"env_kwargs.action_weight": ("log", (1e-5, 1e-1)), "env_kwargs.residual_scale": ("log", (1e-3, 0.3))},
    "peg": {"env_kwargs.success_bonus": ("float", (10.0, 300.0)), "env_kwargs.force_weight": ("log", (0.1, 10.0)),
            "env_kwargs.residual_scale": ("log", (0.05, 1.0)),
            # variable impedance: three more actions scale the stiffness (as in VICES, Martín-Martín et al., IROS 2019)
            "env_kwargs.action_gains": ("choice", (False, True))},
    "visual": {"env_kwargs.step_cost": ("float", (0.0, 2.0)), "env_kwargs.progress_weight": ("float", (0.0, 2.0)),
               "env_kwargs.residual_scale": ("float", (0.1, 1.0)),
               # "relative" scales the baseline's own twist (a gain per component); "absolute" adds a twist of its own,
               # which can carry the moving target's feed-forward that v_c = −λ L̂⁺ e lacks
               "env_kwargs.residual_mode": ("choice", ("relative", "absolute"))},
}
#: Tuning seeds per trial of a tracking env's baseline study (all ten the tracking envs have): with 5, JointTracking-hard's
#: study chose rates (adaptive with friction terms, γ 75, γ_f 217) that held on its 5 seeds and diverged on 19 of 100
#: benchmark seeds (a 19 % divergence passes 5 seeds unseen 35 % of the time, 10 seeds 12 %); the median pruner keeps
#: trials affordable.
TRACKING_TUNE_EPISODES = 10
#: Tuning seeds a learner study scores each trial on, for an env judged by success (a tracking env: all its ten): one
#: trial's rate on 10 episodes has a standard error of ~15 points, too coarse to choose among 8 trials.
SUCCESS_LEARNER_EPISODES = 20
#: A learner study's trials before TPE models the objective: the packaged configuration and three random draws.
LEARNER_STARTUP_TRIALS = 4
#: Training seeds of each learner study's trials: 10, 11, … (never those of the leaderboard's runs, 0 … seeds − 1).
SCRATCH_TUNE_SEED0 = 10
MAX_SCRATCH_TRIALS = 30  # training seed 39 is the last whose env seeds stay below the validation seeds (agents.envs)


@dataclass
class LeaderboardConfig:
    """env: an env key (a tier's, e.g. joint_hard); controller: the baseline (default BEST_BASELINES, else the row's
    default); seeds: training seeds per learner; timesteps: env steps per run; eval_episodes: how many benchmark seeds;
    tune_budget: the baseline study's env steps (None: timesteps); tune_episodes: tuning seeds per trial (None: 10 for
    an env judged by success, TRACKING_TUNE_EPISODES otherwise); scratch_trials, scratch_timesteps (None: half of timesteps), scratch_episodes:
    each learner study's (None: SUCCESS_LEARNER_EPISODES for an env judged by success, its tuning seeds otherwise; they
    are the tuning seeds after those the baseline's study chose on, where enough remain: learner_seeds); config: a
    YAML merged over the packaged entry for both learners (as train --config); env_kwargs:
    env arguments for every stage (over the tier's; e.g. shorter episodes for a quick look); out: default
    runs/leaderboard/<env>_<controller>_<algo>; stages: which of STAGES to run; docs: write the docs' copies."""

    env: str
    controller: str | None = None
    algo: str = "sac"
    seeds: int = 5
    timesteps: int = 100_000
    eval_episodes: int = 100
    tune_budget: int | None = None
    tune_episodes: int | None = None
    scratch_trials: int = 8
    scratch_timesteps: int | None = None
    scratch_episodes: int | None = None
    config: str | None = None
    env_kwargs: dict | None = None
    n_envs: int = 1
    workers: int = 1
    backend: str = "local"
    ray_address: str | None = None
    out: str | None = None
    stages: tuple[str, ...] = STAGES
    docs: bool = False


def check(config: LeaderboardConfig) -> tuple:
    """Bad input fails here, before any work: (spec, controller, out, benchmark seeds)."""
    spec = env_spec(config.env)
    controller = config.controller or BEST_BASELINES.get(spec.key, spec.default_controller)
    if controller not in spec.controllers:
        raise ValueError(f"unknown controller {controller!r} for --env {spec.key}; choose one of: {', '.join(spec.controllers)}")
    for name, low in (("seeds", 1), ("timesteps", 1), ("eval_episodes", 2), ("scratch_trials", 1), ("scratch_episodes", 1), ("workers", 1),
                      ("n_envs", 1)):
        value = getattr(config, name)
        if name == "scratch_episodes" and value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
    if config.seeds > SCRATCH_TUNE_SEED0:
        raise ValueError(f"seeds must be <= {SCRATCH_TUNE_SEED0} (training seeds {SCRATCH_TUNE_SEED0}… are scratch's tuning trials'), got {config.seeds}")
    if config.scratch_trials > MAX_SCRATCH_TRIALS:
        raise ValueError(f"scratch_trials must be <= {MAX_SCRATCH_TRIALS}, got {config.scratch_trials}")
    if config.tune_episodes is not None and not 1 <= config.tune_episodes <= len(spec.tuning_seeds):
        raise ValueError(f"tune_episodes {config.tune_episodes}: the env has {len(spec.tuning_seeds)} tuning seeds (1 … {len(spec.tuning_seeds)})")
    if config.scratch_episodes is not None and config.scratch_episodes > len(spec.tuning_seeds):
        raise ValueError(f"scratch_episodes {config.scratch_episodes}: the env has {len(spec.tuning_seeds)} tuning seeds (1 … {len(spec.tuning_seeds)})")
    if config.eval_episodes > len(spec.benchmark_seeds):
        raise ValueError(f"eval_episodes {config.eval_episodes}: the env has {len(spec.benchmark_seeds)} benchmark seeds")
    unknown = [s for s in config.stages if s not in STAGES]
    if unknown or not config.stages:
        raise ValueError(f"unknown stage(s) {', '.join(unknown) or '(none given)'}; choose from: {', '.join(STAGES)}")
    for table, what in ((SCRATCH_ENV, "scratch"), (RESIDUAL_ENV, "residual")):
        if spec.base_key not in table:
            raise ValueError(f"the leaderboard has no {what} search space for env {spec.base_key!r} (it has: {', '.join(table)})")
    parallel.check_backend(config.backend, config.ray_address)
    out = config.out or os.path.join("runs", "leaderboard", f"{spec.key}_{controller}_{config.algo}")
    if config.backend == "ray":
        out = os.path.abspath(out)
    return spec, controller, out, tuple(spec.benchmark_seeds[: config.eval_episodes])


def leaderboard(config: LeaderboardConfig, echo=print) -> dict | None:
    """Run the stages asked for (module docstring); the table's content when the table stage ran."""
    spec, controller, out, seeds = check(config)
    os.makedirs(out, exist_ok=True)
    _write_json(os.path.join(out, "setup.json"), {**dataclasses.asdict(config), "env": spec.key, "controller": controller}, keep=True)
    echo(f"leaderboard {spec.key}: baseline {controller}, {config.algo}, {config.seeds} seeds × {config.timesteps} steps, "
         f"{len(seeds)} benchmark seeds {seeds[0]}–{seeds[-1]}; stages {', '.join(config.stages)}; {out}")
    result = None
    for stage in STAGES:
        if stage not in config.stages:
            continue
        if stage == "tune":
            _tune(config, spec, controller, out, echo)
        elif stage == "baselines":
            _baselines(spec, controller, out, seeds, dict(config.env_kwargs or {}), echo)
        elif stage in ("residual", "scratch"):
            _learners(config, spec, controller, out, seeds, stage, echo)
        elif stage in ("residual_tune", "scratch_tune"):
            _learner_tune(config, spec, controller, out, stage.split("_")[0], echo)
        else:
            from agents.leaderboard_report import report

            result = report(out, docs=config.docs, echo=echo)
    return result


# ---- tune and baselines ------------------------------------------------------------------------------------------------

def tuned_gains(out: str) -> dict:
    """The tuned baseline's gains of a leaderboard directory (the tune stage must have run)."""
    from robot_envs.tools.tune import GAINS_FILE, load_gains

    path = os.path.join(out, "tune", GAINS_FILE)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path} is missing: run the tune stage first (--stages tune)")
    return load_gains(path)


def _tune(config, spec, controller, out, echo) -> None:
    from robot_envs.tools.tune import GAINS_FILE, STUDY_FILE, TuneConfig, tune

    where = os.path.join(out, "tune")
    if os.path.isfile(os.path.join(where, GAINS_FILE)):
        echo(f"leaderboard: tune: done ({os.path.join(where, GAINS_FILE)})")
        return
    episodes = config.tune_episodes or (10 if spec.success else TRACKING_TUNE_EPISODES)
    tune(TuneConfig(env=spec.key, controller=controller, trials=None, budget_steps=config.tune_budget or config.timesteps,
                    episodes=episodes, env_kwargs=dict(config.env_kwargs or {}), out=where, resume=os.path.exists(os.path.join(where, STUDY_FILE))), echo=echo)


def _baselines(spec, controller, out, seeds, env_kwargs, echo) -> None:
    """Zero-residual episodes of the default and the tuned gains on the benchmark seeds, kept per policy as they finish."""
    from agents.envs import make_env
    from agents.evaluation import run_episode, summarize
    from robot_envs.tools.progress import Progress

    path = os.path.join(out, "baselines.json")
    done = _read_json(path) or {}
    gains = tuned_gains(out)
    policies = {"default": (spec.key, {}), "tuned": (spec.key, gains)}
    if spec.tier != "default":  # the nominal error: the same gains on the env the tier is a tier of
        policies.update(nominal_default=(spec.base_key, {}), nominal_tuned=(spec.base_key, gains))
    todo = {k: v for k, v in policies.items() if done.get(k, {}).get("seeds") != list(seeds) or done[k].get("gains") != v[1]}
    with Progress(len(todo) * len(seeds), f"leaderboard {spec.key} baselines", unit="episode") as bar:
        for name, (key, g) in todo.items():
            env = make_env(ENVS[key].id, {**env_kwargs, "controller": controller, **({"controller_kwargs": g} if g else {})})
            try:
                episodes = []
                for s in seeds:
                    episodes.append(run_episode(env, None, s, key))
                    bar.advance(1, f"{name} seed {s}")
            finally:
                env.close()
            done[name] = {"env": key, "controller": controller, "gains": g, "seeds": list(seeds), "episodes": episodes,
                          "summary": summarize(episodes, key)}
            _write_json(path, done)
    echo(f"leaderboard: baselines: {path}")


# ---- learners ----------------------------------------------------------------------------------------------------------

def _train_and_benchmark(train_config, seeds: tuple[int, ...], lines: bool = False) -> dict:
    """Train (or continue, or only read) one run, then its agent on the benchmark seeds, kept in <run>/benchmark.json.
    `lines`: the run's periodic evaluations as lines on stderr (one run at a time, in this process)."""
    import sys

    from agents.agent import load, make_env
    from agents.evaluation import run_episode, summarize
    from agents.train import train_or_continue

    echo = (lambda line: print(line, file=sys.stderr, flush=True)) if lines else (lambda _: None)
    if lines:
        train_config = dataclasses.replace(train_config, progress="lines")
    run = train_or_continue(train_config, echo=echo)
    path = os.path.join(run, "benchmark.json")
    kept = _read_json(path)
    if kept is not None and kept.get("seeds") == list(seeds):
        return kept
    agent = load(run)
    env = make_env(agent)
    try:
        episodes = [run_episode(env, lambda o: agent.predict(o)[0], s, agent.env) for s in seeds]
    finally:
        env.close()
    result = {"run": run, "seeds": list(seeds), "episodes": episodes, "summary": summarize(episodes, agent.env)}
    _write_json(path, result)
    return result


def _learners(config, spec, controller, out, seeds, variant, echo) -> None:
    from agents.train import TrainConfig, resolve

    file = os.path.join(out, f"{variant}_tune", "config.yaml")
    if not os.path.isfile(file):
        raise FileNotFoundError(f"{file} is missing: run the {variant}_tune stage first (--stages {variant}_tune)")
    kwargs, name = _learner_env(config, out, variant, controller)
    jobs = []
    for seed in range(config.seeds):
        train = TrainConfig(env=spec.key, controller=name, algo=config.algo, timesteps=config.timesteps, seed=seed, n_envs=config.n_envs,
                            config=file, env_kwargs=kwargs or None, out=os.path.join(out, variant, f"s{seed}"), progress="off", room_check=False)
        resolve(train)
        jobs.append((train, seeds, config.workers == 1 and config.backend == "local"))
    echo(f"leaderboard: {variant}: {len(jobs)} runs of {config.timesteps} steps, {config.workers} at a time")
    from robot_envs.tools.progress import Progress

    with Progress(len(jobs), f"leaderboard {spec.key} {variant}", unit="run") as bar:
        for i, result in parallel.run_jobs(_train_and_benchmark, jobs, config.workers, config.backend, config.ray_address):
            if isinstance(result, parallel.JobLost):
                echo(f"leaderboard: warning: {variant} seed {i} lost: {result.reason} (the same command continues it)")
                continue
            bar.advance(1, f"{variant} seed {i}: {_headline(spec, result['summary'])}")


def _headline(spec, summary: dict) -> str:
    if spec.success:
        return f"success {summary['success_rate']:.0f} % ({summary['successes']}/{summary['episodes']})"
    return f"{spec.metric.name} {summary[spec.metric.name]:.4g} {spec.metric.unit}"


# ---- each learner's own tuning -----------------------------------------------------------------------------------------

def scratch_space(key: str) -> dict:
    """Scratch's search space for an env (its base key's reward weights)."""
    return {**SCRATCH_COMMON, **SCRATCH_ENV[env_spec(key).base_key]}


def residual_space(key: str) -> dict:
    """The residual's search space for an env (its base key's reward weights and residual range)."""
    return {**SCRATCH_COMMON, **RESIDUAL_COMMON, **RESIDUAL_ENV[env_spec(key).base_key]}


def _learner_env(config, out: str, variant: str, controller: str) -> tuple[dict, str]:
    """A learner's env kwargs (the residual's on the tuned gains) and its controller's name."""
    if variant == "scratch":
        return dict(config.env_kwargs or {}), "none"
    gains = tuned_gains(out)
    return {**(config.env_kwargs or {}), **({"controller_kwargs": gains} if gains else {})}, controller


def _suggest(trial, space: dict) -> dict:
    params = {}
    for name, (kind, values) in space.items():
        if kind == "choice":
            params[name] = trial.suggest_categorical(name, list(values))
        else:
            params[name] = trial.suggest_float(name, values[0], values[1], log=kind == "log")
    return params


def override(params: dict) -> dict:
    """The config entry's keys a trial's dotted parameters set ("algo_kwargs.gamma" → {"algo_kwargs": {"gamma": …}})."""
    entry: dict = {}
    for name, value in params.items():
        block, key = name.split(".", 1)
        if key == "net_arch":
            value = [int(w) for w in str(value).split("x")]
        entry.setdefault(block, {})[key] = value
    return entry


def packaged_params(config, spec, space: dict) -> dict:
    """The packaged configuration's values of a search space's parameters (an env kwarg it does not set: the tier's, else
    the env's default), those inside the space only: a learner study's first trial."""
    import inspect

    from agents.config import load_config
    from robot_envs.core.control import load_entry_point

    base = load_config(config.algo, spec.key, config.config)
    env_class = load_entry_point(spec.entry_point).env_class
    defaults = {k: p.default for k, p in inspect.signature(env_class).parameters.items()}
    params = {}
    for dotted, (kind, values) in space.items():
        block, key = dotted.split(".", 1)
        value = (base.get(block) or {}).get(key, spec.kwargs.get(key, defaults.get(key)) if block == "env_kwargs" else None)
        if key == "net_arch" and isinstance(value, list):
            value = "x".join(str(w) for w in value)
        if kind == "choice":
            if value in values:
                params[dotted] = value
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and values[0] <= value <= values[1]:
            params[dotted] = float(value)
    return params


def learner_config_file(config, spec, params: dict, path: str) -> str:
    """Write a whole --config entry for a learner: the packaged entry (with the user's config.config over it) and the
    trial's values over that; γ also goes to VecNormalize's return discount where the entry normalizes."""
    from agents.config import ENTRY_KEYS, _merge, load_config

    base = load_config(config.algo, spec.key, config.config)
    changes = override(params)
    if isinstance(base.get("normalize"), dict) and "gamma" in changes.get("algo_kwargs", {}):
        changes["normalize"] = {"gamma": changes["algo_kwargs"]["gamma"]}
    entry = _merge({k: base[k] for k in ENTRY_KEYS if k in base}, changes, f"leaderboard trial {params}")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        yaml.safe_dump({"version": "leaderboard-tuned", spec.key: entry}, f, sort_keys=False)
    return path


scratch_config_file = learner_config_file


def _learner_tune(config, spec, controller, out, variant, echo) -> None:
    """One learner's study (residual or scratch): `scratch_trials` runs of `scratch_timesteps`, each scored on tuning
    seeds; the best trial's configuration → <out>/<variant>_tune/config.yaml."""
    import optuna

    from agents.train import TrainConfig
    from robot_envs.tools.progress import Progress
    from robot_envs.tools.tune import objective_value

    stage = f"{variant}_tune"
    where = os.path.join(out, stage)
    final = os.path.join(where, "config.yaml")
    if os.path.isfile(final):
        echo(f"leaderboard: {stage}: done ({final})")
        return
    os.makedirs(where, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name=f"{spec.key}_{variant}", storage=f"sqlite:///{os.path.abspath(os.path.join(where, 'study.db'))}",
                                load_if_exists=True, direction="maximize",
                                # TPE's default 10 random start-up trials would be the whole of an 8-trial study
                                sampler=optuna.samplers.TPESampler(seed=0, n_startup_trials=LEARNER_STARTUP_TRIALS))
    space = residual_space(spec.key) if variant == "residual" else scratch_space(spec.key)
    State = optuna.trial.TrialState
    for stale in [t for t in study.trials if t.state == State.RUNNING]:
        study.tell(stale.number, state=State.FAIL)  # a stop mid-trial: its run continues under the same params
        study.enqueue_trial(stale.params, user_attrs=dict(stale.user_attrs))
    if not any(t.user_attrs.get("packaged") and t.state != State.FAIL for t in study.trials):
        # the first trial: the packaged configuration (its values inside the space), also after a crash inside it
        study.enqueue_trial(packaged_params(config, spec, space), user_attrs={"packaged": True})
    steps = config.scratch_timesteps or max(config.timesteps // 2, 1)
    episodes = learner_seeds(spec, config.scratch_episodes, (_read_json(os.path.join(out, "tune", "gains.json")) or {}).get("seeds", ()))
    env_kwargs, name = _learner_env(config, out, variant, controller)

    def objective(trial):
        params = _suggest(trial, space)
        tag = hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:8]
        seed = _trial_seed(where, tag)
        trial.set_user_attr("run", os.path.join(where, tag))
        file = learner_config_file(config, spec, params, os.path.join(where, tag, "override.yaml"))
        train = TrainConfig(env=spec.key, controller=name, algo=config.algo, timesteps=steps, seed=seed, n_envs=config.n_envs, config=file,
                            env_kwargs=env_kwargs or None, out=os.path.join(where, tag, "run"), progress="off", room_check=False)
        result = _train_and_benchmark(train, tuple(episodes), config.backend == "local")
        value = objective_value(spec, result["episodes"])
        trial.set_user_attr("headline", _headline(spec, result["summary"]))
        return value if math.isfinite(value) else -1e9

    done = len([t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE])
    with Progress(max(config.scratch_trials - done, 0), f"leaderboard {spec.key} {stage}", unit="trial") as bar:
        while done < config.scratch_trials:
            study.optimize(objective, n_trials=1, catch=())
            done += 1
            last = study.trials[-1]
            bar.advance(1, f"trial {done}: {last.user_attrs.get('headline')} (objective {last.value:.4g}); best {study.best_value:.4g}")
    best = study.best_trial
    learner_config_file(config, spec, best.params, final)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    packaged = [t for t in complete if t.user_attrs.get("packaged")]
    _write_json(os.path.join(where, "best.json"), {"params": best.params, "objective": best.value, "trials": done,
                                                   "timesteps_per_trial": steps, "seeds": list(episodes),
                                                   "packaged_objective": packaged[0].value if packaged else None,
                                                   "trials_table": [{"params": t.params, "objective": t.value, **t.user_attrs} for t in complete]})
    echo(f"leaderboard: {stage}: {done} trials of {steps} steps; best objective {best.value:.4g} ({best.params}); {final}")


def learner_seeds(spec, count: int | None, chosen_on=()) -> tuple[int, ...]:
    """The tuning seeds a learner study scores its trials on: `count` (None: SUCCESS_LEARNER_EPISODES for an env judged
    by success, else all its tuning seeds) of those the baseline's study did not choose its gains on (`chosen_on`) —
    on those the tuned baseline is fitted (VisualServo-hard's: 90 % on them, 43 % on the benchmark seeds), which leaves
    a residual little to show; the first tuning seeds where too few remain (the tracking envs' ten are all the
    baseline's)."""
    count = count if count is not None else (SUCCESS_LEARNER_EPISODES if spec.success else len(spec.tuning_seeds))
    chosen_on = set(chosen_on)
    rest = [s for s in spec.tuning_seeds if s not in chosen_on]
    return tuple(rest[:count]) if len(rest) >= count else tuple(spec.tuning_seeds[:count])


def _trial_seed(where: str, tag: str) -> int:
    """The training seed of a trial's parameters: the one given when they first ran (kept in <tag>/seed), else the next."""
    path = os.path.join(where, tag, "seed")
    if os.path.isfile(path):
        with open(path) as f:
            return int(f.read())
    taken = [d for d in os.listdir(where) if os.path.isfile(os.path.join(where, d, "seed"))]
    seed = SCRATCH_TUNE_SEED0 + len(taken)
    if seed >= SCRATCH_TUNE_SEED0 + MAX_SCRATCH_TRIALS:
        raise ValueError(f"{where}: {len(taken)} trials' seeds taken, the most a study may run ({MAX_SCRATCH_TRIALS})")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(str(seed))
    return seed


# ---- files -------------------------------------------------------------------------------------------------------------

def _read_json(path: str):
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        return json.load(f)


def _write_json(path: str, data, keep: bool = False) -> None:
    """Write `data` (atomically); with `keep`, a file already there must hold the same (a leaderboard's set-up)."""
    data = json.loads(json.dumps(data, default=float))
    if keep and os.path.isfile(path):
        held = _read_json(path)
        differ = sorted(k for k in set(held) | set(data) if held.get(k) != data.get(k) and k not in ("stages", "workers", "docs", "backend",
                                                                                                     "ray_address", "out"))
        if differ:
            raise ValueError(f"{os.path.dirname(path)} holds a leaderboard set up otherwise ({', '.join(differ)} differ): choose another --out")
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
    os.replace(tmp, path)
