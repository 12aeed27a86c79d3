"""The `robot-envs` command. Subcommands import their machinery lazily: `evaluate` never loads torch."""

from __future__ import annotations

import argparse
import sys

from robot_envs.core.env_table import ENVS, default_rows
from robot_envs.tools.cli_args import _bench_gains, _csv, _seeds


def _span(seeds) -> str:
    """Seeds as text: a run of consecutive ones as first–last (more than three), otherwise comma-separated."""
    seeds = sorted(seeds)
    if len(seeds) > 3 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}–{seeds[-1]}"
    return ",".join(map(str, seeds))


def _select(env: str, grids: dict, filters: dict) -> tuple[dict, list[str]]:
    """Per env to run, the --controllers/--cases given restricted to that env's names; and why each other env is
    skipped. A name no env to run knows raises, naming each env's names; so does a selection that leaves no env."""
    envs = tuple(e for e in grids if ENVS[e].in_all) if env == "all" else (env,)
    for kind, given in filters.items():
        unknown = [v for v in given if not any(v in grids[e]["names"][kind] for e in envs)]
        if unknown:
            raise ValueError(f"unknown {kind} {unknown}; " + "; ".join(f"{grids[e]['label']}: {', '.join(grids[e]['names'][kind])}" for e in envs))
    selection, skipped = {}, []
    for e in envs:
        label, names = grids[e]["label"], grids[e]["names"]
        chosen = {kind: tuple(v for v in given if v in names[kind]) for kind, given in filters.items()}
        empty = [kind for kind, v in chosen.items() if not v]
        if empty:
            skipped.append("; ".join(f"{label}: --{kind} {','.join(filters[kind])} matches none of its {kind} ({', '.join(names[kind])})"
                                     for kind in empty))
            continue
        pairs = [(c, k) for c in chosen.get("controllers", names["controllers"]) for k in chosen.get("cases", names["cases"])]
        if not any(grids[e]["runs"](c, k) for c, k in pairs):
            where = "; ".join(f"{c} runs only in {', '.join(k for k in names['cases'] if grids[e]['runs'](c, k))}"
                              for c in chosen.get("controllers", ()))
            skipped.append(f"{label}: none of the controllers selected runs in the cases selected ({where})")
            continue
        selection[e] = chosen
    if not selection:
        raise ValueError("nothing to run: " + "; ".join(skipped))
    return selection, skipped


def evaluation_grids(modules: dict) -> dict:
    """Per env key, what `evaluate`'s filters are checked against: its label, its controllers and cases, runs_in."""
    return {env: {"label": ENVS[env].name, "names": {"controllers": tuple(m.CONTROLLERS), "cases": tuple(m.CASES)}, "runs": m.runs_in}
            for env, m in modules.items()}


def _evaluate(args) -> int:
    if args.agent:
        return _evaluate_agent(args)
    import dataclasses
    import importlib
    import os

    from robot_envs.core.robots import robot_spec

    modules = {env: importlib.import_module(spec.evaluation) for env, spec in ENVS.items()}
    grids = evaluation_grids(modules)
    filters = {kind: getattr(args, kind) for kind in ("controllers", "cases") if getattr(args, kind)}
    selection, skipped = _select(args.env, grids, filters)
    for robot in args.robots or ():
        robot_spec(robot)  # every env takes every robot: one unknown here is unknown to all; it raises naming the robots
    groups: dict[tuple, list[str]] = {}
    for env in selection:
        groups.setdefault(ENVS[env].tuning_seeds, []).append(env)
    for tuning, envs in groups.items():
        hit = sorted(set(args.seeds or ()) & set(tuning))
        if hit:
            held_out = sorted({s for env in envs for s in ENVS[env].evaluation_seeds})
            print(f"robot-envs evaluate: warning: seed(s) {hit} are tuning seeds of {', '.join(grids[e]['label'] for e in envs)} "
                  f"({_span(tuning)}: the default gains were chosen on them), so results on them are not held out; "
                  f"the evaluation seeds are {_span(held_out)}", file=sys.stderr)
    for reason in skipped:
        print(f"evaluate: skipping {reason}")

    def timed(env: str) -> bool:
        return "episode_seconds" in {f.name for f in dataclasses.fields(modules[env].Config)}

    def name(env: str) -> str:
        return grids[env]["label"].rsplit("-v", 1)[0]

    untimed = [name(env) for env in selection if not timed(env)]
    if args.episode_seconds is not None and untimed:
        print(f"robot-envs evaluate: note: --episode-seconds applies to {', '.join(name(e) for e in default_rows() if timed(e))} only; "
              f"{', '.join(untimed)}'s episodes are set by each case", file=sys.stderr)
    featured = [name(env) for env in selection if "features" in {f.name for f in dataclasses.fields(modules[env].Config)}]
    if args.features is not None and not featured:
        raise ValueError(f"--features applies to VisualServo only (--env visual), got --env {args.env}")
    for env, chosen in selection.items():
        module = modules[env]
        config = module.Config(out_dir=os.path.join(args.out, module.SUBDIR) if module.SUBDIR else args.out, workers=args.workers,
                               backend=args.backend, ray_address=args.ray_address, plot=not args.no_plot, omega_n=args.omega_n,
                               zeta=args.zeta)
        for key, value in {**chosen, "robots": args.robots, "seeds": args.seeds}.items():
            if value:
                setattr(config, key, value)
        if "env_id" in {f.name for f in dataclasses.fields(config)}:
            config.env_id = ENVS[env].id  # a module that takes the id can evaluate several rows (an env's variants)
        if args.episode_seconds is not None and timed(env):
            config.episode_seconds = args.episode_seconds
        if args.features is not None and name(env) in featured:
            config.features = args.features
        if args.gains:
            from robot_envs.tools.tune import read_gains

            tuned = read_gains(args.gains)
            if tuned["env"] != env:
                raise ValueError(f"--gains {args.gains} holds gains tuned on --env {tuned['env']}, not {env}")
            config.gains = {tuned["controller"]: dict(tuned["gains"])}
        module.evaluate(config)
    return 0


