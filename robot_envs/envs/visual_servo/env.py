"""robot_envs/VisualServo-v0: bring a planar target's image features to their desired positions (chapter 7 of the notes).

The env class: its documentation, arguments, reset, step, observation and info; its scene geometry, measurement,
motion and rendering are mixins of their own modules in this package."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from robot_envs.core.control import VISUAL_CONTROLLERS, VisualModel, VisualReference, make_controller
from robot_envs.envs.base import DIVERGENCE_SPEED_FACTOR, TaskEnv, check_action, check_numeric_arguments, registration_entry_point
from robot_envs.envs.drive_setup import make_drive
from robot_envs.envs.plant import make_plant
from robot_envs.model.kinematics import JointLimitGradient
from robot_envs.envs.visual_servo.geometry import SceneGeometry, twist_exp
from robot_envs.envs.visual_servo.measurement import Measurement
from robot_envs.envs.visual_servo.motion import INNER_OMEGA, Motion, saturate
from robot_envs.envs.visual_servo.observation import Observation
from robot_envs.envs.visual_servo.rendering import Rendering
from robot_envs.envs.visual_servo.tracking import TargetTracking, target_velocity_range
from robot_envs.sim import VisualFloor, VisualFrame, VisualTarget, World, WorldConfig
from robot_envs.sim.drive_params import check_kind
from robot_envs.sim.sensor_timing import TimedSensor, sensor_timings
from robot_envs.sim.world import display_available
from robot_envs.tasks.visual_task import (
    DEFAULT_DESIRED,
    DIFFICULTIES,
    DISC_RADIUS,
    EYE_TO_HAND_CAMERA,
    HAND_EYE,
    MOUNTS,
    PLATE,
    TARGET_COLOURS,
    perturbation,
    random_rotation_error,
    target_points,
    view_problem,
)
from robot_envs.vision import Intrinsics, inverse_pose, pose_matrix, pose_vector
from robot_envs.vision.pose import pose_from_points
from robot_envs.vision.projection import centred, project

FEATURES = ("image", "exact")
ACTUATIONS = ("servo", "look_and_move")
DEPTHS = ("estimated", "desired", "true")
#: How the controller gets ᶜ*T_t and Z*: taught (PnP of the desired pixels with the believed intrinsics) or exact.
GOALS = ("taught", "true")
RESIDUAL_MODES = ("absolute", "relative")
#: A start is drawn again until every point lies this many disc radii (in px) inside the image, at most this often.
START_MARGIN_RADII = 2.0
START_TRIES = 500


class VisualServoEnv(SceneGeometry, Measurement, Motion, Observation, Rendering, TargetTracking, TaskEnv):
    """
    ## Description
    A camera sees a planar target of `n_points` coloured discs; the task is to bring their image positions (the
    features) to where they are at a desired camera-to-target pose, as chapter 7 of the notes does it. Three mounts:
    `eye_in_hand` (the camera on the hand of a torque-controlled Franka Panda, the target on the floor),
    `eye_to_hand` (a fixed camera, the target on the hand; the arm can hide it), and `free` (a kinematic free-flying
    camera without an arm: the textbook scene of the visual-servoing literature). `controller=<name>` runs a baseline
    of `baselines/visual.py` once per camera frame (IBVS with the interaction matrix at the current or desired
    features or their mean, the notes' joint-space law, PBVS through OpenCV's planar PnP); the agent acts at the
    camera rate with a residual camera twist, so a zero action reproduces the baseline (tested).

    ## Schemes
    `actuation="servo"` (visual servoing): at every camera frame the features give a camera twist v_c = [v; ω]
    (camera frame), held for the frame; at every physics step (1 kHz) it is mapped to the joints by
    q̇_r = J_c⁺v_c + (I − J_c⁺J_c)q̇₀ (J_c the camera Jacobian of the controller's model, q̇₀ = k₀∇w(q) pushing the
    joints to mid-range, w the notes' joint-limit objective), integrated to q_r and tracked by an inner
    computed-torque loop τ = B(q)(K_P(q_r − q) + K_D(q̇_r − q̇)) + n(q, q̇) (ω = 20 rad/s, ζ = 1).
    `actuation="look_and_move"` (dynamic look-and-move): at every camera frame the twist integrated over the frame
    sets a camera-pose set-point, inverse kinematics turns it into a joint set-point, and the same joint loop moves
    there along a straight joint-space ramp within the frame. The free camera integrates the twist exactly (both
    schemes are the same for it). On a drive train (`drive="rigid"` or `"elastic"`, arm mounts only: the free camera
    is kinematic and refuses one) the inner loop is the arm's joint servo and knows its motors: τ = (B(q) +
    n²J_m)(K_P(q_r − q) + K_D(q̇_r − q̇)) + n(q, q̇) + n²D_m q̇ with q, q̇ the motor encoders q_m/n, q̇_m/n, and τ the
    motors' current reference τ/(n K) (docs/drive_train.md); the camera is on the links. Without the rotors in its
    model the servo's gains would fall by B/(B + n²J_m) on the wrist (docs/drive_train.md#in-the-env).
    The twist is scaled down, its direction kept, to `max_linear_speed` and
    `max_angular_speed`; `ibvs_joint` commands q̇ directly, scaled down alike so that the camera's twist J_c q̇ keeps
    those bounds and every joint its velocity limit.

    ## Measurement
    `features="image"`: the camera's RGB image (`resolution`, pinhole `focal_length` px, `principal_point`) is
    rendered by PyBullet's TINY renderer in a second client that holds only what the camera can see (the target,
    and for eye_to_hand the arm, which can hide it), and each disc is found as the sub-pixel centroid of its colour
    blob (`robot_envs.vision.detection`); a disc out of view, cut by the border or hidden is missing.
    `features="exact"`: the true projection of the disc centres, with visibility from the image bounds, the target's
    facing side and ray casts against the arm. The controller believes the intrinsics λ̂ = λ(1 + `focal_error`),
    ĉ = c + `principal_point_error`, and a hand–eye transform (eye_in_hand) or camera pose (eye_to_hand) off by
    `extrinsic_rotation_error` (deg) about, and `extrinsic_translation_error` (m) along, random directions drawn per
    episode (`info["calibration"]`). The goal is taught by showing, as a real cell teaches it: the desired features
    s* are the pixels the true camera sees at the desired pose, and with `goal="taught"` the desired pose ᶜ*T_t
    (PBVS's goal) and depths Z* (of L* and the depth's start) are what PnP of those pixels with the believed
    intrinsics gives (with 3 points the P3P solution nearest the true pose), so every law aims at the same taught
    view; `goal="true"` hands ᶜ*T_t and Z* over exactly instead (under calibration errors PBVS then servos its
    biased PnP to the true pose and stops off the taught pixels). The depth Ẑ the controller gets:
    `depth="estimated"` (from the pose PnP finds with the believed intrinsics; the last estimate while it cannot, Z*
    at the start), `"desired"` (Z* of each point), `"true"`.

    ## Frames
    Camera frame: z along the optical axis, x image-right, y image-down; pixel (u, v) = (c_x + λX/Z, c_y + λY/Z), the
    notes' x = u − c_x, y = v − c_y. Target frame t: the points on its z = 0 plane, its face towards +z_t; n = 4 points
    at the corners of a square of side `target_size` (others on the circle through them; colours red, green, blue,
    yellow, magenta, cyan, orange, purple). Poses in `reset` options are the camera's pose in the target frame as
    [t (m); θu (rad)]. The default desired pose: 0.5 m in front of the target's face, looking at its centre,
    x_c = x_t.

    ## Moving target
    `target_velocity` (m/s, world frame; eye_in_hand and free): a conveyor carries the target at v, one vector or a
    (low, high) pair drawn from per episode (`info["target_velocity"]`), passing its nominal place mid-episode
    (ʷT_t(t) = ʷT_t⁰ translated by v·(t − T/2), T = `episode_seconds`). The controller is not told v: it sees the
    features move. The desired pose stays relative to the target, so the task is to track it; the laws' lag
    under motion (≈ ṡ/λ, and ṡ × the camera's delay) is what `success_threshold` and `success_frames` judge.
    `gymnasium.make("robot_envs/VisualServo-hard-v0")` (key `visual_hard`; robot_envs.tasks.tiers.VISUAL_HARD) is
    the hard tier: a 3–6 cm/s conveyor, the camera 2 frames late with σ 0.5 px detection noise, calibration errors,
    the taught depth only, success a 2 px hold over 12 frames within 6 s (docs/benchmark.md: each cause's source).

    ## Action Space
    `Box(-1, 1, (6,), float32)`: a camera twist [v; ω] in the camera frame, v = a[:3] · `max_linear_speed`,
    ω = a[3:] · `max_angular_speed`; with a controller, the residual added to its twist, times `residual_scale`
    and, with `residual_gate` g > 0 (px), times min(1, ê/g), ê the RMS pixel error the camera measures (1 when no
    point is seen): a residual that vanishes at the goal, so a learned one cannot hold the camera off it.
    `residual_mode="relative"` sizes the residual by the baseline's own twist u_b (the controller's, without a
    residual; for `ibvs_joint` J_c q̇_b) instead of the bounds: r_i = a_i · `residual_scale` · u_b,i (· the gate), so
    each twist component is the baseline's times 1 + s·a_i, in [1 − s, 1 + s]: a gain schedule, which with s < 1
    can neither stop nor reverse a component of the baseline's motion (for IBVS with L̂ = L, z = L⁺e obeys
    ż = −λ(1 + s·a_i)z_i: every component decays, whatever the policy does; the twist bound only scales it).
    For eye_to_hand the twist is the camera's motion relative to the target: the hand moves the target by its
    opposite. NaN/inf raise; values beyond [-1, 1] are clipped.

    ## Observation Space
    `Box(-inf, inf, (6n + 2m,), float32)` (n points, m arm joints: 38 for the Panda and 4 points; 24 for free; 6n + 5m with a
    drive train):

    | block | size | meaning | unit |
    |---|---|---|---|
    | s | 2n | current features (x̂, ŷ)/λ̂ per point, centred with the believed ĉ; 0 where missing | – |
    | s* | 2n | desired features, the same way | – |
    | visible | n | 1 where the point is seen | – |
    | Ẑ | n | the depth estimate of each point | m |
    | q, q̇ | m, m | joint positions and velocities (none for free) | rad, rad/s |
    | s⁻ | 2n | with `obs_previous_features=True` only: s of the previous camera frame (at reset: s) | – |
    | q_m, q̇_m, i | m, m, m | with a drive train only: motor positions (n q with "rigid"), velocities and currents (end of the physics step); q, q̇ above are then the motor encoders q_m/n, q̇_m/n | rad, rad/s, A |

    With `obs_image=True`: `Dict(image=Box(0, 255, (H, W, 3), uint8), state=<the Box above>)`.

    ## Rewards
    r = −e_rms/`error_scale` − `lost_weight` · (points missing)/n − `action_weight` · ‖a‖²/6, e_rms the RMS pixel
    error of the visible points (true projections against the desired pixels), − `step_cost` (a price on time),
    + `progress_weight` · ln(max(e_rms⁻, 1)/max(e_rms, 1)) (the log error's fall over the step, e_rms⁻ the last
    step's: it telescopes to `progress_weight` · ln e_rms at the start over an episode that succeeds, and pays at once
    for a faster step), + `success_bonus` on the step that succeeds; −`lost_penalty` when every point is lost;
    −`unstable_penalty` on an unstable step.
    Each term is in `info` as `reward_<term>` (error, lost, action, step, success, progress, all_lost, unstable; 0 at reset) and the reward is their sum; `unstable`
    is −unstable_penalty on a step that diverges, where every other term is 0.

    ## Starting State
    The desired pose (default above; `options={"desired_camera_pose": [t; θu]}`) and a start drawn about it per seed
    within `difficulty`, in the desired camera frame: `"easy"` ±5 cm lateral, ±5 cm depth, ±15° about the optical
    axis, ±5° about the others; `"medium"` ±10 cm, ±15 cm, ±45°, ±15°; `"hard"` ±10 cm, ±15 cm, ±170°, ±15°. A start
    is drawn again until every point lies whole in the image (2 disc radii from the border) and, with an arm, until
    inverse kinematics reaches it 2 % of the range away from the joint limits (`info["start_draws"]`: how many
    draws it took). The Panda's last joint turns ±166°, so `"hard"` rolls on eye_in_hand are those its wrist allows.
    `options={"initial_camera_pose": [t; θu]}` sets the start exactly. The arm starts at rest.

    ## Episode End
    Terminated on success (`info["is_success"]`: every point visible and e_rms < `success_threshold` (1 px) on
    `success_frames` (1) consecutive camera frames) and when every point is lost
    (`info["all_features_lost"]`). Truncated after `episode_seconds`, or unstable (`info["unstable"]`; the
    observation stays finite).

    ## Info
    `feature_error_px` (e_rms, px; inf with no point visible), `n_visible`, `features_lost` (points missing now),
    `all_features_lost`, `is_success`, `camera_pose_error` ((m, rad): distance and rotation angle to the desired
    pose), `min_depth`, `max_depth` (m, the points' true depths), `pixels` (n × 2, measured, NaN where missing),
    `true_pixels`, `desired_pixels`, `camera_pose` ([t; θu] in the target frame), `camera_twist` (applied, camera
    frame), `calibration`, `target_velocity` (m/s, world frame: the conveyor's this episode), `time`, `unstable`,
    `controller` (its diagnostics).

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | `mount` | `"eye_in_hand"` | `"eye_in_hand"`, `"eye_to_hand"` or `"free"` |
    | `controller` | `None` | `ibvs`, `ibvs_desired`, `ibvs_mean`, `ibvs_joint` (needs an arm), `pbvs`, a class, or a controller object |
    | `controller_kwargs` | `None` | the controller's gains and options (unknown keys raise) |
    | `features` | `"image"` | `"image"` or `"exact"` |
    | `actuation` | `"servo"` | `"servo"` or `"look_and_move"` |
    | `difficulty` | `"medium"` | `"easy"`, `"medium"` or `"hard"` |
    | `n_points` | `4` | 3 to 8 |
    | `target_size` | `0.15` | the square's side (m) |
    | `focal_length` | `128.0` | λ (px) |
    | `principal_point` | `None` | (c_x, c_y) (px); None: the image centre |
    | `resolution` | `(128, 128)` | (width, height) (px) |
    | `camera_fps` | `25.0` | camera frames (and agent steps) per second |
    | `depth` | `"estimated"` | `"estimated"`, `"desired"` or `"true"` |
    | `goal` | `"taught"` | ᶜ*T_t and Z*: `"taught"` (PnP of the taught pixels with the believed intrinsics) or `"true"` (exact) |
    | `focal_error` | `0.0` | relative error of the believed focal length |
    | `principal_point_error` | `0.0` | error of the believed principal point (px; a number for both axes or (du, dv)) |
    | `extrinsic_rotation_error` | `0.0` | hand–eye (eye_in_hand) or camera-pose (eye_to_hand) rotation error (deg) |
    | `extrinsic_translation_error` | `0.0` | the same, translation (m) |
    | `obs_image` | `False` | add the RGB image to the observation (a Dict) |
    | `obs_previous_features` | `False` | add s⁻, the previous frame's features, to the observation (the target's motion seen over two frames) |
    | `target_velocity` | `(0, 0, 0)` | the target's world-frame velocity (m/s; a conveyor): 3 numbers, or a (low, high) pair drawn from per episode; not on eye_to_hand |
    | `success_threshold` | `1.0` | success: the RMS pixel error below this (px) … |
    | `success_frames` | `1` | … on this many consecutive camera frames |
    | `robot` | `"panda"` | the arm of eye_in_hand and eye_to_hand |
    | `max_linear_speed`, `max_angular_speed` | `0.25`, `1.0` | the twist's bounds (m/s, rad/s) and the action's scale |
    | `residual_scale` | `0.2` | the residual's range as a fraction of the bounds |
    | `residual_gate` | `0.0` | g (px): the residual is scaled by min(1, ê/g), ê the measured RMS pixel error; 0: no gate |
    | `residual_mode` | `"absolute"` | the residual's size: `"absolute"` (× the bounds) or `"relative"` (× the baseline's twist, component by component) |
    | `null_space_gain` | `10.0` | k₀ of q̇₀ = k₀∇w(q) |
    | `episode_seconds` | `10.0` | episode length (s) |
    | `physics_dt` | `0.001` | physics step (s) |
    | `error_scale` | `10.0` | reward: the pixel error that costs 1 per step |
    | `lost_weight`, `lost_penalty` | `1.0`, `100.0` | reward: per missing fraction; when all are lost |
    | `action_weight` | `1e-3` | reward: weight of ‖a‖²/6 |
    | `success_bonus` | `0.0` | reward on the step that succeeds |
    | `step_cost` | `0.0` | reward: the cost of every step (a price on the frames to converge) |
    | `progress_weight` | `0.0` | reward: the weight of the log pixel error's fall over the step |
    | `unstable_penalty` | `100.0` | the reward of an unstable step is −`unstable_penalty` |
    | `sensor_timing` | `None` | the camera's timing (`robot_envs.sim.sensor_timing.SensorTiming`, ticks and samples in camera frames): `{"camera": {"delay": 1, "noise_std": 0.5}}` — the detected pixels (px) and visibility arrive `delay` frames late, sampled every `period` frames, with `noise_std` px of detection noise and a bias per episode; the depth estimate and the controller use the timed pixels, the reward and info the true ones |
    | `render_mode` | `None` | `None`, `"rgb_array"` (480×360: the scene with the camera's image inset ×1.5, the desired features as black crosses), `"human"` |
    | `drive` | `"direct"` | `"direct"` (joint torque on the links), `"rigid"` or `"elastic"`: a DC motor, current loop and reduction per joint (docs/drive_train.md); the inner joint loop's torque becomes the motor's current reference τ/(n K), its model gains the rotors' n²J_m and n²D_m; arm mounts only |
    | `drive_params` | `None` | per-joint drive overrides, as JointTracking's (`robot_envs.sim.drive_params.OVERRIDE_KEYS`) |

    ## Version History
    v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"] + (["human"] if display_available() else []), "render_fps": 25}

    #: The sensors whose timing `sensor_timing` may set.
    sensors = {"camera": "the detected pixels (u, v; px) and the visibility of each point, each camera frame"}
    reset_options = {"initial_camera_pose": "ᵗT_c at the start, [t (m); θu (rad)], in place of a draw",
                     "desired_camera_pose": "the desired ᵗT_c, [t (m); θu (rad)], in place of the default"}
    reward_terms = ("error", "lost", "action", "step", "success", "progress", "all_lost", "unstable")

    def __init__(
        self,
        mount: str = "eye_in_hand",
        controller=None,
        controller_kwargs: dict | None = None,
        features: str = "image",
        actuation: str = "servo",
        difficulty: str = "medium",
        n_points: int = 4,
        target_size: float = 0.15,
        focal_length: float = 128.0,
        principal_point=None,
        resolution=(128, 128),
        camera_fps: float = 25.0,
        depth: str = "estimated",
        goal: str = "taught",
        focal_error: float = 0.0,
        principal_point_error=0.0,
        extrinsic_rotation_error: float = 0.0,
        extrinsic_translation_error: float = 0.0,
        obs_image: bool = False,
        robot: str = "panda",
        max_linear_speed: float = 0.25,
        max_angular_speed: float = 1.0,
        residual_scale: float = 0.2,
        residual_gate: float = 0.0,
        residual_mode: str = "absolute",
        null_space_gain: float = 10.0,
        episode_seconds: float = 10.0,
        physics_dt: float = 1e-3,
        error_scale: float = 10.0,
        lost_weight: float = 1.0,
        lost_penalty: float = 100.0,
        action_weight: float = 1e-3,
        success_bonus: float = 0.0,
        step_cost: float = 0.0,
        progress_weight: float = 0.0,
        unstable_penalty: float = 100.0,
        sensor_timing: dict | None = None,
        target_velocity=(0.0, 0.0, 0.0),
        success_threshold: float = 1.0,
        success_frames: int = 1,
        obs_previous_features: bool = False,
        render_mode: str | None = None,
        drive: str = "direct",
        drive_params=None,
    ):
        check_numeric_arguments(VisualServoEnv.__init__, dict(locals()))
        check_kind(drive)
        if mount == "free" and drive != "direct":
            raise ValueError(f"drive={drive!r} needs an arm: the free camera is kinematic, it has no joints, motors or "
                             "torques; use mount 'eye_in_hand' or 'eye_to_hand', or drive='direct'")
        for name, value, choices in (("mount", mount, MOUNTS), ("features", features, FEATURES),
                                     ("actuation", actuation, ACTUATIONS), ("difficulty", difficulty, tuple(DIFFICULTIES)),
                                     ("depth", depth, DEPTHS), ("goal", goal, GOALS), ("residual_mode", residual_mode, RESIDUAL_MODES)):
            if value not in choices:
                raise ValueError(f"unknown {name} {value!r}; choose one of: {', '.join(choices)}")
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"unknown render_mode {render_mode!r}; choose one of: None, 'rgb_array', 'human'")
        for name, value in (("max_linear_speed", max_linear_speed), ("max_angular_speed", max_angular_speed),
                            ("camera_fps", camera_fps), ("physics_dt", physics_dt), ("error_scale", error_scale),
                            ("success_threshold", success_threshold), ("success_frames", success_frames)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        for name, value in (("residual_scale", residual_scale), ("residual_gate", residual_gate),
                            ("success_bonus", success_bonus), ("step_cost", step_cost),
                            ("progress_weight", progress_weight), ("null_space_gain", null_space_gain),
                            ("extrinsic_rotation_error", extrinsic_rotation_error),
                            ("extrinsic_translation_error", extrinsic_translation_error), ("lost_weight", lost_weight),
                            ("lost_penalty", lost_penalty), ("action_weight", action_weight),
                            ("unstable_penalty", unstable_penalty)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        frame_skip = 1.0 / (camera_fps * physics_dt)
        if abs(frame_skip - round(frame_skip)) > 1e-6 or round(frame_skip) < 1:
            raise ValueError(f"1/camera_fps ({1 / camera_fps} s) must be a positive multiple of physics_dt ({physics_dt} s)")
        if not episode_seconds * camera_fps >= 1:
            raise ValueError(f"episode_seconds must be at least one camera frame, got {episode_seconds}")
        if mount == "free" and (extrinsic_rotation_error or extrinsic_translation_error):
            raise ValueError("extrinsic errors need an arm: the free camera has no hand–eye transform; use mount "
                             "'eye_in_hand' or 'eye_to_hand', or set extrinsic_rotation_error = extrinsic_translation_error = 0")
        size = tuple(resolution) if np.ndim(resolution) == 1 else ()
        if len(size) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 8 for v in size):
            raise ValueError(f"resolution must be (width, height), two integers >= 8 px, got {resolution!r}")
        width, height = size
        centre = (width / 2.0, height / 2.0) if principal_point is None else tuple(map(float, principal_point))
        self.intrinsics = Intrinsics(float(focal_length), centre, int(width), int(height))
        self.believed_intrinsics = self.intrinsics.with_errors(focal_error, principal_point_error)
        self.points = target_points(n_points, target_size)
        self.n_points, self.target_size = int(n_points), float(target_size)
        self.colours = TARGET_COLOURS[: self.n_points]
        self.disc_radius = DISC_RADIUS * self.target_size
        self.mount, self.features, self.actuation, self.difficulty, self.depth_mode = mount, features, actuation, difficulty, depth
        self._drive_args = (drive, drive_params)
        self.goal = goal
        self.sensor_timing = sensor_timings(sensor_timing, self.sensors)
        timing = self.sensor_timing.get("camera")
        self._camera_timing = None if timing is None or timing.identity else timing
        self.rotation_error, self.translation_error = np.radians(extrinsic_rotation_error), float(extrinsic_translation_error)
        self.obs_image, self.obs_previous = bool(obs_image), bool(obs_previous_features)
        self._target_motion = target_velocity_range(target_velocity, mount)
        self.success_threshold, self.success_frames = float(success_threshold), int(success_frames)
        self._T_wt = self._nominal_target()
        self.v_max, self.w_max = float(max_linear_speed), float(max_angular_speed)
        self.residual_scale, self.k0 = float(residual_scale), float(null_space_gain)
        self.residual_gate, self.success_bonus, self.step_cost = float(residual_gate), float(success_bonus), float(step_cost)
        self.residual_mode, self.progress_weight = residual_mode, float(progress_weight)
        self.physics_dt, self.frame_skip = float(physics_dt), int(round(frame_skip))
        self.control_dt = self.frame_skip * self.physics_dt
        self.episode_steps = int(round(episode_seconds * camera_fps))
        self.error_scale, self.lost_weight, self.lost_penalty = float(error_scale), float(lost_weight), float(lost_penalty)
        self.action_weight, self.unstable_penalty = float(action_weight), float(unstable_penalty)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": camera_fps}
        self.world = self.robot = self.model = None
        self.scene = None
        try:
            self._build(robot, render_mode)
            limits = (None, None) if self.robot is None else (self.model.lower, self.model.upper)
            self.visual_model = VisualModel(self.believed_intrinsics, self.points.copy(), *limits)
            if controller is None and controller_kwargs:
                raise ValueError("controller_kwargs given without a controller")
            self.controller = None if controller is None else make_controller(
                controller, self.visual_model, self.control_dt, registry=VISUAL_CONTROLLERS, **(controller_kwargs or {}))
            space = getattr(self.controller, "command_space", "camera_twist")
            if space not in ("camera_twist", "joint_velocity"):
                raise ValueError(f"controller command_space must be 'camera_twist' or 'joint_velocity', got {space!r}")
            if space == "joint_velocity" and self.robot is None:
                raise ValueError("this controller commands joint velocities (ibvs_joint): it needs an arm; use mount "
                                 "'eye_in_hand' or 'eye_to_hand'")
            self.command_space = space
        except Exception:
            self.close()
            raise
        n, m = self.n_points, self.dof
        self._twist_scale = np.array([self.v_max] * 3 + [self.w_max] * 3)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)
        drive_block = 0 if self.drive_train is None else 3 * m  # drive train (issue 21): (q_m, q̇_m, i) appended
        state_space = spaces.Box(-np.inf, np.inf, shape=(6 * n + 2 * m + 2 * n * self.obs_previous + drive_block,), dtype=np.float32)
        if self.obs_image:
            image = spaces.Box(0, 255, shape=(self.intrinsics.height, self.intrinsics.width, 3), dtype=np.uint8)
            self.observation_space = spaces.Dict({"image": image, "state": state_space})
        else:
            self.observation_space = state_space
        self._T_tc = None
        self._step_count = 0

    # -- construction --------------------------------------------------------------------------------
    def _build(self, robot: str, render_mode) -> None:
        """The physics world and arm (arm mounts; the free camera gets a world only to be rendered), the camera's own
        scene (image features or obs_image), and the rendered view's bodies."""
        arm = self.mount != "free"
        if arm or render_mode is not None:
            self.world = World(WorldConfig(dt=self.physics_dt), render_mode=render_mode)
        if arm:
            plant = make_plant(self.world, robot)
            self.robot, self.model, self.plant_model = plant.robot, plant.model, plant.plant_model
            #: drive train (issue 21): None for "direct"; else attached to self.robot (robot_envs.envs.drive_setup)
            self.drive_train = make_drive(*self._drive_args, plant.robot, plant.plant_model, self.physics_dt)
            self.dof = self.robot.dof
            self._vmax_joint = np.where(np.isfinite(self.robot.limits.velocity), self.robot.limits.velocity, np.inf)
            self._vel_bound = DIVERGENCE_SPEED_FACTOR * self.robot.limits.velocity
            self._kp, self._kd = INNER_OMEGA**2, 2.0 * INNER_OMEGA
            #: The inner loop's null-space gradient of the joint-limit objective, its constant parts built once.
            self._limit_gradient = JointLimitGradient(self.model.lower, self.model.upper)
            self._q_desired_seed = self.model.home.copy()
        else:
            self.dof, self.drive_train = 0, None
        if self.features == "image" or self.obs_image:
            self._make_scene()
        self._view = None
        if render_mode is not None:
            self._view = {"floor": VisualFloor(self.world), "camera": VisualFrame(self.world, 0.08, 0.006),
                          "target": VisualTarget(self.world, self.points, self.colours, self.disc_radius, PLATE * self.target_size)}
        if self.world is not None:
            self._initial_state = self.world.save_state()

    # -- reset ----------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._check_open()
        super().reset(seed=seed)
        rng = self.np_random
        options = self._check_reset_options(options)
        desired = DEFAULT_DESIRED if "desired_camera_pose" not in options else self._pose_option(options, "desired_camera_pose")
        problem = view_problem(desired, self.points, self.intrinsics, margin=0.0)
        if problem:
            raise ValueError(f"desired_camera_pose: {problem}; the desired pose must see every target point")
        self._desired = desired
        # Calibration errors of this episode (random directions, the given sizes).
        error = random_rotation_error(rng, self.rotation_error, self.translation_error)
        self._hand_eye_hat = HAND_EYE @ error
        self._camera_hat = EYE_TO_HAND_CAMERA @ error
        self._calibration = {"focal_length": self.believed_intrinsics.focal_length,
                             "principal_point": self.believed_intrinsics.principal_point, "extrinsic_error": pose_vector(error)}
        self._draw_target_motion(rng)
        if self.world is not None:
            self.world.restore_state(self._initial_state)
        q_desired = None
        if self.robot is not None:
            q_desired = self._reach(desired, self._q_desired_seed)
            if q_desired is None:
                raise ValueError("desired_camera_pose: the arm cannot reach it (inverse kinematics failed or ends at a joint limit)")
        draws = 1
        if "initial_camera_pose" in options:
            T_tc = self._pose_option(options, "initial_camera_pose")
            problem = view_problem(T_tc, self.points, self.intrinsics, margin=-np.inf)
            if problem:
                raise ValueError(f"initial_camera_pose: {problem}")
            q0 = None if self.robot is None else self._reach(T_tc, q_desired)
            if self.robot is not None and q0 is None:
                raise ValueError("initial_camera_pose: the arm cannot reach it (inverse kinematics failed or ends at a joint limit)")
        else:
            margin = START_MARGIN_RADII * self.intrinsics.focal_length * self.disc_radius / DEFAULT_DESIRED[2, 3]
            for draws in range(1, START_TRIES + 1):
                T_tc = desired @ perturbation(rng, DIFFICULTIES[self.difficulty])
                if view_problem(T_tc, self.points, self.intrinsics, margin) is not None:
                    continue
                q0 = None if self.robot is None else self._reach(T_tc, q_desired)
                if self.robot is None or q0 is not None:
                    break
            else:
                raise RuntimeError(f"no start found in {START_TRIES} draws for difficulty {self.difficulty!r}")
        self._start_draws = draws
        if self.robot is not None:
            self.robot.set_state(q0, np.zeros(self.dof))
            self._q_r, self._qd_r = q0.copy(), np.zeros(self.dof)
            T_wc, T_wt = self._world_poses(q0)
            T_tc = inverse_pose(T_wt) @ T_wc
        self._T_tc = T_tc
        # Taught by showing: the true camera's pixels at the desired pose; the controller centres them with its ĉ, and
        # (goal="taught") takes ᶜ*T_t and Z* from their PnP with its believed intrinsics.
        P_desired = self._camera_points(inverse_pose(desired))
        self._desired_pixels = project(P_desired, self.intrinsics)
        T_cdt = inverse_pose(desired)
        if self.goal == "taught":
            T_cdt, ok = pose_from_points(self._desired_pixels, self.points, self.believed_intrinsics, guess=T_cdt)
            if not ok:
                raise ValueError("desired_camera_pose: PnP of the taught pixels with the believed intrinsics failed; "
                                 "use another desired pose or goal='true'")
        self._desired_depth = self._camera_points(T_cdt)[:, 2]
        self.reference = VisualReference(centred(self._desired_pixels, self.believed_intrinsics), self._desired_depth.copy(), T_cdt)
        self._depth_estimate = self._desired_depth.copy()
        if self.controller is not None:
            self.controller.reset()
        self._step_count, self._unstable, self._done = 0, False, False
        self._twist = np.zeros(6)
        self._camera_sensor = None if self._camera_timing is None else TimedSensor(self._camera_timing)
        self._hold, self._previous_features = 0, None
        self._measure()
        obs, info = self._observe(), {**self._info(), **self.zero_reward_info()}
        self._last_obs = obs
        self._last_rms = info["feature_error_px"]
        return obs, info

    def _pose_option(self, options: dict, name: str) -> np.ndarray:
        value = np.asarray(options[name], dtype=float)
        if value.shape != (6,) or not np.all(np.isfinite(value)):
            raise ValueError(f"{name} must be 6 finite numbers [t (m); θu (rad)]: the camera's pose in the target frame, got {options[name]!r}")
        return pose_matrix(value[:3], value[3:])

    # -- step -------------------------------------------------------------------------------------------
    def step(self, action):
        self._check_open()
        if self._T_tc is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (terminated or truncated); call reset() before step()")
        action = check_action(action, self.action_space.shape)
        ctrl = self.controller
        if ctrl is None:
            command, space = action * self._twist_scale, "camera_twist"
        else:
            command, space = self._residual_command(ctrl, action), self.command_space
        if space == "camera_twist":
            command = saturate(command, self.v_max, self.w_max)
            self._twist = command
        else:
            # The same bounds as a twist's (the camera's motion J_c q̇), and the joints' velocity limits.
            twist = self._state.camera_jacobian @ command
            scale = max(1.0, float(np.max(np.abs(command) / self._vmax_joint)),
                        np.linalg.norm(twist[:3]) / self.v_max, np.linalg.norm(twist[3:]) / self.w_max)
            command = command / scale
            self._twist = twist / scale
        unstable = False
        if self.robot is None:
            self._T_tc = self._T_tc @ twist_exp(command * self.control_dt)
        else:
            unstable = self._move_arm(command, space)
        self._step_count += 1
        self._advance_target()
        if unstable:
            self._unstable = self._done = True
            terms = self.unstable_terms()
            info = {**self._info(), "unstable": True, **self.reward_info(terms)}
            return self._last_obs.copy(), self.total(terms), False, True, info
        rms_before = self._last_rms
        self._measure()
        obs, info = self._observe(), self._info()
        self._last_obs, self._last_rms = obs, info["feature_error_px"]
        n_lost = self.n_points - info["n_visible"]
        terminated = info["is_success"] or info["all_features_lost"]
        terms = self._reward(info, action, n_lost, rms_before)
        reward = self.total(terms)
        info.update(self.reward_info(terms))
        truncated = self._step_count >= self.episode_steps
        self._done = terminated or truncated
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), bool(terminated), bool(truncated), info

    def _reward(self, info: dict, action: np.ndarray, n_lost: int, rms_before: float) -> dict:
        """The step's reward terms: error −e_rms/error_scale, lost −lost_weight·(points lost)/n, action
        −action_weight·‖a‖²/6, step −step_cost, success +success_bonus, progress progress_weight·ln(ê₋/ê) (ê clipped
        below at 1 px); all_lost −lost_penalty in place of every other term when every point is lost."""
        terms = dict.fromkeys(self.reward_terms, 0.0)
        if info["all_features_lost"]:
            terms["all_lost"] = -self.lost_penalty
            return terms
        rms = info["feature_error_px"]
        terms.update(error=-rms / self.error_scale, lost=-(self.lost_weight * n_lost / self.n_points),
                     action=-(self.action_weight * float(action @ action) / 6), step=-self.step_cost,
                     success=self.success_bonus * info["is_success"])
        if self.progress_weight and np.isfinite(rms_before):
            terms["progress"] = self.progress_weight * np.log(max(rms_before, 1.0) / max(rms, 1.0))
        return terms

    # -- rendering, lifetime ---------------------------------------------------------------------------
    def _check_open(self) -> None:
        if getattr(self, "_closed", False):
            raise RuntimeError("this VisualServoEnv is closed (close() released its simulator); make a new env")

    def close(self):
        if getattr(self, "scene", None) is not None:
            self.scene.close()
            self.scene = None
        if getattr(self, "world", None) is not None:
            self.world.close()
            self.world = None
        self._closed = True


entry_point = registration_entry_point(VisualServoEnv)
