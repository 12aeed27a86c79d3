"""robot_envs/CartesianTracking-v0: the end-effector follows a pose trajectory; the arm is redundant (7 joints, 6-D task)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pinocchio as pin
from gymnasium import spaces

from robot_envs.core.control import CARTESIAN_CONTROLLERS, CartesianReference, JointState, build_config, make_controller
from robot_envs.envs.base import PATH_MARKERS, ArmEnv, arm_arguments, check_numeric_arguments, controller_info, registration_entry_point
from robot_envs.model.kinematics import joint_limit_margin, manipulability, pose_error, quaternion
from robot_envs.sim import Sphere
from robot_envs.tasks.cartesian_paths import PATHS, PathConfig, make_path

OBS_BLOCKS = (("q", "n"), ("qd", "n"), ("x", 7), ("xd", 6), ("x_ref", 7), ("xd_ref", 6), ("xdd_ref", 6), ("pose_error", 6))
#: The path counts as reachable when the pseudo-inverse solution of one lap (model only) stays within these.
REACH_POSITION_TOLERANCE = 1e-3
REACH_MIN_MANIPULABILITY = 0.01
REACH_MIN_LIMIT_MARGIN = 0.02
PLACEMENT_TRIES = 20
#: Obstacle rule: the sphere penetrates the pinv solution's arm by this much at the elbow's farthest excursion.
OBSTACLE_PENETRATION = 0.01
#: ... while clearing the arm by this much at the start.
OBSTACLE_START_CLEARANCE = 0.005
#: The elbow: the origin of this arm joint (the Panda's and the iiwa's joint 4).
ELBOW_JOINT = 3


def _quaternion(R: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(x, y, z, w): of the two quaternions of R, the one in the hemisphere of `reference` (the home
    orientation's), so the observation is continuous for every orientation within 180° of home (a w ≥ 0 rule
    would flip all four signs near the Panda's hand-down home orientation, where w ≈ 0)."""
    quat = quaternion(R)
    return quat if quat @ reference >= 0 else -quat