def _evaluate_agent(args) -> int:
    import os

    from agents.evaluation import evaluate_agent

    ignored = [f"--{k.replace('_', '-')}" for k in ("controllers", "robots", "cases", "omega_n", "zeta", "episode_seconds", "ray_address",
                                                     "gains")
               if getattr(args, k)] + (["--backend"] if args.backend != "local" else [])
    if ignored:
        raise ValueError(f"{', '.join(ignored)} do not apply with --agent (it runs on the env it was trained on; --seeds, --env, --out do)")
    name = os.path.basename(os.path.normpath(args.agent))
    evaluate_agent(args.agent, seeds=args.seeds, env=None if args.env == "all" else args.env, out=os.path.join(args.out, "agents", name),
                   plot=not args.no_plot)
    return 0


def _train(args) -> int:
    import json

    from agents.train import TrainConfig, train

    if args.resume and any(v is not None for v in (args.seed, args.n_envs, args.config, args.env_kwargs, args.out)):
        raise ValueError("--resume continues a run with its own seed, n-envs, config, env kwargs and directory: "
                         "--seed, --n-envs, --config, --env-kwargs and --out do not apply")
    if args.resume is None and args.env is None:
        raise ValueError("--env is required (joint, cartesian, peg or visual) unless --resume gives a run")
    try:
        env_kwargs = json.loads(args.env_kwargs) if args.env_kwargs else None
    except json.JSONDecodeError as exc:
        raise ValueError(f"--env-kwargs must be a JSON object, e.g. '{{\"payload_mass\": 2.0}}': {exc}") from None
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {args.env_kwargs}")
    if args.gains:
        if args.resume:
            raise ValueError("--gains does not apply with --resume (the run keeps the baseline it was trained on)")
        from robot_envs.core.env_table import env_spec

        gains = _gains_file(args, args.controller or env_spec(args.env).default_controller)
        env_kwargs = {**(env_kwargs or {}), "controller_kwargs": gains}
    train(TrainConfig(env=args.env, controller=args.controller, algo=args.algo, timesteps=args.timesteps,
                      seed=0 if args.seed is None else args.seed, n_envs=1 if args.n_envs is None else args.n_envs, config=args.config,
                      env_kwargs=env_kwargs, out=args.out, resume=args.resume, room_check=not args.no_room_check))
    return 0


def _compare(args) -> int:
    import json

    from agents.compare import CompareConfig, compare

    env_kwargs = json.loads(args.env_kwargs) if args.env_kwargs else None
    compare(CompareConfig(env=args.env, controller=args.controller, algo=args.algo, timesteps=args.timesteps, seeds=args.seeds,
                          n_envs=args.n_envs, config=args.config, env_kwargs=env_kwargs, out=args.out, workers=args.workers,
                          eval_seeds=args.eval_seeds, backend=args.backend, ray_address=args.ray_address,
                          variants=tuple(args.variants)))
    return 0


