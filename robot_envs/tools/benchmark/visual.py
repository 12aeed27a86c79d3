"""VisualServo-v0's bench (`bench_visual`): the env with `ibvs_mean` (or config.controller), zero residual, medium, runs N
steps in episodes from reset(seed 0, 1, …) with features="exact" and "image" on each mount (eye_in_hand,
eye_to_hand, free; 40 physics steps per camera frame at 25 Hz). The torques the env sends are logged (apply_torque
passed through on the instance) and replayed, per episode from the env's start state, in the arm mounts' bare world:
the env's main world (default WorldConfig, the same plant), no camera, no target. The free camera has no physics:
its rate is absolute. The call floor is what any env of this task must call, replaying the same run: per physics step
the arm's joint states read, the torques and the step (arm mounts); with image features also, per camera frame, one
render of the env's camera scene at the frame's camera pose (the env's own CameraScene rebuilt: intrinsics, target,
the arm for eye_to_hand) and the detection of the features in it (detect_points, the env's detector: image
features need one; its cost is the detector's, not the env's overhead). The floor's last image is checked equal to
the env's. Reported per mount and features: env steps/s, image / exact, µs per physics step of env and bare, env /
bare, env / floor (free image: against its render + detection floor; free exact: none); and the cost of an env step in the best run split into physics + inner loop, render, detection,
PnP, controller and the rest (each part timed around its call in the env, see _Profile).
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from robot_envs.tools.benchmark.config import BenchConfig, write_result
from robot_envs.tools.progress import Progress

VISUAL_ENV = "robot_envs/VisualServo-v0"
VISUAL_MOUNTS = ("eye_in_hand", "eye_to_hand", "free")
VISUAL_FEATURES = ("exact", "image")
#: The profile's split of an env step; "other" is the rest (exact projection, ray casts, Jacobians, obs, info).
VISUAL_PARTS = ("physics", "render", "detection", "pnp", "controller", "other")
VISUAL_PART_TITLES = {"physics": "physics + inner loop", "render": "render", "detection": "detection", "pnp": "PnP",
                      "controller": "controller", "other": "other"}


def _make_visual_env(mount: str, features: str, config: BenchConfig):
    import gymnasium as gym

    import robot_envs  # noqa: F401

    return gym.make(VISUAL_ENV, mount=mount, features=features, controller=config.controller, robot=config.robot,
                    camera_fps=1.0 / config.control_dt, disable_env_checker=True, **config.gains())


class _TorqueLog:
    """Stands in for the robot's apply_torque on the instance: passes each torque through and keeps what was sent
    (the clipped torque apply_torque returns), so the bare world can replay it."""

    def __init__(self, apply):
        self.apply, self.sent = apply, []

    def __call__(self, tau, *args, **kwargs):
        applied = self.apply(tau, *args, **kwargs)
        self.sent.append(applied.tolist())
        return applied


class _FrameLog:
    """Stands in for the env's _camera_image on the instance: passes the call through and keeps, per rendered frame,
    (torques sent so far, ʷT_c, ʷT_t, q, whether in a timed step), so the floor renders the same frames after the same
    physics steps (and a reset's frame untimed: PyBullet's TINY renderer's image of a scene with the arm in it
    differs in a few pixels with the renders before it, so the floor renders every frame the env rendered)."""

    def __init__(self, camera_image, torques: _TorqueLog | None):
        self.camera_image, self.torques, self.frames = camera_image, torques, []
        #: On during the timed steps (a reset renders too).
        self.timed = False

    def __call__(self, T_wc, T_wt, q):
        sent = 0 if self.torques is None else len(self.torques.sent)
        self.frames.append((sent, np.array(T_wc, float), np.array(T_wt, float), None if q is None else np.array(q, float), self.timed))
        return self.camera_image(T_wc, T_wt, q)


def _run_visual(env, steps: int, profile: _Profile | None = None) -> tuple[list[float], list[dict]]:
    """`steps` zero-action env steps in episodes from reset(seed=0, 1, …): seconds per step, and per episode its
    start state, every torque sent (arm mounts), the frames rendered in its steps (image features) and the end q. A
    profile is paused during the resets."""
    base = env.unwrapped
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    log = None
    if base.robot is not None:
        log = _TorqueLog(type(base.robot).apply_torque.__get__(base.robot))
        base.robot.apply_torque = log
    frames = _FrameLog(type(base)._camera_image.__get__(base), log)
    base._camera_image = frames
    seconds, episodes, done, seed = [], [], True, 0
    clock = time.perf_counter
    try:
        for _ in range(steps):
            if done:
                if profile is not None:
                    profile.active = False
                first_frame = len(frames.frames)
                env.reset(seed=seed)
                if profile is not None:
                    profile.active = True
                seed += 1
                episodes.append({"state": None if log is None else base.robot.state(), "start": 0 if log is None else len(log.sent),
                                 "first_frame": first_frame})
            frames.timed = True
            t0 = clock()
            _, _, terminated, truncated, _ = env.step(zero)
            seconds.append(clock() - t0)
            frames.timed = False
            if log is not None:
                episodes[-1]["end"] = base.robot.state()[0]
            done = terminated or truncated
    finally:
        if log is not None:
            del base.robot.apply_torque
        del base._camera_image
    if log is not None:
        bounds = [e["start"] for e in episodes[1:]] + [len(log.sent)]
        for episode, stop in zip(episodes, bounds):
            episode["torques"] = log.sent[episode["start"]:stop]
    frame_bounds = [e["first_frame"] for e in episodes[1:]] + [len(frames.frames)]
    for episode, stop in zip(episodes, frame_bounds):
        # Each frame after the physics steps counted from the episode's start; the reset's frames (untimed) apart.
        these = frames.frames[episode["first_frame"]:stop]
        episode["frames"] = [(sent - episode["start"], *rest) for sent, *rest, timed in these if timed]
        episode["reset_frames"] = [(sent - episode["start"], *rest) for sent, *rest, timed in these if not timed]
    return seconds, episodes


class _BareArmReplay:
    """The arm mounts' physics world with nothing but PyBullet in the loop (the env's main world: the default
    WorldConfig and the plant; no camera, no target): each episode from the env's start state, one
    setJointMotorControlArray + stepSimulation per physics step with the torques the env sent."""

    def __init__(self, robot: str):
        from robot_envs.envs.plant import make_plant
        from robot_envs.sim import World

        self.world = World()
        self.robot = make_plant(self.world, robot).robot
        self._initial = self.world.save_state()

    def time(self, episodes) -> tuple[float, int, float]:
        """Seconds of the replay, physics steps, and the largest end-of-episode joint difference to the env (rad)."""
        from robot_envs.sim.bullet import pb

        cid, body, joints = self.world.client, self.robot.body, self.robot.joint_indices
        seconds, count, error = 0.0, 0, 0.0
        for episode in episodes:
            self.world.restore_state(self._initial)
            self.robot.set_state(*episode["state"])
            rows = episode["torques"]
            t0 = time.perf_counter()
            for tau in rows:
                pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
                pb.stepSimulation(physicsClientId=cid)
            seconds += time.perf_counter() - t0
            count += len(rows)
            error = max(error, float(np.max(np.abs(self.robot.state()[0] - episode["end"]))))
        return seconds, count, error

    def close(self):
        self.world.close()


class _VisualFloor:
    """The call floor of one env (see the module's docstring): its own camera scene built as the env builds its (image
    features), and the arm mounts' bare world (None for the free camera)."""

    def __init__(self, env, bare: _BareArmReplay | None):
        from robot_envs.sim import CameraScene
        from robot_envs.tasks.visual_task import PLATE

        base = env.unwrapped
        self.bare, self.scene, self.colours, self.mount = bare, None, base.colours, base.mount
        if base.features == "image":
            self.scene = CameraScene(base.intrinsics)
            self.scene.add_target(base.points, base.colours, base.disc_radius, PLATE * base.target_size)
            if base.mount == "eye_to_hand":
                self.scene.add_robot(base.robot.urdf_path)

    def time(self, episodes) -> tuple[float, np.ndarray | None]:
        """Seconds of the floor's replay of every episode, and its last image (None without image features)."""
        from robot_envs.sim.bullet import pb
        from robot_envs.vision.detection import detect_points

        scene, colours, image = self.scene, self.colours, None
        hand = self.mount == "eye_to_hand"
        seconds = 0.0

        def render(frame):
            _, T_wc, T_wt, q = frame
            scene.set_target_pose(T_wt)
            if hand:
                scene.set_joint_positions(q)
            return scene.render(T_wc)

        for episode in episodes:
            frames = episode["frames"] if scene is not None else []
            for frame in episode["reset_frames"] if scene is not None else []:
                render(frame)  # untimed, as the env's reset is
            rows = episode.get("torques", [])
            # The physics steps between frames, then the frame: each chunk ends where a frame was rendered.
            cuts = [f[0] for f in frames] + [len(rows)]
            if self.bare is not None:
                world, robot = self.bare.world, self.bare.robot
                world.restore_state(self.bare._initial)
                robot.set_state(*episode["state"])
                cid, body, joints = world.client, robot.body, robot.joint_indices
            t0 = time.perf_counter()
            start = 0
            for i, stop in enumerate(cuts):
                for tau in rows[start:stop]:
                    pb.getJointStates(body, joints, physicsClientId=cid)
                    pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
                    pb.stepSimulation(physicsClientId=cid)
                start = stop
                if i < len(frames):
                    image = render(frames[i])
                    detect_points(image, colours)
            seconds += time.perf_counter() - t0
        return seconds, image

    def close(self):
        if self.scene is not None:
            self.scene.close()