class CartesianTrackingEnv(ArmEnv):
    """
    ## Description
    A torque-controlled 7-joint arm (Franka Panda by default) moves its end-effector along a pose trajectory
    x̄(t) = (p̄, R̄): a circle (default), a lemniscate, a line, or a smooth random closed curve, repeated for
    `cycles` laps. The task is 6-D and the arm has 7 joints: one degree of redundancy (the elbow's self-motion),
    which the classical baselines resolve in different ways (pseudo-inverse, weighted, damped, null-space
    gradient, augmented Jacobian with the arm angle) or, in operational-space control, with a null-space term:
    the point of this env (chapter 1 and §5.2 of the notes). Physics at 1 kHz; the agent acts at 50 Hz;
    `controller=<name>` runs a baseline at every physics step and the action is a residual in its command
    space, so a zero action reproduces the baseline (tested against a plain loop). The plant and its
    uncertainty options are those of JointTracking-v0 (the two share `robot_envs/envs/base.py`).
    Two benchmark tiers (robot_envs.tasks.tiers; docs/benchmark.md gives each cause's source and the leaderboards):
    `gymnasium.make("robot_envs/CartesianTracking-hard-v0")` (key `cartesian_hard`, `TRACKING_HARD`) — an unknown
    2 kg payload, joint friction, encoders 1 ms late and noisy — and `"robot_envs/CartesianTracking-elastic-v0"`
    (key `cartesian_elastic`, `TRACKING_ELASTIC`): the same on elastic joints behind motor-side encoders
    (`drive="elastic"`), the tier where a tuned PD cannot buy its error away with gain.

    ## Paths
    `path=`: `circle` (default), `lemniscate` (Gerono, crossing at the centre), `line` (back and forth
    through the centre), `random` (a periodic cubic spline through `via_points` random via-points in the ball
    of radius r), of size `radius` r (m) in the plane `plane` (`path_kwargs`: `"yz"` vertical, facing the robot
    — the default —, `"xy"`, `"xz"`), at `frequency` laps/s for `cycles` laps. Every path is closed and
    periodic, so it repeats lap after lap and the posture's drift per lap is defined. The orientation is
    constant, R̄ = R₀, or with `orientation_amplitude` A > 0 R̄ = exp(A sin φ [u]) R₀ about the world axis u =
    `orientation_axis` (φ = 2π · frequency · t).

    ## Action Space
    `Box(-1, 1, (n,), float32)`, index i acts on joint i. Without a controller: τ_i = a_i · effort_limit_i.
    With a kinematic controller (clik_*, command space joint velocity): q̇_r,i += a_i · residual_scale ·
    velocity_limit_i (rad/s). With an operational-space controller (osc_*, torque): τ_i += a_i · residual_scale
    · effort_limit_i. NaN/inf raise; values beyond [-1, 1] are clipped; applied torques are clipped to the limits.

    ## Observation Space
    `Box(-inf, inf, (2n + 38,), float32)` (52 for 7 joints), blocks in this order:

    | block | size | meaning | unit |
    |---|---|---|---|
    | q, q̇ | n, n | measured joint positions, velocities | rad, rad/s |
    | x | 7 | end-effector position p, then orientation as a quaternion (x, y, z, w), the sign in the home orientation's hemisphere | m, – |
    | ẋ | 6 | end-effector twist [ṗ; ω] (world frame) | m/s, rad/s |
    | x̄ | 7 | desired p̄, quaternion of R̄ | m, – |
    | x̄̇ | 6 | desired twist [p̄̇; ω̄] | m/s, rad/s |
    | x̄̈ | 6 | desired [p̄̈; ω̄̇] | m/s², rad/s² |
    | x̃ | 6 | pose error [p̄ − p; e_O], e_O the axis-angle of R̄Rᵀ | m, rad |

    With a drive train on (`drive="rigid"` or `"elastic"`) three blocks of n follow, the motor-side sensors q_m (rad),
    q̇_m (rad/s) and the motor current i (A) (shape 5n + 38); blocks q, q̇ are then the motor encoders seen from the
    joint, q_m/n_r and q̇_m/n_r, n_r the gear reduction (the notes' n_i; n is the number of joints here:
    docs/drive_train.md).

    Of a rotation's two quaternions the observation carries the one in the home orientation's hemisphere, so
    it is continuous within 180° of home (a w ≥ 0 rule would flip all four components near the Panda's
    hand-down home, where w ≈ 0).

    ## Rewards
    r = −position_error / position_scale − orientation_error / orientation_scale − action_weight · ‖a‖²/n
    − collision_penalty · [contact during the step]; −unstable_penalty on a step that ends unstable. The reward
    and `info` use the true state; the observation (and the controller) see the noisy one where noise is asked.
    Each term is in `info` as `reward_<term>` (position, orientation, action, collision, unstable; 0 at reset) and the reward is their sum; `unstable`
    is −unstable_penalty on a step that diverges, where every other term is 0.

    ## Starting State
    Per seed the path's centre is the home end-effector position (at the robot's documented home posture,
    `robot_envs.core.robots`) + U(±placement_spread) per axis, redrawn (up to 20 times) until the path is
    reachable: the pseudo-inverse solution of one lap, integrated on the model from the start, stays within
    1 mm of the path, with manipulability ≥ 0.01 and joint-limit margin ≥ 0.02 (else a warning, and
    `info["path_reachable"]` is False). The orientation is the home orientation (constant unless
    orientation_amplitude > 0). The arm starts on the path: q(0) solves the inverse kinematics of x̄(0) from
    the home posture (minimum-norm Newton steps) — or, with `initial_arm_angle=ψ₀`, that solution moved along
    its self-motion to the arm angle ψ₀ (see RobotModel.arm_angle; ≈ 0 at the Panda's home) — and
    q̇(0) = J†(q(0)) x̄̇(0). `reset(options={"initial_offset": d})`
    starts at the inverse kinematics of x̄(0) displaced by d (3 values: position, m; or 6: position and a
    rotation vector, rad) at rest instead (d = 0: on the path, at rest). An initial_arm_angle that the
    self-motion cannot reach (joint limits) raises a ValueError naming the home posture's arm angle.

    ## Obstacle (obstacle=True)
    A static collision sphere (radius obstacle_radius). Rule: integrate the pseudo-inverse solution of one lap
    on the model; take the time t* at which the elbow (origin of joint 4) is farthest from where it started;
    put the centre on the ray from the elbow's start through its position at t*, beyond it, at the distance at
    which the sphere penetrates the arm (PyBullet collision shapes, posed at q(t*)) by 1 cm. Times at which the
    arm would be within 5 mm of the sphere at t = 0 are skipped, and placements of the path for which no time
    qualifies (the elbow moves too little) are redrawn (a RuntimeError that says why after 20 draws, or when no draw is reachable). The plain clik_pinv therefore drives its elbow
    into the sphere; contacts are physical (the sphere pushes back) and reported in `info`.

    ## Rendering
    render_mode="rgb_array" gives 480×360 frames of the arm on a checkered floor with the task drawn as
    visual-only bodies (no collision, no effect on the physics): the desired path (magenta dots, one lap), the
    desired pose (green sphere with the frame's red/green/blue axes), the end effector (yellow sphere) and the
    obstacle (red; a real body). The camera is fitted at the first render after each reset to the arm, the path and
    the obstacle.

    ## Episode End
    Truncation after `cycles` laps (cycles / frequency seconds), or with `info["unstable"] = True` when the state
    turns non-finite or a joint speed exceeds 20× its URDF limit (the observation then stays finite). Never terminated.

    ## Info
    `position_error` (m, ‖p̄ − p‖), `orientation_error` (rad, ‖e_O‖), `pose_error` (6,), `manipulability`
    (√det JJᵀ of the 6×n geometric Jacobian at the measured q), `joint_limit_margin` (min over joints of
    min(q − q_m, q_M − q)/(q_M − q_m)), `collision` (a robot–obstacle contact in any physics step of the step),
    `obstacle_clearance` (m, signed distance arm–sphere at the end of the step; only with obstacle=True),
    `q` (rad), `qd` (rad/s), `torque`, `torque_variation`, `saturation`, `time`, `unstable` (as in JointTracking),
    `path_reachable` (bool), `controller` (the controller's diagnostics, e.g. DLS damping, arm angle, σ_min of
    the augmented Jacobian, velocity scaling; for the clik_* controllers `tracking_gap` ‖q_r − q‖∞ (rad) and
    `reference_held`, their anti-windup).

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | `robot` | `"panda"` | `"panda"`, `"kuka_iiwa"`, `"panda_pybullet_data"`, `"ur5"` (6 joints: no redundancy; optional extra), or a path to a fixed-base serial-arm URDF with at least 6 joints |
    | `controller` | `None` | a name (`clik_pinv`, `clik_weighted`, `clik_dls`, `clik_nullspace`, `clik_augmented` (7 joints), `osc_pd_gravity`, `osc_inverse_dynamics`), a class built as `Cls(model, dt, **gains)`, or an object with `reset()` and `__call__(state, reference, residual)`; its `command_space` (`"torque"`, the default, or `"joint_velocity"`) sets what the action means |
    | `controller_kwargs` | `None` | the controller's gains and options, e.g. `{"objective": "obstacle"}` for `clik_nullspace` (unknown keys raise, naming the valid ones) |
    | `path` | `"circle"` | `"circle"`, `"lemniscate"`, `"line"` or `"random"` (Paths) |
    | `radius` | `0.10` | r (m): the circle's radius, the lemniscate's and line's half-width, the random via-points' ball; 0 holds a fixed pose |
    | `frequency` | `0.25` | laps per second |
    | `cycles` | `3` | laps per episode (the episode lasts `cycles` / `frequency` s) |
    | `path_kwargs` | `None` | the other fields of `robot_envs.tasks.cartesian_paths.PathConfig`: `plane` (`"yz"`), `placement_spread` (0.05 m), `orientation_amplitude` (0 rad), `orientation_axis` ((1, 0, 0)), `via_points` (6) |
    | `obstacle` | `False` | place the sphere obstacle by the rule above (Obstacle) |
    | `obstacle_radius` | `0.05` | the sphere's radius (m) |
    | `initial_arm_angle` | `None` | ψ₀ (rad) of the start posture, reached along the self-motion (7-joint arms); `None`: the inverse kinematics from home |
    | `physics_dt` | `0.001` | physics step (s) |
    | `control_dt` | `0.02` | agent step (s), a multiple of `physics_dt` |
    | `residual_scale` | `0.1` | residual as a fraction of the velocity limits (kinematic controllers) or of the effort limits (torque) |
    | `payload_mass` | `0.0` | kg, a solid sphere (r = 3 cm) at the end-effector frame, simulated but unknown to the controller's model |
    | `model_mass_error` | `0.0` | relative error of the link masses in the controller's model |
    | `viscous_friction` | `0.0` | F_v (N·m·s/rad), scalar or per joint, unknown to the model |
    | `coulomb_friction` | `0.0` | F_c (N·m), scalar or per joint (a zero-velocity motor of bounded force), unknown to the model |
    | `torque_noise_std` | `0.0` | std of Gaussian noise added to the applied torque (N·m) |
    | `encoder_noise_std` | `0.0` | std of Gaussian noise on the measured q (rad) |
    | `velocity_noise_std` | `0.0` | std of Gaussian noise on the measured q̇ (rad/s) |
    | `sensor_timing` | `None` | a sensor's rate, delay, noise and bias: `{"encoders": {"period": 5, "delay": 2, "noise_std": 1e-4, "bias_std": …, "drift_std": …}}` (`robot_envs.sim.sensor_timing.SensorTiming`: period in physics steps, delay in samples, the rest in rad and rad/s on [q; q̇]); the controller and the observation get the timed reading |
    | `controller_model` | `None` | the controller's model: `None`/`"nominal"` (the plant's nominal links), or `"identified:PATH"` (a `robot-envs identify` JSON: [identification](identification.md)) |
    | `position_scale` | `0.01` | reward: the position error (m) that costs 1 per step |
    | `orientation_scale` | `0.1` | reward: the orientation error (rad) that costs 1 per step |
    | `action_weight` | `1e-3` | reward: weight of ‖a‖²/n |
    | `collision_penalty` | `1.0` | reward: the cost of a step with a robot–obstacle contact |
    | `unstable_penalty` | `100.0` | the reward of a step that ends unstable is −`unstable_penalty` |
    | `render_mode` | `None` | `None`, `"rgb_array"` (480×360 frames of the arm and the task from `render()`, see Rendering), or `"human"` (PyBullet GUI; needs a display; one per process) |
    | `drive` | `"direct"` | `"direct"` (joint torque on the links), `"rigid"` or `"elastic"`: a DC motor, current loop and reduction per joint (docs/drive_train.md); the Cartesian controllers run unchanged and do not know the rotors |
    | `drive_params` | `None` | per-joint drive overrides, as JointTracking's (`robot_envs.sim.drive_params.OVERRIDE_KEYS`) |

    ## Version History
    v0: first version.
    """

    def __init__(
        self,
        robot: str = "panda",
        controller: Any = None,
        controller_kwargs: dict | None = None,
        path: str = "circle",
        radius: float = 0.10,
        frequency: float = 0.25,
        cycles: int = 3,
        path_kwargs: dict | None = None,
        obstacle: bool = False,
        obstacle_radius: float = 0.05,
        initial_arm_angle: float | None = None,
        physics_dt: float = 1e-3,
        control_dt: float = 0.02,
        residual_scale: float = 0.1,
        payload_mass: float = 0.0,
        model_mass_error: float = 0.0,
        viscous_friction=0.0,
        coulomb_friction=0.0,
        torque_noise_std: float = 0.0,
        encoder_noise_std: float = 0.0,
        velocity_noise_std: float = 0.0,
        sensor_timing: dict | None = None,
        controller_model: str | None = None,
        position_scale: float = 0.01,
        orientation_scale: float = 0.1,
        action_weight: float = 1e-3,
        collision_penalty: float = 1.0,
        unstable_penalty: float = 100.0,
        render_mode: str | None = None,
        drive: str = "direct",
        drive_params=None,
    ):
        check_numeric_arguments(CartesianTrackingEnv.__init__, locals())
        if path not in PATHS:
            raise ValueError(f"unknown path '{path}'; choose one of: {', '.join(PATHS)}")
        extra = dict(path_kwargs or {})
        clash = sorted({"radius", "frequency", "cycles"} & set(extra))
        if clash:
            raise ValueError(f"give {', '.join(clash)} as env arguments, not in path_kwargs")
        self.path_config = build_config(PathConfig, {"radius": radius, "frequency": frequency, "cycles": cycles, **extra}, "path_kwargs")
        if not (position_scale > 0 and orientation_scale > 0):
            raise ValueError(f"position_scale and orientation_scale must be > 0, got {position_scale}, {orientation_scale}")
        if not collision_penalty >= 0:
            raise ValueError(f"collision_penalty must be >= 0, got {collision_penalty}")
        if initial_arm_angle is not None and not (isinstance(initial_arm_angle, (int, float, np.floating, np.integer))
                                                  and not isinstance(initial_arm_angle, bool) and np.isfinite(initial_arm_angle)):
            raise ValueError(f"initial_arm_angle must be a finite angle (rad) or None, got {initial_arm_angle!r}")
        if not isinstance(obstacle, (bool, np.bool_)):
            raise ValueError(f"obstacle must be True or False, got {obstacle!r}")
        self.initial_arm_angle = initial_arm_angle
        if obstacle and not obstacle_radius > 0:
            raise ValueError(f"obstacle_radius must be > 0 m, got {obstacle_radius}")
        episode_seconds = self.path_config.cycles / self.path_config.frequency
        super().__init__(**arm_arguments(locals()))
        n = self.n
        if n < 6:
            self.close()
            raise ValueError(f"CartesianTracking needs an arm with at least 6 joints for a 6-D pose task; this one has {n}")
        if initial_arm_angle is not None and n != 7:
            self.close()
            raise ValueError(f"initial_arm_angle needs a 7-joint arm (one redundant degree of freedom); this one has {n}")
        self.path_kind = path
        self.position_scale, self.orientation_scale = float(position_scale), float(orientation_scale)
        self.collision_penalty = float(collision_penalty)
        if controller is None and controller_kwargs:
            self.close()
            raise ValueError("controller_kwargs given without a controller")
        try:
            self.controller = None if controller is None else make_controller(
                controller, self.model, physics_dt, registry=CARTESIAN_CONTROLLERS, **(controller_kwargs or {}))
        except Exception:
            self.close()
            raise
        if getattr(self.controller, "requires_obstacle", False) and not obstacle:
            self.close()
            raise ValueError("this controller's objective is 'obstacle': make the env with obstacle=True")
        space = getattr(self.controller, "command_space", "torque")
        if space not in ("torque", "joint_velocity"):
            self.close()
            raise ValueError(f"controller command_space must be 'torque' or 'joint_velocity', got {space!r}")
        self.command_space = space
        if self.controller is None:
            self._action_scale = self.effort.copy()
        elif space == "torque":
            self._action_scale = self.residual_scale * self.effort
        else:
            vmax = self.robot.limits.velocity
            self._action_scale = self.residual_scale * np.where(np.isfinite(vmax), vmax, 1.0)
        self.obstacle = Sphere(self.world, (0.0, 0.0, -10.0), obstacle_radius) if obstacle else None
        if self.obstacle is not None:
            self._framed_bodies.append(self.obstacle.body)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        drive_block = 0 if self.drive_train is None else 3 * n  # drive train (issue 21): (q_m, q̇_m, i) appended
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2 * n + 38 + drive_block,), dtype=np.float32)
        self._initial_state = self.world.save_state()
        self.path = None
        self.path_reachable = None
        p_home, R_home = self.plant_model.forward_kinematics(self.model.home)
        self._home_pose = (p_home, R_home)
        self._quat_ref = quaternion(R_home)

    # -- reset: path, start, obstacle ---------------------------------------------------------------
    def _pinv_lap(self, path, q0: np.ndarray, dt: float = 0.004):
        """One lap of the pseudo-inverse CLIK solution integrated on the model (no physics): times, q (N×n),
        position errors (m), manipulability and joint-limit margins."""
        model, k = self.plant_model, 0.5 / dt
        t = np.arange(int(round(self.path_config.lap_seconds / dt)) + 1) * dt
        p, R, v, _ = path.sample(t)
        qs, errs, ws, margins = [], [], [], []
        q = q0.copy()
        for i in range(len(t)):
            pc, Rc, J = model.ee_kinematics(q)
            e = pose_error(p[i], R[i], pc, Rc)
            qs.append(q.copy())
            errs.append(np.linalg.norm(e[:3]))
            ws.append(manipulability(J))
            margins.append(joint_limit_margin(q, model.lower, model.upper))
            try:
                q = q + dt * (J.T @ np.linalg.solve(J @ J.T, v[i] + k * e))
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(q)):
                break
        n = len(qs)
        return t[:n], np.array(qs), np.array(errs), np.array(ws), np.array(margins)

    def _swivel(self, q: np.ndarray, psi_target: float, steps: int = 400):
        """Move q along its self-motion (pose fixed) until the arm angle is psi_target: augmented-Jacobian Newton
        steps of at most 0.05 rad in ψ. Returns (q, converged)."""
        model = self.plant_model
        p0, R0 = model.forward_kinematics(q)
        for _ in range(steps):
            p, R, J = model.ee_kinematics(q)
            psi, j_psi, _ = model.arm_angle(q)
            dpsi = (psi_target - psi + np.pi) % (2 * np.pi) - np.pi
            e = np.r_[p0 - p, pin.log3(R0 @ R.T), np.clip(dpsi, -0.05, 0.05)]
            if np.linalg.norm(e) < 1e-11:
                return q, bool(np.all(q >= model.lower) and np.all(q <= model.upper))
            try:
                q = q + np.linalg.solve(np.vstack([J, j_psi]), e)
            except np.linalg.LinAlgError:
                return q, False
        return q, False

    def _place_path(self):
        """Draw placements until one is reachable (and, with the obstacle, the rule can place the sphere)."""
        p_home, R_home = self._home_pose
        lap_samples = int(round(self.path_config.lap_seconds / 0.004)) + 1
        last, swivelled, reachable, travel = None, 0, 0, 0.0
        for _ in range(PLACEMENT_TRIES):
            path = make_path(self.path_kind, self.np_random, p_home, R_home, self.path_config)
            p0, R0, _, _ = path.sample(np.zeros(1))
            q0, ok = self.plant_model.inverse_kinematics(p0[0], R0[0], self.model.home)
            if not ok:
                continue
            if self.initial_arm_angle is not None:
                q0, ok = self._swivel(q0, self.initial_arm_angle)
                if not ok:
                    continue
                swivelled += 1
            last = (path, q0)
            t, qs, errs, ws, margins = self._pinv_lap(path, q0)
            if not (len(t) == lap_samples and errs.max() <= REACH_POSITION_TOLERANCE
                    and ws.min() >= REACH_MIN_MANIPULABILITY and margins.min() >= REACH_MIN_LIMIT_MARGIN):
                continue
            reachable += 1
            if self.obstacle is not None:
                placed, moved = self._place_obstacle(qs)
                travel = max(travel, moved)
                if not placed:
                    continue
            return path, q0, True
        if self.initial_arm_angle is not None and swivelled == 0:
            raise ValueError(f"initial_arm_angle {self.initial_arm_angle} rad is not reachable along the self-motion at the path's "
                             f"start in {PLACEMENT_TRIES} draws (joint limits or the arm angle's own singularity); the home "
                             f"posture's is {self.plant_model.arm_angle(self.model.home)[0]:.3f} rad")
        if last is None:
            raise ValueError(f"the inverse kinematics of the {self.path_kind} path's start failed in {PLACEMENT_TRIES} draws")
        if self.obstacle is not None:
            if reachable == 0:
                raise RuntimeError(f"obstacle=True needs a reachable path (the rule follows its pseudo-inverse solution); none of "
                                   f"{PLACEMENT_TRIES} placements of the {self.path_kind} path (radius {self.path_config.radius} m) was")
            raise RuntimeError(f"the obstacle rule found no placement in {PLACEMENT_TRIES} draws: the pseudo-inverse solution's "
                               f"elbow moves {100 * travel:.1f} cm at most on this path, and the sphere must penetrate the arm by "
                               f"{100 * OBSTACLE_PENETRATION:.0f} cm there while clearing it by {100 * OBSTACLE_START_CLEARANCE:.1f} cm at "
                               "the start; use a larger radius or obstacle=False")
        warnings.warn(f"no reachable placement of the {self.path_kind} path (radius {self.path_config.radius} m) in "
                      f"{PLACEMENT_TRIES} draws: the last one is used and info['path_reachable'] is False", stacklevel=3)
        return last[0], last[1], False

    def _place_obstacle(self, qs) -> tuple[bool, float]:
        """The documented rule (class docstring) on the pinv solution qs of one lap: (placed, the elbow's largest
        excursion from its start in m)."""
        e_path = np.array([self.plant_model.joint_origins(q, (ELBOW_JOINT,))[0][0] for q in qs])
        travel = np.linalg.norm(e_path - e_path[0], axis=1)
        sphere, robot = self.obstacle, self.robot
        zero = np.zeros(self.n)
        for i in np.argsort(-travel)[:: max(1, len(travel) // 40)]:
            if travel[i] < 1e-3:
                break
            direction = (e_path[i] - e_path[0]) / travel[i]

            def clearance(s):
                sphere.move(e_path[i] + s * direction)
                robot.set_state(qs[i], zero)
                return sphere.clearance(robot)

            lo, hi = 0.0, 0.5
            if clearance(lo) > -OBSTACLE_PENETRATION:
                continue
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if clearance(mid) < -OBSTACLE_PENETRATION else (lo, mid)
            sphere.move(e_path[i] + lo * direction)
            robot.set_state(qs[0], zero)
            if sphere.clearance(robot) > OBSTACLE_START_CLEARANCE:
                return True, float(travel.max())
        return False, float(travel.max())

    reset_options = {"initial_offset": "the start pose's offset from p̄(0), R̄(0): 3 values (m) or 6 (m, rotation vector rad)"}
    reward_terms = ("position", "orientation", "action", "collision", "unstable")

    def _reset_task(self, options: dict):
        offset = np.zeros(6)
        if "initial_offset" in options:
            d = np.asarray(options["initial_offset"], float)
            if d.shape not in ((3,), (6,)) or not np.all(np.isfinite(d)):
                raise ValueError(f"initial_offset must be 3 finite values (m) or 6 (m, then a rotation vector in rad), got {options['initial_offset']}")
            offset[: len(d)] = d
        self.world.restore_state(self._initial_state)
        self.path, q0, self.path_reachable = self._place_path()
        grid = np.arange(self.episode_steps * self.frame_skip + 1) * self.physics_dt
        self._ref_p, self._ref_R, self._ref_v, self._ref_a = self.path.sample(grid)
        if "initial_offset" in options:
            q0, ok = self.plant_model.inverse_kinematics(self._ref_p[0] + offset[:3], pin.exp3(offset[3:]) @ self._ref_R[0], q0)
            if not ok:
                raise ValueError(f"initial_offset {offset} puts the start pose out of reach")
            qd0 = np.zeros(self.n)
        else:
            J = self.plant_model.jacobian(q0)
            qd0 = J.T @ np.linalg.solve(J @ J.T, self._ref_v[0])
        self.robot.set_state(q0, qd0)
        if self.obstacle is not None and hasattr(self.controller, "set_obstacle"):
            self.controller.set_obstacle(self.obstacle.centre, self.obstacle.radius)
        q, qd = self.robot.state()
        obs, info = self._observe(q, qd, 0)
        info["collision"] = False
        return obs, info

    # -- step ---------------------------------------------------------------------------------------
    def step(self, action):
        action = self._begin_step(action)
        ctrl, dt = self.controller, self.physics_dt
        if ctrl is None:
            command = action * self._action_scale
        else:
            command = action * self._action_scale if action.any() else None
        k0 = self._step_count * self.frame_skip
        ticks = range(k0, k0 + self.frame_skip)
        applied = [self._tau_prev]
        rp, rR, rv, ra = self._ref_p, self._ref_R, self._ref_v, self._ref_a
        noisy, contact = self.noisy, False
        if not noisy and self.obstacle is None and self.drive_train is None:
            # The common case: the arm's own torque loop (Robot.torque_loop), most of an env step's time.
            if ctrl is None:
                def law(k, q, qd):
                    return command
            else:
                def law(k, q, qd):
                    return ctrl(JointState(q, qd, k * dt), CartesianReference(rp[k], rR[k], rv[k], ra[k]), command)
            self.robot.torque_loop(law, ticks, applied)
        else:
            contact = self._stepwise_loop(ticks, command, applied, noisy)
        tv, saturation = self._torque_log(applied)
        self._step_count += 1
        q, qd = self.robot.state()
        end = min(k0 + self.frame_skip, len(rp) - 1)
        unstable = not np.isfinite(tv) or self._diverged(q, qd)
        if unstable:
            obs = self._last_obs.copy()
            info = {"position_error": np.inf, "orientation_error": np.inf, "pose_error": np.full(6, np.inf),
                    "manipulability": np.nan, "joint_limit_margin": np.nan, "q": np.where(np.isfinite(q), q, np.nan),
                    "qd": np.where(np.isfinite(qd), qd, np.nan), "path_reachable": bool(self.path_reachable)}
            if self.obstacle is not None:
                info["obstacle_clearance"] = np.nan
            terms = self.unstable_terms()
        else:
            obs, info = self._observe(q, qd, end)
            terms = self._reward(info, action, contact)
        reward = self.total(terms)
        self._unstable = unstable
        truncated = unstable or self._step_count >= self.episode_steps
        info.update({"collision": contact, **self.torque_info(self._tau_prev, tv, saturation), "time": self._step_count * self.control_dt,
                     "unstable": unstable}, **self.reward_info(terms), **controller_info(self.controller))
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), False, truncated, info

    # -- helpers ------------------------------------------------------------------------------------
    def _stepwise_loop(self, ticks: range, command, log: list, noisy: bool) -> bool:
        """The physics steps of an env step through state() and apply_torque (the obstacle's contact checked after
        each, a drive train, or with `noisy` the measured state for the controller and the disturbance for the
        plant); each clipped τ appended to `log`. Returns whether the arm touched the obstacle."""
        ctrl, n, dt = self.controller, self.n, self.physics_dt
        state, apply, physics_step = self.robot.state, self.robot.apply_torque, self.world.step
        rp, rR, rv, ra = self._ref_p, self._ref_R, self._ref_v, self._ref_a
        sphere, contact, tau = self.obstacle, False, None
        try:
            for k in ticks:
                q, qd = state()
                if ctrl is None:
                    tau = command
                elif not noisy:
                    tau = ctrl(JointState(q, qd, k * dt), CartesianReference(rp[k], rR[k], rv[k], ra[k]), command)
                else:
                    q_m, qd_m = self._measured(q, qd)
                    tau = ctrl(JointState(q_m, qd_m, k * dt), CartesianReference(rp[k], rR[k], rv[k], ra[k]), command)
                log.append(apply(tau, self._disturbance(qd)) if noisy else apply(tau))
                physics_step()
                if sphere is not None and not contact:
                    contact = sphere.in_contact(self.robot)
        except ValueError as exc:
            if tau is not None and np.shape(tau) != (n,):
                raise ValueError(f"the controller returned a torque of shape {np.shape(tau)}; expected ({n},)") from exc
            raise
        return contact

    def _reward(self, info: dict, action: np.ndarray, contact: bool) -> dict:
        """The step's reward terms: −‖p̃‖/position_scale, −‖õ‖/orientation_scale, −action_weight·‖a‖²/n, and
        −collision_penalty if the arm touched the obstacle in the step."""
        return {"position": -info["position_error"] / self.position_scale, "orientation": -(info["orientation_error"] / self.orientation_scale),
                "action": -(self.action_weight * float(action @ action) / self.n), "collision": -(self.collision_penalty * contact),
                "unstable": 0.0}

    def _started(self) -> bool:
        return self.path is not None

    def _desired_pose(self):
        k = min(self._step_count * self.frame_skip, len(self._ref_p) - 1)
        return self._ref_p[k], self._ref_R[k]

    def _task_path(self):
        """One lap of p̄(t) (the path repeats every lap), PATH_MARKERS points."""
        lap = int(round(self.path_config.lap_seconds / self.physics_dt))
        return self._ref_p[np.linspace(0, lap, PATH_MARKERS, endpoint=False).round().astype(int)]

    def _observe(self, q, qd, k):
        """Observation and the pose part of info at physics sample k (true state; measured = noisy copy)."""
        qm, qdm = self._measured(q, qd)
        model = self.plant_model
        p, R, J = model.ee_kinematics(q)
        error = pose_error(self._ref_p[k], self._ref_R[k], p, R)
        pm, Rm, Jm = (p, R, J) if qm is q else model.ee_kinematics(qm)
        error_m = error if qm is q else pose_error(self._ref_p[k], self._ref_R[k], pm, Rm)
        blocks = [qm, qdm, pm, _quaternion(Rm, self._quat_ref), Jm @ qdm, self._ref_p[k], _quaternion(self._ref_R[k], self._quat_ref),
                  self._ref_v[k], self._ref_a[k], error_m]
        if self.drive_train is not None:  # drive train (issue 21): the motor-side block
            blocks += self.drive_train.measurements(q, qd)
        obs = np.concatenate(blocks).astype(np.float32)
        self._last_obs = obs
        info = {"position_error": float(np.linalg.norm(error[:3])), "orientation_error": float(np.linalg.norm(error[3:])),
                "pose_error": error, "manipulability": manipulability(J),
                "joint_limit_margin": joint_limit_margin(q, model.lower, model.upper), "q": q.copy(), "qd": qd.copy(),
                "path_reachable": bool(self.path_reachable)}
        if self.obstacle is not None:
            info["obstacle_clearance"] = self.obstacle.clearance(self.robot)
        return obs, info



entry_point = registration_entry_point(CartesianTrackingEnv)