def _leaderboard(args) -> int:
    import json

    from agents.leaderboard import STAGES, LeaderboardConfig, leaderboard

    leaderboard(LeaderboardConfig(env=args.env, controller=args.controller, algo=args.algo, seeds=args.seeds, timesteps=args.timesteps,
                                  eval_episodes=args.eval_episodes, tune_budget=args.tune_budget, tune_episodes=args.tune_episodes,
                                  scratch_trials=args.scratch_trials, scratch_timesteps=args.scratch_timesteps,
                                  scratch_episodes=args.scratch_episodes, config=args.config,
                                  env_kwargs=json.loads(args.env_kwargs) if args.env_kwargs else None, n_envs=args.n_envs, workers=args.workers,
                                  backend=args.backend, ray_address=args.ray_address, out=args.out, stages=tuple(args.stages or STAGES),
                                  docs=args.docs))
    return 0


def _bench(args) -> int:
    from robot_envs.tools.benchmark import BenchConfig, bench

    spec = ENVS[args.env]
    controller = args.controller or spec.default_controller
    controller = None if controller == "none" else controller
    if args.compliance != "rigid" and args.env != "peg":
        raise ValueError(f"--compliance applies to --env peg only, got --env {args.env}")
    # Each env's bench steps at its agent's rate (the row's control_dt: PegInHole 20 Hz, VisualServo its camera's
    # 25 Hz, the tracking envs 50 Hz); the peers run beside the arms' benches (panda-gym beside the tracking envs,
    # robosuite's TwoArmPegInHole beside PegInHole).
    bench(BenchConfig(env_id=spec.id, robot=args.robot, controller=controller, steps=args.steps, repeats=args.repeats,
                      control_dt=spec.control_dt, peer=not args.no_peer and spec.model_kind == "robot", out_dir=args.out,
                      compliance=args.compliance, drives=list(args.drive or ()),
                      controller_kwargs=_bench_gains(args, controller)))
    return 0


def _gains(args) -> int:
    import numpy as np

    from baselines.base import gain_units
    from baselines.gains import (
        closed_loop_spec,
        decentralized_damping_number,
        reference_postures,
    )
    from robot_envs.core.control import load_entry_point
    from robot_envs.core.robots import ROBOT_NAMES
    from robot_envs.model import RobotModel

    np.set_printoptions(precision=3, suppress=False, linewidth=150)
    rows = [spec for spec in default_rows().values() if spec.model_kind == "robot"]
    for robot in args.robots or ROBOT_NAMES:
        model = RobotModel.from_urdf(robot)
        spec = closed_loop_spec(model.name)
        number = decentralized_damping_number(model, args.dt, spec, reference_postures(model))
        b = np.diag(model.inertia_matrix(model.home))
        coupling = np.linalg.eigvals(np.linalg.solve(model.inertia_matrix(model.home), np.diag(b))).real
        print(f"## {robot}  (max dt·eig(B(q)⁻¹K_D) of the decentralized loops along 10 default references: {number:.2f}; < 2 is stable;"
              f" eig(B(q₀)⁻¹ diag B(q₀)) from {coupling.min():.2f} to {coupling.max():.1f}: 1 would be decoupled)")
        for row in rows:
            if model.nq < row.min_joints:
                continue
            for name, entry in row.controllers.items():
                cls = load_entry_point(entry)
                units = gain_units(cls)
                try:
                    ctrl = cls(model, args.dt)
                except ValueError as exc:  # a law for another arm (the augmented Jacobian's arm angle needs 7 joints)
                    print(f"- {name}: not for {robot} ({exc})")
                    continue
                parts = [f"ω_n={ctrl.spec.omega_n:g} rad/s ζ={ctrl.spec.zeta:g}"]
                for attr, unit in units.items():
                    if hasattr(ctrl, attr):
                        value = getattr(ctrl, attr)
                        text = np.array2string(np.asarray(value), precision=3) if np.ndim(value) else f"{value:.4g}"
                        parts.append(f"{attr}={text} {unit}".rstrip())
                print(f"- {name}: " + "; ".join(parts))
    for row in default_rows().values():
        if row.model_kind == "visual":
            _visual_gains(row)
    return 0


