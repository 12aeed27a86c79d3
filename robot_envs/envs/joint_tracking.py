"""robot_envs/JointTracking-v0: follow a desired joint trajectory with a torque-controlled arm."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from robot_envs.core.control import JointReference, JointState, build_config, make_controller, per_joint
from robot_envs.envs.base import PATH_MARKERS, ArmEnv, arm_arguments, check_numeric_arguments, controller_info, registration_entry_point
from robot_envs.envs.drive_setup import drive_controller
from robot_envs.tasks.trajectories import DEFAULT_SECONDS, DEFAULT_TRAJECTORY, TRAJECTORIES, TrajectoryConfig, make_trajectory

OBS_BLOCKS = ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "error")
#: A rendered frame shows the desired end-effector path this far ahead (s).
PATH_PREVIEW_SECONDS = 2.0


class JointTrackingEnv(ArmEnv):
    """
    ## Description
    A fixed-base arm (Franka Panda by default) follows a smooth random joint trajectory q̄(t) under torque
    control in PyBullet. The physics runs at 1 kHz; the agent acts at 50 Hz. With `controller=<name>` a
    classical controller of the notes runs at every physics step and the action is a residual torque added
    to its output, so a zero action reproduces the baseline bit for bit (tested against a plain loop).
    `gymnasium.make("robot_envs/JointTracking-hard-v0")` (key `joint_hard`; robot_envs.tasks.tiers.TRACKING_HARD)
    is the benchmark's hard tier: an unknown 2 kg payload, joint friction, encoders 1 ms late and noisy
    (docs/benchmark.md: each cause's source, the leaderboard).

    ## Action Space
    `Box(-1, 1, (n,), float32)`, n = arm joints (7 for panda and kuka_iiwa). Index i acts on joint i (URDF
    order). Without a controller: τ_i = a_i · effort_limit_i (N·m). With a controller:
    τ_i = controller_i + a_i · residual_scale · effort_limit_i. Actions beyond [-1, 1] are clipped; NaN or
    inf raises ValueError. The applied torque is clipped to ±effort_limit (PyBullet does not clip).

    ## Observation Space
    `Box(-inf, inf, (6n,), float32)`, blocks of n in this order:

    | block | symbol | meaning                                   | unit    |
    |-------|--------|-------------------------------------------|---------|
    | 0     | q      | measured joint positions                  | rad     |
    | 1     | q̇      | measured joint velocities                 | rad/s   |
    | 2     | q̄      | desired joint positions                   | rad     |
    | 3     | q̄̇      | desired joint velocities                  | rad/s   |
    | 4     | q̄̈      | desired joint accelerations               | rad/s²  |
    | 5     | q̄ − q  | measured tracking error                   | rad     |

    With a drive train on (`drive="rigid"` or `"elastic"`) three blocks of n follow, the motor-side sensors
    (robot_envs.sim.drive; shape 9n):

    | block | symbol | meaning                                   | unit    |
    |-------|--------|-------------------------------------------|---------|
    | 6     | q_m    | motor positions (n_r q with "rigid")       | rad     |
    | 7     | q̇_m    | motor velocities                          | rad/s   |
    | 8     | i      | motor currents (end of the physics step)  | A       |

    and blocks 0–1 are the motor encoders seen from the joint, q_m/n_r and q̇_m/n_r (the links' q, q̇ with "rigid"), n_r the
    gear reduction (the notes' n_i; n stays the number of joints on this page).
    "Measured" carries the sensor noise where asked (`encoder_noise_std`, `velocity_noise_std`); the reward
    and `info` use the true state.

    ## Rewards
    r = −error_weight · RMS(q̄ − q) / error_scale − action_weight · ‖a‖² / n, at the end of the step (true q;
    RMS over the n joints; a the clipped action, i.e. the residual — or the raw torque — as a fraction of
    its bound). A step that ends unstable gets r = −unstable_penalty instead. With the defaults the
    computed-torque baseline earns about −0.006 per step and pd_gravity about −0.9 (Panda, seeds 100–102).
    Each term is in `info` as `reward_<term>` (error, action, unstable; 0 at reset) and the reward is their sum; `unstable`
    is −unstable_penalty on a step that diverges, where every other term is 0.

    ## Starting State
    On the reference: q(0) = q̄(0), q̇(0) = q̄̇(0); `reset(options={"initial_error": e})` starts at
    q(0) = q̄(0) − e instead (rad, scalar or n-vector, finite; a start outside the joint limits raises). The reference is drawn from the env's `np_random`:
    `multisine` (3 sines per joint, 0.1–0.4 Hz, time-compressed so peak speeds reach 0.6 rad/s (to 0.1 %) and stay
    ≤ 0.8× the velocity limits; swing exactly ±0.45 rad over 10 s around q₀ + U(±0.15) where the limits allow) or `quintic` (random via-points every
    1.5 s, quintic blends). Same seed, same episode.

    ## Scene
    The arm alone: no ground plane, and PyBullet's default of no self-collision; URDF joint limits are
    enforced by PyBullet (the references stay 0.1 rad inside them). A rendered frame (render_mode="rgb_array",
    480×360) adds visual-only bodies that the physics never sees: a checkered floor, the end effector (yellow
    sphere), its desired position FK(q̄(t)) (green, with the desired frame's axes) and the desired end-effector
    path of the next 2 s (magenta dots); the camera is fitted, at the first render after each reset, to the arm,
    and to the whole episode's desired end-effector path.

    ## Episode End
    Truncation after `episode_seconds`; truncation with `info["unstable"] = True` when the state becomes
    non-finite or a joint speed exceeds 20× its URDF limit (the observation then stays finite). Never
    terminated. A full-effort torque spins the Panda's light wrist past 10× its speed limit in one 20 ms step,
    so raw-torque episodes under uniform random actions end unstable within a few steps: that is the physics
    of a 12 N·m motor on a 0.007 kg·m² link, not a numerical divergence. A loop that only chatters at the
    effort limits is bounded and not flagged; `info["saturation"]` shows it.

    ## Info
    `tracking_error` (q̄ − q, rad, true state, end of step), `torque` (applied clipped τ, N·m, last physics
    step), `torque_variation` (Σ over the step's physics steps of ‖τ_k − τ_{k−1}‖₁, N·m; the first step of
    an episode starts from τ(0)), `saturation` (fraction of the step's physics steps in which some joint's
    torque sat at its effort limit), `time` (s), `unstable` (bool).

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | `robot` | `"panda"` | `"panda"`, `"panda_pybullet_data"`, `"kuka_iiwa"`, `"ur5"` (optional extra), or a path to a fixed-base serial-arm URDF |
    | `controller` | `None` | a name (`pid`, `pi_cascade`, `feedforward`, `pd_gravity`, `computed_torque`, `robust`, `adaptive`), a class built as `Cls(model, dt, **gains)`, or an object with `reset()` and `__call__(state, reference, residual)` |
    | `controller_kwargs` | `None` | the controller's gains and options (unknown keys raise, naming the valid ones) |
    | `trajectory` | `"multisine"` | `"multisine"` or `"quintic"` |
    | `trajectory_kwargs` | `None` | fields of `robot_envs.tasks.trajectories.TrajectoryConfig` (amplitude, frequencies, margin, …) |
    | `episode_seconds` | `10.0` | episode length (s) |
    | `physics_dt` | `0.001` | physics step (s) |
    | `control_dt` | `0.02` | agent step (s), a multiple of `physics_dt` |
    | `residual_scale` | `0.1` | residual torque as a fraction of the effort limits |
    | `payload_mass` | `0.0` | kg, a solid sphere (r = 3 cm) at the end-effector frame, simulated but unknown to the controller's model |
    | `model_mass_error` | `0.0` | relative error of the link masses in the controller's model |
    | `viscous_friction` | `0.0` | F_v (N·m·s/rad), scalar or per joint, unknown to the model |
    | `coulomb_friction` | `0.0` | F_c (N·m), scalar or per joint (a zero-velocity motor of bounded force), unknown to the model |
    | `torque_noise_std` | `0.0` | std of Gaussian noise added to the applied torque (N·m) |
    | `encoder_noise_std` | `0.0` | std of Gaussian noise on the measured q (rad) |
    | `velocity_noise_std` | `0.0` | std of Gaussian noise on the measured q̇ (rad/s) |
    | `sensor_timing` | `None` | a sensor's rate, delay, noise and bias: `{"encoders": {"period": 5, "delay": 2, "noise_std": 1e-4, "bias_std": …, "drift_std": …}}` (`robot_envs.sim.sensor_timing.SensorTiming`: period in physics steps, delay in samples, the rest in rad and rad/s on [q; q̇]); the controller and the observation get the timed reading |
    | `controller_model` | `None` | the controller's model: `None`/`"nominal"` (the plant's nominal links), or `"identified:PATH"` (a `robot-envs identify` JSON: [identification](identification.md)) |
    | `error_weight`, `error_scale` | `1.0`, `0.01` | reward: weight of the RMS tracking error, and the error (rad) that costs `error_weight` per step |
    | `action_weight` | `1e-3` | reward: weight of ‖a‖²/n |
    | `unstable_penalty` | `100.0` | the reward of a step that ends unstable is −`unstable_penalty` |
    | `drive` | `"direct"` | `"direct"` (joint torque on the links), `"rigid"` or `"elastic"`: a DC motor, current loop and reduction per joint (docs/drive_train.md); the action's torque becomes the motor's current reference τ/(n_r K) |
    | `drive_params` | `None` | per-joint drive overrides: a dict for every joint or a list of one per joint (keys: `robot_envs.sim.drive_params.OVERRIDE_KEYS`, e.g. `ratio`, `stiffness`, `current_bandwidth`) |
    | `render_mode` | `None` | `None`, `"rgb_array"` (a 480×360 frame of the arm and the task from `render()`), or `"human"` (PyBullet GUI; needs a display; one per process) |

    ## Version History
    v0: first version.
    """

    def __init__(
        self,
        robot: str = "panda",
        controller: Any = None,
        controller_kwargs: dict | None = None,
        trajectory: str = DEFAULT_TRAJECTORY,
        trajectory_kwargs: dict | None = None,
        episode_seconds: float = DEFAULT_SECONDS,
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
        error_weight: float = 1.0,
        error_scale: float = 0.01,
        action_weight: float = 1e-3,
        unstable_penalty: float = 100.0,
        render_mode: str | None = None,
        drive: str = "direct",
        drive_params=None,
    ):
        check_numeric_arguments(JointTrackingEnv.__init__, locals())
        if trajectory not in TRAJECTORIES:
            raise ValueError(f"unknown trajectory '{trajectory}'; choose one of: {', '.join(TRAJECTORIES)}")
        if not error_weight >= 0:
            raise ValueError(f"error_weight must be >= 0, got {error_weight}")
        if not error_scale > 0:
            raise ValueError(f"error_scale must be > 0 rad, got {error_scale}")
        super().__init__(**arm_arguments(locals()))
        n = self.n
        self.trajectory_kind = trajectory
        self.trajectory_config = build_config(TrajectoryConfig, dict(trajectory_kwargs or {}), "trajectory_kwargs")
        self.error_weight, self.error_scale = float(error_weight), float(error_scale)
        controller, controller_kwargs = drive_controller(self.drive_train, controller, controller_kwargs)  # drive train (issue 21)
        self.controller = None if controller is None else make_controller(controller, self.model, physics_dt, **(controller_kwargs or {}))
        if controller is None and controller_kwargs:
            raise ValueError("controller_kwargs given without a controller")
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        drive_block = 0 if self.drive_train is None else 3 * n  # drive train (issue 21): (q_m, q̇_m, i) appended
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(6 * n + drive_block,), dtype=np.float32)
        self._initial_state = self.world.save_state()
        self.trajectory = None

    reset_options = {"initial_error": "q̄(0) − q(0) (rad, scalar or per joint)"}
    reward_terms = ("error", "action", "unstable")

    # -- gym API ---------------------------------------------------------------------------------
    def _reset_task(self, options: dict):
        duration = self.episode_steps * self.control_dt
        lim = self.robot.limits
        self.trajectory = make_trajectory(self.trajectory_kind, self.np_random, self.model.home, lim.lower, lim.upper, duration,
                                          self.trajectory_config, velocity_limit=lim.velocity)
        grid = np.arange(self.episode_steps * self.frame_skip + 1) * self.physics_dt
        self._ref_q, self._ref_qd, self._ref_qdd = self.trajectory.sample(grid)
        plan = getattr(self.controller, "plan_episode", None)
        if plan is not None:  # a controller that precomputes along the desired trajectory gets all of it, once
            plan(JointReference(self._ref_q, self._ref_qd, self._ref_qdd))
        self.world.restore_state(self._initial_state)
        initial_error = per_joint(options.get("initial_error", 0.0), self.n, "initial_error")
        q0 = self._ref_q[0] - initial_error
        if np.any(q0 < lim.lower) or np.any(q0 > lim.upper):
            bad = [i for i in range(self.n) if not lim.lower[i] <= q0[i] <= lim.upper[i]]
            raise ValueError(f"initial_error puts joints {bad} outside their limits (q(0) = q̄(0) − e = {q0[bad]} rad)")
        self.robot.set_state(q0, self._ref_qd[0])
        q, qd = self.robot.state()
        obs = self._observation(q, qd, 0)
        return obs, {"tracking_error": self._ref_q[0] - q}

    def step(self, action):
        action = self._begin_step(action)
        if self.controller is None:
            command = action * self.effort
        else:
            # A zero residual is passed as None: τ + 0 would be the same τ, one array operation later.
            command = action * (self.residual_scale * self.effort) if action.any() else None
        ctrl, dt = self.controller, self.physics_dt
        k0 = self._step_count * self.frame_skip
        ticks = range(k0, k0 + self.frame_skip)
        applied = [self._tau_prev]
        rq, rqd, rqdd = self._ref_q, self._ref_qd, self._ref_qdd
        noisy = self.noisy
        if not noisy and self.drive_train is None:
            # The common case: the arm's own torque loop (Robot.torque_loop), most of an env step's time.
            if ctrl is None:
                def law(k, q, qd):
                    return command
            else:
                def law(k, q, qd):
                    return ctrl(JointState(q, qd, k * dt), JointReference(rq[k], rqd[k], rqdd[k]), command)
            self.robot.torque_loop(law, ticks, applied)
        else:
            self._stepwise_loop(ticks, command, applied, noisy)
        # A non-finite controller output shows here (and in the state below), not as a per-step check.
        tv, saturation = self._torque_log(applied)
        tau_prev = self._tau_prev
        unstable = not np.isfinite(tv)
        self._step_count += 1
        q, qd = self.robot.state()
        end = min(k0 + self.frame_skip, len(rq) - 1)
        unstable = unstable or self._diverged(q, qd)
        error = rq[end] - q
        if unstable:
            obs = self._last_obs.copy()
            terms = self.unstable_terms()
            error = np.where(np.isfinite(error), error, np.inf)
        else:
            obs = self._observation(q, qd, end)
            terms = self._reward(error, action)
        reward = self.total(terms)
        self._unstable = unstable
        truncated = unstable or self._step_count >= self.episode_steps
        info = {"tracking_error": error, **self.torque_info(tau_prev, tv, saturation), "time": self._step_count * self.control_dt,
                "unstable": unstable, **self.reward_info(terms), **controller_info(self.controller)}
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), False, truncated, info

    # -- helpers ---------------------------------------------------------------------------------
    def _stepwise_loop(self, ticks: range, command, log: list, noisy: bool) -> None:
        """The physics steps of an env step through state() and apply_torque (a drive train, or with `noisy` sensor
        noise or timing, torque noise, viscous friction: the controller then gets the measured state and the plant
        the disturbance); each clipped τ appended to `log`."""
        ctrl, n, dt, robot, physics_step = self.controller, self.n, self.physics_dt, self.robot, self.world.step
        rq, rqd, rqdd = self._ref_q, self._ref_qd, self._ref_qdd
        tau = None
        try:
            for k in ticks:
                q, qd = robot.state()
                if ctrl is None:
                    tau = command
                elif noisy:
                    q_m, qd_m = self._measured(q, qd)
                    tau = ctrl(JointState(q_m, qd_m, k * dt), JointReference(rq[k], rqd[k], rqdd[k]), command)
                else:
                    tau = ctrl(JointState(q, qd, k * dt), JointReference(rq[k], rqd[k], rqdd[k]), command)
                log.append(robot.apply_torque(tau, self._disturbance(qd)) if noisy else robot.apply_torque(tau))
                physics_step()
        except ValueError as exc:
            if tau is not None and np.shape(tau) != (n,):
                raise ValueError(f"the controller returned a torque of shape {np.shape(tau)}; expected ({n},)") from exc
            raise

    def _reward(self, error: np.ndarray, action: np.ndarray) -> dict:
        """The step's reward terms: error −error_weight · RMS(q̄ − q)/error_scale, action −action_weight · ‖a‖²/n."""
        return {"error": -self.error_weight * float(np.sqrt(error @ error / self.n)) / self.error_scale,
                "action": -(self.action_weight * float(action @ action) / self.n), "unstable": 0.0}

    def _started(self) -> bool:
        return self.trajectory is not None

    def _desired_pose(self):
        return self.plant_model.forward_kinematics(self._ref_q[min(self._step_count * self.frame_skip, len(self._ref_q) - 1)])

    def _ee_path(self, start: int, stop: int, count: int) -> np.ndarray:
        """The end effector's desired positions FK(q̄) at `count` physics samples from `start` to `stop`."""
        stop = min(stop, len(self._ref_q) - 1)
        return np.array([self.plant_model.forward_kinematics(self._ref_q[k])[0]
                         for k in np.linspace(start, stop, count).round().astype(int)])

    def _task_path(self):
        """Where q̄ takes the end effector in the next PATH_PREVIEW_SECONDS (the whole episode is a tangle)."""
        k = self._step_count * self.frame_skip
        return self._ee_path(k, k + int(round(PATH_PREVIEW_SECONDS / self.physics_dt)), PATH_MARKERS)

    def _task_extent(self):
        return self._ee_path(0, len(self._ref_q) - 1, 4 * PATH_MARKERS)

    def _observation(self, q, qd, k):
        qm, qdm = self._measured(q, qd)
        blocks = [qm, qdm, self._ref_q[k], self._ref_qd[k], self._ref_qdd[k], self._ref_q[k] - qm]
        if self.drive_train is not None:  # drive train (issue 21): the motor-side block
            blocks += self.drive_train.measurements(q, qd)
        obs = np.concatenate(blocks).astype(np.float32)
        self._last_obs = obs
        return obs


entry_point = registration_entry_point(JointTrackingEnv)