class _Timed:
    """A callable that adds its seconds to the profile's totals[part] while the profile is active (its wrapper;
    forwards attributes)."""

    def __init__(self, function, profile: _Profile, part: str):
        self._function, self._profile, self._part = function, profile, part

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return self._function(*args, **kwargs)
        finally:
            if self._profile.active:
                self._profile.totals[self._part] += time.perf_counter() - t0

    def __getattr__(self, name):
        return getattr(self._function, name)


class _Profile:
    """Times each part of VISUAL_PARTS in the env's own steps, by a wrapper around its call in the env: physics +
    inner loop = _move_arm (the free camera's exact twist integration is in "other"), render = CameraScene.render,
    detection = detect_points, PnP = pose_from_points (the depth estimate), controller = the baseline's call.
    Five wrapped calls per env step add about 1 µs to steps of 0.3–10 ms, so the timed runs carry it."""

    def __init__(self, env):
        self.env, self.totals = env.unwrapped, dict.fromkeys(VISUAL_PARTS, 0.0)
        #: Off during resets (they measure too, outside the timed steps).
        self.active = True

    def __enter__(self):
        from robot_envs.envs.visual_servo import measurement as visual_servo

        base = self.env
        self._saved = {name: getattr(visual_servo, name) for name in ("detect_points", "pose_from_points")}
        self._controller = base.controller
        visual_servo.detect_points = _Timed(self._saved["detect_points"], self, "detection")
        visual_servo.pose_from_points = _Timed(self._saved["pose_from_points"], self, "pnp")
        base.controller = _Timed(self._controller, self, "controller")
        if base.robot is not None:
            base._move_arm = _Timed(base._move_arm, self, "physics")
        if base.scene is not None:
            base.scene.render = _Timed(base.scene.render, self, "render")
        return self

    def __exit__(self, *exc):
        from robot_envs.envs.visual_servo import measurement as visual_servo

        base = self.env
        for name, function in self._saved.items():
            setattr(visual_servo, name, function)
        base.controller = self._controller
        base.__dict__.pop("_move_arm", None)
        if base.scene is not None:
            base.scene.__dict__.pop("render", None)

    def split(self, seconds: list[float]) -> dict:
        """µs per env step of the whole step and of each part ("other": the rest)."""
        total, totals = sum(seconds), dict(self.totals)
        totals["other"] = total - sum(totals[p] for p in VISUAL_PARTS if p != "other")
        return {"steps": len(seconds), "us_per_step": 1e6 * total / len(seconds),
                **{f"{p}_us": 1e6 * totals[p] / len(seconds) for p in VISUAL_PARTS}}