def _visual_gains(row) -> None:
    """A visual env's laws: their gains do not depend on the robot; printed for the env's camera frame period."""
    import dataclasses

    import numpy as np

    from baselines.base import gain_units
    from robot_envs.core.control import VisualModel, load_entry_point
    from robot_envs.vision import Intrinsics

    dt = row.control_dt
    print(f"## {row.name} (any robot; camera frame period {dt} s)")
    model = VisualModel(Intrinsics(), np.zeros((4, 3)), np.full(7, -1.0), np.full(7, 1.0))
    for name, entry in row.controllers.items():
        cls = load_entry_point(entry)
        gain_units(cls)  # declared, like every controller's
        ctrl = cls(model, dt)
        g = ctrl.gains
        law = (f"adaptive λ(‖e‖∞): λ₀={g.gain_zero:g}, λ∞={g.gain_inf:g} 1/s, λ̇₀={g.gain_slope:g} 1/(s·px)" if g.adaptive
               else f"λ={ctrl.gain_at(0.0):g} 1/s")
        extra = [f"{f.name}={getattr(g, f.name)}" for f in dataclasses.fields(g)
                 if f.name not in ("gain", "adaptive", "gain_zero", "gain_inf", "gain_slope")]
        print(f"- {name}: " + "; ".join([law] + extra))


def _record(args) -> int:
    from robot_envs.tools.video import RecordConfig, record

    env = args.env or "joint"
    if args.agent is not None and args.env is not None:
        raise ValueError("--env does not apply with --agent: the video is on the agent's env (its run's config)")
    if args.mount is not None and env != "visual" and args.agent is None:
        raise ValueError(f"--mount applies to --env visual only, got --env {env}")
    env_kwargs = {"mount": args.mount} if args.mount is not None else {}
    if args.gains:
        if args.agent is not None:
            raise ValueError("--gains does not apply with --agent: the agent's baseline has the gains it was trained on")
        env_kwargs["controller_kwargs"] = _gains_file(args, args.controller or ENVS[env].default_controller)
    config = RecordConfig(out=args.out, env=env, controller=args.controller, seed=args.seed, robot=args.robot, env_kwargs=env_kwargs,
                          agent=args.agent, episodes=args.episodes, seconds=args.seconds, fps=args.fps, slow_motion=args.slow_motion,
                          **({} if args.render_workers is None else {"render_workers": args.render_workers}))
    if args.agent is not None:
        from agents.recording import record_agent

        result = record_agent(config)
    else:
        result = record(config)
    w, h = result["size"]
    print(f"{args.out}: {result['frames']} frames ({w}×{h}, {' | '.join(result['panels'])}), {result['video_seconds']:.1f} s of video "
          f"for {result['seconds']:.1f} s of {result['episodes']} episode(s); return {result['return']:.2f}"
          + (", went unstable" if result["unstable"] else "") + (", the last succeeded" if result["success"] else "")
          + f"; {result['frames_per_wall_second']:.1f} frames/s of wall time")
    return 0


def _tune(args) -> int:
    import json

    from robot_envs.tools.tune import TuneConfig, tune

    try:
        env_kwargs = json.loads(args.env_kwargs) if args.env_kwargs else {}
    except json.JSONDecodeError as exc:
        raise ValueError(f"--env-kwargs must be a JSON object: {exc}") from None
    tune(TuneConfig(env=args.env, controller=args.controller, trials=args.trials, budget_steps=args.budget, episodes=args.episodes,
                    seeds=args.seeds, env_kwargs=env_kwargs, out=args.out, resume=args.resume, sampler_seed=args.sampler_seed))
    return 0


def _gains_file(args, controller: str | None) -> dict:
    """The controller_kwargs of --gains FILE (a gains.json of `robot-envs tune`), checked against the controller."""
    if not getattr(args, "gains", None):
        return {}
    from robot_envs.tools.tune import load_gains

    return load_gains(args.gains, controller)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("robot-envs")
    except PackageNotFoundError:  # run from a source tree that was never installed
        from robot_envs import __version__

        return __version__


def _backend_options(parser: argparse.ArgumentParser, jobs: str) -> None:
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help=f"where {jobs} run: local processes (default) or Ray tasks (needs the extra 'ray'); the same "
                             "results either way")
    parser.add_argument("--ray-address", help="with --backend ray: the address of a Ray cluster to join (e.g. ray://head:10001 or "
                        "auto); default: start Ray locally")


def _env_list() -> str:
    """The env table's keys with their ids, for the help texts (a tier's key is its env's with _<tier>)."""
    tiers = [key for key, spec in ENVS.items() if spec.tier != "default"]
    return ", ".join(f"{key} ({spec.name})" for key, spec in default_rows().items()) + (f"; tiers: {', '.join(tiers)}" if tiers else "")