def visual_speed_cells(m: dict) -> list[str]:
    """One mount's speed cells (the bench table's and the docs' rows): exact and image env steps/s, their ratio, µs per
    physics step (exact / image / bare) and env / bare for each."""
    ex, im = m["exact"], m["image"]
    if m["bare_us_per_physics_step"] is None:
        physics, ratios = ["no physics (kinematic camera)"], ["–", "–"]
    else:
        physics = [f"{ex['env_us_per_physics_step']:.1f} / {im['env_us_per_physics_step']:.1f} / {m['bare_us_per_physics_step']:.1f}"]
        ratios = [f"{ex['ratio_env_to_bare']:.1f}×", f"{im['ratio_env_to_bare']:.1f}×"]
    return [f"{ex['env_steps_per_s']:.0f}", f"{im['env_steps_per_s']:.0f}", f"{100 * m['image_to_exact']:.0f} %"] + physics + ratios


def visual_markdown(result: dict) -> str:
    """The visual bench's two tables (speed per mount, cost split per env step) as markdown."""
    lines = ["| mount | exact (env steps/s) | image (env steps/s) | image / exact | µs per physics step: exact / image / bare | "
             "env / bare: exact | env / bare: image |", "|---|---|---|---|---|---|---|"]
    for mount in VISUAL_MOUNTS:
        if mount in result["mounts"]:
            lines.append(f"| {mount} | " + " | ".join(visual_speed_cells(result["mounts"][mount])) + " |")
    lines += ["", "| mount | features | µs per env step | " + " | ".join(VISUAL_PART_TITLES[p] for p in VISUAL_PARTS) + " |",
              "|---|---|---|" + "---|" * len(VISUAL_PARTS)]
    for mount in VISUAL_MOUNTS:
        for features in VISUAL_FEATURES:
            p = result["mounts"].get(mount, {}).get(features, {}).get("profile")
            if p is None:
                continue
            cells = [f"{p[f'{part}_us']:.0f} ({p[f'{part}_us'] / p['us_per_step']:.0%})" if p[f"{part}_us"] else "–" for part in VISUAL_PARTS]
            lines.append(f"| {mount} | {features} | {p['us_per_step']:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bench_visual(config: BenchConfig, echo=print, mounts=VISUAL_MOUNTS) -> dict:
    """VisualServo-v0 with config.controller (ibvs_mean by default) and zero residual: env steps/s with exact and
    image features per mount, each arm mount's env against its bare physics, and the cost split of the best run."""
    unknown = [m for m in mounts if m not in VISUAL_MOUNTS]
    if unknown:
        raise ValueError(f"unknown mount(s) {unknown}; choose from: {', '.join(VISUAL_MOUNTS)}")
    if config.controller is None:
        raise ValueError("the visual bench needs a controller (zero action without one holds the camera still); choose one of: "
                         "ibvs, ibvs_desired, ibvs_mean, ibvs_joint, pbvs")
    envs = {(m, f): _make_visual_env(m, f, config) for m in mounts for f in VISUAL_FEATURES}
    bare = _BareArmReplay(config.robot) if any(m != "free" for m in mounts) else None
    floors = {key: _VisualFloor(env, None if key[0] == "free" else bare) for key, env in envs.items()
              if key != ("free", "exact")}  # the free camera's exact features need no PyBullet call
    best = {key: [np.inf, np.inf, np.inf] for key in envs}  # env seconds, bare seconds, floor seconds
    profiles = {}  # the split of each env's best run
    physics, replay_error, image_mismatch = {}, 0.0, []
    try:
        with Progress(config.repeats, "bench visual", unit="repeats") as progress:
            for _ in range(config.repeats):
                # In turns: every env and its bare replay see the same machine weather; the best of each is kept.
                for key, env in envs.items():
                    with _Profile(env) as profile:
                        seconds, episodes = _run_visual(env, config.steps, profile)
                    if sum(seconds) < best[key][0]:
                        best[key][0], profiles[key] = sum(seconds), profile.split(seconds)
                    if key[0] != "free":
                        bare_s, physics[key], error = bare.time(episodes)
                        best[key][1] = min(best[key][1], bare_s)
                        replay_error = max(replay_error, error)
                    if key in floors:
                        floor_s, image = floors[key].time(episodes)
                        best[key][2] = min(best[key][2], floor_s)
                        if image is not None and not np.array_equal(image, env.unwrapped._image):
                            image_mismatch.append(key)
                        if key[0] != "free":
                            replay_error = max(replay_error, float(np.max(np.abs(bare.robot.state()[0] - episodes[-1]["end"]))))
                line = ", ".join(f"{m} {config.steps / best[(m, 'exact')][0]:.0f}/{config.steps / best[(m, 'image')][0]:.0f}"
                                 for m in mounts)
                progress.advance(1, f"best so far, exact/image env steps/s: {line}")
        frame_skip = next(iter(envs.values())).unwrapped.frame_skip
        camera_fps = 1.0 / next(iter(envs.values())).unwrapped.control_dt
    finally:
        for env in envs.values():
            env.close()
        for floor in floors.values():
            floor.close()
        if bare is not None:
            bare.close()
    if image_mismatch:
        raise RuntimeError(f"the call floor's last image differs from the env's for {image_mismatch}: it did not render the env's frames")
    result = {"config": asdict(config), "env_id": VISUAL_ENV, "physics_steps_per_env_step": frame_skip, "camera_fps": camera_fps,
              "replay_max_joint_error": replay_error if bare is not None else None, "mounts": {}}
    for mount in mounts:
        part = {}
        for features in VISUAL_FEATURES:
            env_s, bare_s, floor_s = best[(mount, features)]
            r = {"env_steps_per_s": config.steps / env_s, "profile": profiles[(mount, features)],
                 "floor_us_per_env_step": 1e6 * floor_s / config.steps if (mount, features) in floors else None,
                 "ratio_env_to_floor": env_s / floor_s if (mount, features) in floors else None}
            if mount != "free":
                n = physics[(mount, features)]
                r.update(env_us_per_physics_step=1e6 * env_s / n, bare_us_per_physics_step_own_replay=1e6 * bare_s / n)
            part[features] = r
        part["image_to_exact"] = part["image"]["env_steps_per_s"] / part["exact"]["env_steps_per_s"]
        part["bare_us_per_physics_step"] = None
        if mount != "free":
            # Both replays run the same world (the arm, no contact): the mount's bare figure is the best of the two,
            # and both ratios are taken against it.
            bare_us = min(part[f]["bare_us_per_physics_step_own_replay"] for f in VISUAL_FEATURES)
            part["bare_us_per_physics_step"] = bare_us
            for features in VISUAL_FEATURES:
                part[features]["ratio_env_to_bare"] = part[features]["env_us_per_physics_step"] / bare_us
        result["mounts"][mount] = part
    echo(f"{VISUAL_ENV} controller={config.controller} robot={config.robot}, {frame_skip} physics steps per env step "
         f"({camera_fps:g} Hz camera), best of {config.repeats} × {config.steps} env steps (episodes from seeds 0, 1, …, "
         f"zero residual, medium); the cost split is that of each env's best run")
    echo(visual_markdown(result))
    if "free" in mounts:
        echo("  free: a kinematic camera, no physics — its rate is absolute, with no bare ratio")
    if bare is not None:
        echo(f"  the bare replay's largest end-of-episode joint difference to the env: {replay_error:.1e} rad")
    for mount in mounts:
        cells = [f"{f} {result['mounts'][mount][f]['ratio_env_to_floor']:.2f}× ({result['mounts'][mount][f]['floor_us_per_env_step']:.0f} "
                 f"µs per env step)" for f in VISUAL_FEATURES if result["mounts"][mount][f]["ratio_env_to_floor"] is not None]
        echo(f"  {mount}: env / call floor: {', '.join(cells)}")
    if "eye_in_hand" in mounts:
        floor_ratio = result["mounts"]["eye_in_hand"]["image"]["ratio_env_to_floor"]
        echo(f"  bar: eye_in_hand image env / floor ≤ 2.0: {floor_ratio:.2f}× — {'met' if floor_ratio <= 2.0 else 'NOT met'}")
        ratio = result["mounts"]["eye_in_hand"]["image_to_exact"]
        echo(f"  bar: eye_in_hand image ≥ 50 % of exact: {ratio:.0%} — {'met' if ratio >= 0.5 else 'NOT met'}")
    return write_result(config, result)