def _default_controllers() -> str:
    return "; ".join(f"{key}: {spec.default_controller}" for key, spec in default_rows().items())


def _seed_help() -> str:
    return "; ".join(f"{key}: {_span(spec.evaluation_seeds)}, tuning {_span(spec.tuning_seeds)}" for key, spec in default_rows().items())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robot-envs", description="robot_envs: arm environments with classical baselines",
                                     epilog="Progress goes to stderr: a bar with ETA on a terminal, one line per finished group "
                                            "otherwise; ROBOT_ENVS_PROGRESS=bar|lines|off forces a mode.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}", help="print the installed version and exit")
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="run every baseline on every registered env; table, JSON, CSV, plots under runs/")
    ev.add_argument("--env", choices=("all", *ENVS), default="all",
                    help=f"{_env_list()}, or all (default): "
                         f"{', '.join(k for k, spec in ENVS.items() if spec.in_all)}; the others are left out of all (their full "
                         "grids take hours on 2 cores); each env's results go to its evaluation module's subdirectory of --out")
    ev.add_argument("--controllers", type=_csv(str), help="comma-separated (default: every controller of each env: "
                    + "; ".join(f"{key}: {','.join(spec.controllers)}" for key, spec in default_rows().items())
                    + "; Cartesian also clik_nullspace:<objective>, clik_pinv:ff_accel)")
    ev.add_argument("--robots", type=_csv(str), help="comma-separated (default: panda,kuka_iiwa,panda_pybullet_data; Cartesian: panda,kuka_iiwa; "
                    "PegInHole: panda; VisualServo: panda, the arm of its eye_in_hand and eye_to_hand cases)")
    ev.add_argument("--cases", type=_csv(str), help="comma-separated (default: all): joint nominal,payload,regulation; "
                    "Cartesian nominal,elbow_out,elbow_far,obstacle,regulation,noisy,out_of_reach,nominal_matched,regulation_matched; "
                    "PegInHole c<0.5|0.2|0.1>_<noise|exact>_<rigid|rcc> (clearance mm, hole estimate, compliance; e.g. c0.2_exact_rcc), "
                    "press, rcc_bar_rigid, rcc_bar_rcc; VisualServo <eye_in_hand|eye_to_hand|free>_<easy|medium|hard|calibration> "
                    "(calibration: medium, focal error 10 %%, hand–eye rotation error 2°), free_roll170")
    ev.add_argument("--seeds", type=_seeds, help="comma-separated ints or first-last ranges (default: each env's evaluation seeds; "
                    f"its tuning seeds, on which the gains were chosen, are allowed, with a warning): {_seed_help()}")
    ev.add_argument("--episode-seconds", type=float, default=None,
                    help="JointTracking (default 10): episode length for nominal and payload (payload is measured over the last half); "
                         "regulation runs 3 s. PegInHole (default 10): every case's longest episode (success ends one early). "
                         "VisualServo (default 10): every episode's longest (success or every point lost ends one early). "
                         "CartesianTracking's episodes are set by each case's laps")
    ev.add_argument("--features", choices=("image", "exact"), help="VisualServo only: the features the controllers get, detected in "
                    "the rendered image (default, the env's) or the exact projections")
    ev.add_argument("--workers", type=int, default=2, help="parallel worker processes (default: 2; with --backend ray and no "
                    "--ray-address, the CPUs of the local Ray instance)")
    _backend_options(ev, "the episodes")
    ev.add_argument("--omega-n", type=float, help="closed-loop ω_n (rad/s) for every controller (default: each robot's spec)")
    ev.add_argument("--zeta", type=float, help="closed-loop ζ for every controller (default: each robot's spec)")
    ev.add_argument("--out", default="runs/evaluate", help="output directory (default: runs/evaluate)")
    ev.add_argument("--no-plot", action="store_true", help="skip the PNG plots")
    ev.add_argument("--gains", help="a gains.json of `robot-envs tune`: its controller runs with those gains (the others with their "
                    "defaults)")
    ev.add_argument("--agent", help="a run directory of `robot-envs train` (or a model .zip in one): evaluate that agent on its env "
                    "and the baseline it sits on, on the env's evaluation seeds (or --seeds); outputs in --out/agents/<run name>")
    ev.set_defaults(func=_evaluate)

    tr = sub.add_parser("train", help="train a residual agent on a baseline (or RL from scratch) with Stable-Baselines3; a run "
                        "directory with the model, config, versions, checkpoints, TensorBoard logs and periodic evaluations",
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog="example (a case with room: computed_torque is exact without a payload, and train warns there):\n"
                               "  robot-envs train --env joint --controller computed_torque --algo sac --timesteps 100000 \\\n"
                               "      --env-kwargs '{\"payload_mass\": 2.0}'\n"
                               "  robot-envs evaluate --agent runs/train/joint_computed_torque_sac_s0")
    tr.add_argument("--env", choices=tuple(ENVS), help=f"{_env_list()} (required unless --resume)")
    tr.add_argument("--controller", help=f"the baseline the residual sits on, or 'none' for RL from scratch (default: {_default_controllers()})")
    tr.add_argument("--algo", choices=("sac", "td3", "ppo"), help="the algorithm (default: sac)")
    tr.add_argument("--timesteps", type=int, default=100_000, help="env steps in all (default: 100000; with --resume the total "
                    "including the steps done)")
    tr.add_argument("--seed", type=int, help="the run's seed: networks and training episodes (env i's first reset: 1000 + 100·seed + i; "
                    "default 0)")
    tr.add_argument("--n-envs", type=int, help="envs stepped in parallel (default 1: DummyVecEnv; more: SubprocVecEnv, one process each)")
    tr.add_argument("--config", help="a YAML file in the format of agents/configs/<algo>.yaml; its entry for --env is merged over the "
                    "packaged one")
    tr.add_argument("--env-kwargs", help='env kwargs as a JSON object, merged over the config\'s, e.g. \'{"payload_mass": 2.0}\'')
    tr.add_argument("--out", help="the run directory (default: runs/train/<env>_<controller|scratch>_<algo>_s<seed>)")
    tr.add_argument("--gains", help="a gains.json of `robot-envs tune`: the residual sits on the baseline with those gains")
    tr.add_argument("--resume", help="a run directory: continue from its latest checkpoint (model, replay buffer, VecNormalize "
                    "statistics) up to --timesteps in all")
    tr.add_argument("--no-room-check", action="store_true", help="skip the check before a new residual run: the baseline alone "
                    "on 2 tuning seeds, warning when it already meets the env's success criterion or error floor (agents.room)")
    tr.set_defaults(func=_train)

    co = sub.add_parser("compare", help="baseline vs residual vs RL from scratch: train both over training seeds, evaluate on the "
                        "same unseen seeds; a table (mean ± 95 %% CI over training seeds) and learning curves (PNG)")
    co.add_argument("--env", choices=tuple(ENVS), required=True, help=_env_list())
    co.add_argument("--controller", help=f"the baseline (default: {_default_controllers()})")
    co.add_argument("--algo", choices=("sac", "td3", "ppo"), default="sac", help="the algorithm of both variants (default: sac)")
    co.add_argument("--timesteps", type=int, default=50_000, help="env steps per run (default: 50000)")
    co.add_argument("--seeds", type=int, default=5, help="training seeds per variant: 0 … seeds − 1 (default: 5)")
    co.add_argument("--n-envs", type=int, default=1, help="envs per run (default: 1)")
    co.add_argument("--config", help="a YAML file merged over agents/configs/<algo>.yaml (as train --config)")
    co.add_argument("--env-kwargs", help="env kwargs as a JSON object (as train --env-kwargs)")
    co.add_argument("--eval-seeds", type=_seeds, help="comma-separated ints or first-last ranges (default: the env's evaluation seeds)")
    co.add_argument("--variants", type=_csv(str), default=("residual", "scratch"),
                    help="what to train: residual,scratch (default) or residual (e.g. after a change of the residual's config)")
    co.add_argument("--workers", type=int, default=1, help="runs at a time, in local processes (default: 1; with --backend ray "
                    "and no --ray-address, the CPUs of the local Ray instance)")
    _backend_options(co, "the training runs (seeds × variants)")
    co.add_argument("--out", help="output directory (default: runs/compare/<env>_<controller>_<algo>)")
    co.set_defaults(func=_compare)

    from robot_envs.tasks.tiers import BEST_BASELINES

    lb = sub.add_parser("leaderboard", help="per tier: the baseline at its default and at its tuned gains, the residual on the tuned "
                        "baseline, RL from scratch with its own tuning; 5 training seeds, 100 benchmark seeds, 95 %% intervals; "
                        "resumable stages; --docs writes docs/benchmark.md's table and figure")
    lb.add_argument("--env", choices=tuple(ENVS), required=True, help=f"{_env_list()} (the hard tiers: {', '.join(BEST_BASELINES)})")
    lb.add_argument("--controller", help=f"the baseline (default: a tier's best at default gains: {BEST_BASELINES}; else the env's default)")
    lb.add_argument("--algo", choices=("sac", "td3", "ppo"), default="sac", help="the learners' algorithm (default: sac)")
    lb.add_argument("--seeds", type=int, default=5, help="training seeds per learner (default: 5)")
    lb.add_argument("--timesteps", type=int, default=100_000, help="env steps per learner run (default: 100000)")
    lb.add_argument("--eval-episodes", type=int, default=100, help="benchmark seeds 20000… every policy runs on (default: 100)")
    lb.add_argument("--tune-budget", type=int, help="env steps of the baseline's study (default: --timesteps)")
    lb.add_argument("--tune-episodes", type=int, help="tuning seeds per baseline trial (default: 10)")
    lb.add_argument("--scratch-trials", type=int, default=8, help="each learner study's runs, the residual's and scratch's (default: 8)")
    lb.add_argument("--scratch-timesteps", type=int, help="env steps per trial of each learner study, the residual's and scratch's "
                                                           "(default: half of --timesteps)")
    lb.add_argument("--scratch-episodes", type=int, help="tuning seeds a learner study's trial is scored on (default: on a peg or "
                                                          "visual tier the 20 after the baseline study's, 10–29; on a tracking env its 10, "
                                                          "the baseline study's own)")
    lb.add_argument("--config", help="a YAML file merged over agents/configs/<algo>.yaml for both learners")
    lb.add_argument("--env-kwargs", help="env kwargs (JSON) for every stage, over the tier's (e.g. short episodes for a quick look)")
    lb.add_argument("--n-envs", type=int, default=1, help="envs per learner run (default: 1)")
    lb.add_argument("--stages", type=_csv(str), help="stages to run (default: all: tune,baselines,residual_tune,residual,scratch_tune,scratch,table)")
    lb.add_argument("--workers", type=int, default=1, help="learner runs at a time (default: 1)")
    _backend_options(lb, "the learner runs")
    lb.add_argument("--out", help="output directory (default: runs/leaderboard/<env>_<controller>_<algo>)")
    lb.add_argument("--docs", action="store_true", help="write docs/results/leaderboard/<name>.json, docs/leaderboard_<name>.png "
                    "(<name>: the basename of --out) and docs/benchmark.md's generated section")
    lb.set_defaults(func=_leaderboard)

    be = sub.add_parser("bench", help="env steps/s and the ratio to bare physics (and to panda-gym and robosuite where installed)")
    be.add_argument("--robot", default="panda", help="a robot name or a URDF path (default: panda)")
    be.add_argument("--env", choices=tuple(ENVS), default="joint",
                    help=f"{_env_list()} (default: joint); peg times free motion and contact apart, visual exact and image features "
                         "on each mount with a profile's cost split; where installed (extra bench), panda-gym runs beside joint and "
                         "cartesian, robosuite's TwoArmPegInHole beside peg")
    be.add_argument("--controller", help=f"a controller name, or 'none' for the raw command (default: {_default_controllers()})")
    be.add_argument("--compliance", choices=("rigid", "rcc"), default="rigid", help="peg only: the peg rigid (default) or on an RCC")
    be.add_argument("--drive", type=_csv(str), help="joint only: drive trains (rigid,elastic) timed in turns beside the direct env")
    be.add_argument("--gains", help="a gains.json of `robot-envs tune` for the controller (e.g. a leaderboard's tune/gains.json)")
    be.add_argument("--controller-kwargs", help='the controller\'s kwargs as JSON, over --gains (e.g. \'{"precompute": true}\' for '
                    "feedforward on a drive)")
    be.add_argument("--steps", type=int, default=250, help="env steps per timed run (default: 250)")
    be.add_argument("--repeats", type=int, default=10, help="timed runs; the best is reported (default: 10)")
    be.add_argument("--no-peer", action="store_true", help="skip the peer comparisons (panda-gym, robosuite)")
    be.add_argument("--out", default="runs/bench", help="output directory (default: runs/bench)")
    be.set_defaults(func=_bench)

    ga = sub.add_parser("gains", help="print every baseline's default gains per robot")
    ga.add_argument("--robots", type=_csv(str), help="comma-separated robot names (default: every robot installed)")
    ga.add_argument("--dt", type=float, default=1e-3, help="controller period (s) the gains are computed for (default: 0.001)")
    ga.set_defaults(func=_gains)

    re = sub.add_parser("record", help="record baseline episodes (zero residual), or an agent beside its baseline (--agent), to an "
                        "MP4 (needs the extra 'video')")
    re.add_argument("out", help="the .mp4 file to write")
    re.add_argument("--env", choices=tuple(ENVS), default=None,
                    help=f"{_env_list()} (default: joint; with --agent, the agent's); peg shows a close-up of the peg and the hole, "
                         "visual the camera's image inset with the desired features as black crosses")
    re.add_argument("--agent", help="a run directory of `robot-envs train` (or a model .zip in one): the agent and its baseline side "
                    "by side in one video, on the agent's env")
    re.add_argument("--controller", help="a controller of the env (`robot-envs gains` lists them), or 'none' for the raw command "
                    f"(default: {_default_controllers()})")
    re.add_argument("--mount", choices=("eye_in_hand", "eye_to_hand", "free"), help="visual only: the camera's mount "
                    "(default: eye_in_hand)")
    re.add_argument("--seed", type=int, default=100, help="the first episode's seed; episode i has seed + i (default: 100, the "
                    "first evaluation seed)")
    re.add_argument("--episodes", type=int, help="episodes one after another, each ending on its last frame held 0.5 s (default: 1)")
    re.add_argument("--seconds", type=float, help="instead of --episodes: the video's length (s); episodes follow one another until it")
    re.add_argument("--fps", type=float, default=25.0, help="the video's frame rate: an env step is rendered only when a frame falls "
                    "in it (default: 25)")
    re.add_argument("--slow-motion", type=float, help="a sim second plays over this many video seconds (default: 3 for visual, "
                    "whose episodes converge in ~0.6 s; 1 otherwise)")
    re.add_argument("--robot", default="panda", help="a robot name or a URDF path (default: panda)")
    re.add_argument("--gains", help="a gains.json of `robot-envs tune` for the controller")
    re.add_argument("--render-workers", type=int, help="processes per panel that render its frames while the episode runs (the "
                    "same frames; worth it on idle cores only; default: 0, render in this process)")
    re.set_defaults(func=_record)

    tu = sub.add_parser("tune", help="tune a baseline's gains with Optuna on the env's tuning seeds, with a budget in env steps; "
                        "writes gains.json (for --gains and controller_kwargs)")
    tu.add_argument("--env", choices=tuple(ENVS), required=True, help=_env_list())
    tu.add_argument("--controller", help=f"the baseline (default: {_default_controllers()})")
    tu.add_argument("--trials", type=int, default=20, help="trials in all, a resumed study's included (default: 20)")
    tu.add_argument("--budget", type=int, help="env steps in all (the default gains' run included): the study stops at whichever "
                    "of --trials and --budget comes first; give a learner's budget to tune a baseline with it")
    tu.add_argument("--episodes", type=int, default=5, help="tuning seeds per trial: the first of the env's tuning seeds (default: 5)")
    tu.add_argument("--seeds", type=_seeds, help="the tuning seeds of a trial instead (evaluation seeds are refused)")
    tu.add_argument("--env-kwargs", help="env kwargs as a JSON object (a case or tier to tune on)")
    tu.add_argument("--out", help="the study's directory (default: runs/tune/<env>_<controller>)")
    tu.add_argument("--resume", action="store_true", help="continue the study in --out")
    tu.add_argument("--sampler-seed", type=int, default=0, help="the TPE sampler's seed (default: 0)")
    tu.set_defaults(func=_tune)

    from robot_envs.tools import (
        identify,  # its parser only: the estimators load when it runs
    )

    identify.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        # Bad input is the user's to fix: say what was wrong, without a traceback.
        parser.exit(2, f"robot-envs {args.command}: error: {exc}{_install_hint(exc)}\n")


#: The modules of the extra `agents` (pyproject.toml): without them the envs run, the agents do not.
AGENT_MODULES = ("torch", "stable_baselines3", "yaml", "tensorboard", "rich")


def _install_hint(exc: Exception) -> str:
    """For a missing module of the extra `agents`, how to install it."""
    name = (getattr(exc, "name", None) or "").split(".")[0]
    if isinstance(exc, ImportError) and name in AGENT_MODULES:
        return ("; the agents (train, compare, evaluate --agent, record --agent) need the extra 'agents': from the repository "
                "root, pip install torch==2.13.0 && pip install -e '.[agents]'")
    return ""


if __name__ == "__main__":
    sys.exit(main())
