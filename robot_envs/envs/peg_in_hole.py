"""robot_envs/PegInHole-v0: insert a peg held by the arm into a hole at industrial clearance (chapter 6 of the notes)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from gymnasium import spaces

from robot_envs.core.control import INTERACTION_CONTROLLERS, InteractionReference, InteractionState, build_config, make_controller
from robot_envs.core.urdf import FT_JOINT, PEG_LINK, PegSpec, RCCSpec
from robot_envs.envs.base import ArmEnv, arm_arguments, check_numeric_arguments, registration_entry_point
from robot_envs.envs.drive_setup import make_drive, unmodelled_torque
from robot_envs.envs.peg_observation import BLOCK_SIDE, START_HEIGHT, PegObservation, _yaw_frame
from robot_envs.envs.plant import PegTool, make_plant
from robot_envs.sim import PEG_WORLD, Camera, HoleBlock
from robot_envs.sim.hole import FRICTION
from robot_envs.sim.sensor_timing import TimedSensor
from robot_envs.sim.sensors import MOMENT_NOISE_ARM, ForceTorqueSensor
from robot_envs.tasks.insertion import TASKS, InsertionStrategy, peg_down_rotation, strategy_config

COMPLIANCES = ("rigid", "rcc")
PEGS = ("square",)
#: The true hole's mouth centre before the per-seed spread (m, world); the block's outer side: BLOCK_SIDE (m).
HOLE_NOMINAL = np.array([0.5, 0.0, 0.25])
#: The residual's range at residual_scale = 1: Δx, Δy (m), Δz (m), Δyaw (rad), in the estimated hole frame.
RESIDUAL_RANGE = np.array([3e-3, 3e-3, 5e-3, np.radians(3.0)])
#: Without a controller, the action is the set-point itself (estimated hole frame): x, y ∈ ±5 cm, z from
#: −(depth + 1 cm) to +9 cm above the mouth (affine in the action), yaw ±10°; the set-point moves toward it at
#: most this fast (m/s).
SETPOINT_RANGE_XY = 0.05
SETPOINT_SPEED = 0.1
SETPOINT_YAW = np.radians(10.0)
#: action_gains: the stiffness scale of each group (lateral x/y, axial z, rotation) is GAIN_RANGE ** a, a ∈ [-1, 1].
GAIN_RANGE = 4.0
#: The contact force of the metrics and of the force limit is averaged over this many physics steps (5 ms): PyBullet's
#: contacts are rigid, so an impact delivers its impulse in one step, a spike set by the time step rather than by a
#: material (a 0.14 N·s tap reads 137 N for 1 ms); a real contact's compliance spreads it over milliseconds.
#: info["max_impulse_force"] keeps the one-step peak.
FORCE_WINDOW = 5
#: The start: the peg tip START_HEIGHT above the estimated mouth (m), plus U(±START_SPREAD) per axis.
START_SPREAD = 0.01


class PegInHoleEnv(PegObservation, ArmEnv):
    """
    ## Description
    A torque-controlled arm (Franka Panda by default) holds a square peg (a link fixed to the hand, known to the
    controller's model) and inserts it into a square hole in a fixed block at industrial clearance (0.1–0.5 mm in
    all). The hole's true pose is random per seed; the controller and the policy know it only through an
    estimate (`hole_position_noise`, `hole_yaw_noise`). A 6-axis force/torque sensor between hand and peg reports
    the contact wrench. `controller=<name>` runs an interaction controller of chapter 6 of the notes (impedance,
    admittance, hybrid force/position, explicit and implicit force control, or stiff position control) at every
    physics step (1 kHz) under the insertion strategy of `robot_envs.tasks.insertion` (approach → descend → spiral search
    under force control → insert → done); the agent acts at 20 Hz with a bounded residual on the strategy's
    set-point, so a zero action reproduces the baseline (tested against a plain loop). `task="press"`: press the
    peg on the block's top face and hold `force_setpoint` N, so force regulation is measurable in the env itself.

    ## Scene
    The block (side 10 cm, friction μ = 0.3) stands on a table; its square hole of side `peg_size + clearance` and
    depth `depth` has a 45° `chamfer` (1 mm by default; 0: none) on its top edges. Without a chamfer the walls are
    four boxes; with one, four convex prisms whose section is the chamfered wall (`robot_envs.sim.hole`); either way
    the hole's faces are where the clearance puts them (tested to 0.1 µm). Two roundings come from Bullet's collision
    margins: the prisms' edges are rounded by 0.1 mm, and the peg's edges by 1 mm — PyBullet's margin for a URDF
    link, which it does not let one change (the peg's faces are exact). Contact settings
    (`robot_envs.sim.PEG_WORLD`: contact ERP 0.5, contact slop 1 µm) keep interpenetration to a few µm
    (`info["penetration"]`). `compliance="rcc"` mounts the peg on a remote-centre-compliance device (lateral and tilt
    joints with springs and dampers, `robot_envs.core.urdf.RCCSpec`: 2000 N/m and 20 N·m/rad, the compliance centre at
    the peg tip) that the controller's model does not know: it believes the peg rigid, as a controller behind a
    passive RCC does.

    ## Strategy
    `robot_envs.tasks.insertion` (the same for every controller, `strategy_kwargs` to change it), decided at the agent
    rate from the estimated hole, the tip's kinematics and the F/T reading: **approach** to 5 mm above the estimated
    mouth at 0.1 m/s; **descend** at 5 mm/s until the peg pushes with more than 3 N (or its tip is 0.5 mm below the
    mouth: straight to insert); **search**: an Archimedean spiral about the estimated centre at 1 cm/s, pitch 0.8 ×
    (clearance + 2 chamfer) so that its rings pass within the hole's capture width, pressing 8 N (Σ selects z);
    **insert** when the tip is 0.5 mm below the mouth: the set-point follows the tip laterally and in yaw (the
    chamfer and the walls centre and turn the peg against no spring), leads it down by 2 mm at most at 2 cm/s, and
    pushes 10 N while the hole resists; **done** at the depth. `task="press"`: approach above a point 3 cm off the
    hole's axis, descend, then **press**: hold `force_setpoint` along the normal. `strategy` names a preset of
    `robot_envs.tasks.insertion.STRATEGIES` under `strategy_kwargs`: `"legacy"` (the default, the strategy above, that
    of every published table) or `"twist"`: the same phases with the peg turned by 1° about its axis until the insert
    phase frees its yaw, so that it crosses the chamfer turning instead of meeting the chamfer's foot aligned, where
    the legacy strategy jams with an exact estimate at 0.1–0.2 mm (`robot_envs.tasks.insertion`; the hard tier's
    strategy; figures in the [benchmark](benchmark.md#peginhole)).

    ## Force sensing
    The F/T sensor on the fixed joint between hand and peg reads the peg's load plus γ; its driver
    (`robot_envs.sim.sensors.ForceTorqueSensor`) subtracts the peg's weight and inertia predicted by the model at the
    measured q, q̇ and at the last physics step's q̈ (of the true velocities: a driver's filtered estimate), adds Gaussian noise (`ft_noise_std` N per force axis, × 0.01 m
    per moment axis), low-passes it (first order, `ft_cutoff_hz`), and reports γ about the peg tip, world axes,
    one physics step late (a reading belongs to the step that made it). The controller gets it every physics step.

    ## Frames
    The hole frame H: origin at the centre of the hole's mouth, z up (the insertion direction is −z), turned by the
    hole's yaw. The peg-tip frame: at the centre of the peg's lower face, z along the peg pointing out of it. Wrenches
    are the notes' γ = [f; μ], the wrench the peg exerts on the environment (pushing down on the block: f_z < 0),
    moment about the peg tip.

    ## Action Space
    With a controller: `Box(-1, 1, (4,), float32)` (7 with `action_gains=True`): the residual on the strategy's
    set-point in the estimated hole frame, Δx, Δy = a · 3 mm, Δz = a · 5 mm, Δyaw = a · 3°, each times
    `residual_scale`; with `action_gains=True` three more scale the controller's stiffness (lateral x/y, axial z,
    rotation) by 4^a (variable impedance). A residual is an offset of the set-point, not an increment: it holds
    while the action does; it moves the set-point continuously over the step. Without a controller: the action
    is the set-point of the default `impedance` controller (no strategy): x, y = a · 5 cm, z from −(depth + 1 cm)
    to +9 cm above the mouth (approached at ≤ 0.1 m/s), yaw = a · 10° (set at each step). NaN/inf raise; values
    beyond [-1, 1] are clipped.

    ## Observation Space
    `Box(-inf, inf, (30 + 2n,), float32)` (44 for 7 joints; 30 + 5n with a drive train, below), estimated-hole-frame
    quantities unless stated:

    | block | size | meaning | unit |
    |---|---|---|---|
    | p_tip | 3 | peg-tip position relative to the estimated mouth | m |
    | e_R | 3 | orientation error of the tip: the axis-angle of Rₕ Rᵀ (desired times actual transposed, as the laws' e_O), Rₕ the peg-down orientation of the estimated yaw, R the tip's | rad |
    | v_tip | 6 | peg-tip twist [ṗ; ω] | m/s, rad/s |
    | hole | 5 | estimated mouth position (world), cos and sin of the estimated yaw | m, – |
    | γ | 6 | compensated, filtered F/T reading [f; μ] (moment about the tip) | N, N·m |
    | depth | 1 | insertion depth estimate from kinematics: estimated mouth height − tip height | m |
    | phase | 6 | one-hot of the strategy's phase (approach, descend, search, insert, done, press); zeros without a controller | – |
    | q, q̇ | n, n | measured joint positions and velocities | rad, rad/s |

    With a drive train on (`drive="rigid"` or `"elastic"`) three blocks of n follow, the motor-side sensors
    (robot_envs.sim.drive; shape 30 + 5n):

    | block | size | meaning | unit |
    |---|---|---|---|
    | q_m | n | motor positions (n_r q with "rigid") | rad |
    | q̇_m | n | motor velocities | rad/s |
    | i | n | motor currents (end of the physics step) | A |

    and q, q̇ are the motor encoders seen from the joint, q_m/n_r and q̇_m/n_r (the links' q, q̇ with "rigid"; n_r the gear reduction, the notes'
    n_i, n the number of joints): the
    controller, the strategy's kinematics, the F/T driver's compensation and every tip block above are computed from
    them; the reward and `info` use the links' true state.

    ## Rewards
    r = −‖p_tip − p_goal‖ / distance_scale − force_weight · (peak contact force of the step / force_limit)² −
    action_weight · ‖a‖²/dim, + success_bonus on success; −force_limit_penalty when the force limit ends the
    episode; −unstable_penalty on an unstable step. p_goal is the true hole's axis at 90 % of the depth (task
    "press": the press point on the top face). Reward and `info` use the true state and hole.
    Each term is in `info` as `reward_<term>` (distance, force, action, success, force_limit, unstable; 0 at reset) and the reward is their sum; `unstable`
    is −unstable_penalty on a step that diverges, where every other term is 0.

    ## Starting State
    The true hole: mouth centre at (0.5, 0, 0.25) m + U(±`hole_spread`) per horizontal axis, yaw U(±30°). The
    estimate: the true pose + N(0, hole_position_noise²) per horizontal axis and N(0, hole_yaw_noise²) in yaw. The
    arm starts at rest with the peg tip 5 cm above the estimated mouth + U(±1 cm) per axis, pointing down, turned to
    the estimated yaw (inverse kinematics from the robot's home posture). `reset(options={"hole_error": (dx, dy,
    dyaw)})` sets the estimate's error exactly (m, m, rad). With `grasp_noise` σ (m) or `grasp_yaw_noise` σ (rad) the
    peg sits in the hand off its nominal grasp by N(0, σ²) along the flange's x and y and in yaw
    (`info["grasp_error"]`), unknown to the controller's model (whose peg stays at the nominal grasp): the arm is
    reloaded with that grasp at each reset (about 0.1 s more per reset); `grasp_tilt_noise` σ (rad) tilts it too, by
    N(0, σ²) about the flange's x and y (`info["grasp_tilt"]`). Further unknowns of a real cell, each drawn only when
    its knob is set, after every other draw (so the default episodes stay as they were): `hole_tilt_noise` σ (rad)
    tilts the true hole by N(0, σ²) about its frame's x then y (`info["hole_tilt"]`; the estimate stays level, and
    success is judged in the tilted hole), `friction_range` (μ_low, μ_high) draws the block's friction
    U(μ_low, μ_high) (`info["friction"]`), `ft_bias_drift` σ (N/s) draws a drift rate N(0, σ²) per force axis (× 0.01 m
    per moment axis) that the F/T reading gains linearly from the reset, as after a tare (measurement only).
    Tiers as data: `robot_envs.tasks.tiers.PEG_TIERS` (`gymnasium.make(id, **PEG_TIERS["hard"])`).

    ## Episode End
    Terminated on success (`task="insert"`: the tip at ≥ 90 % of `depth` below the true mouth, inside the hole).
    Truncated after `episode_seconds`; when the contact force exceeds `force_limit` (`info["force_limit_exceeded"]`,
    the step ends at that physics step); or unstable (`info["unstable"]`, the observation stays finite). The contact
    force of the limit and of `max_force` is the block's true force averaged over 5 ms: PyBullet's contacts are
    rigid, so an impact delivers its impulse in one physics step, a spike set by the time step rather than by a
    material (a 0.14 N·s tap reads 137 N for 1 ms); `max_impulse_force` keeps the one-step peak.

    ## Info
    `is_success`, `insertion_depth` (m, true), `distance_to_goal` (m, true), `wrench` (measured γ, world axes, 6),
    `contact_force` (true force the peg exerts on the block, world, N, 5 ms mean at the step's peak), `max_force`
    (episode peak of its norm, N), `max_impulse_force` (the one-physics-step peak, N), `force_limit_exceeded`,
    `penetration` (m, deepest interpenetration in the step's physics steps), `max_penetration` (episode), `phase`,
    `hole_error` (estimate − true: dx, dy in m, dyaw in rad), `grasp_error` (dx, dy in m, dyaw in rad), `grasp_tilt` (rad, 2), `hole_tilt` (rad, 2), `friction` (μ of the block), `normal_force` (−f_z, N), `time`, `torque`,
    `torque_variation`, `saturation`, `unstable`, `controller` (its diagnostics).

    ## Arguments
    | kwarg | default | meaning |
    |---|---|---|
    | `robot` | `"panda"` | `"panda"`, `"kuka_iiwa"`, `"panda_pybullet_data"`, or a path to a fixed-base serial-arm URDF with ≥ 6 joints |
    | `controller` | `None` | a name (`impedance`, `impedance_no_ft`, `admittance`, `hybrid`, `force_explicit`, `force_implicit`, `position`), a class, or a controller object |
    | `controller_kwargs` | `None` | the controller's gains and options (unknown keys raise) |
    | `task` | `"insert"` | `"insert"` or `"press"` |
    | `peg` | `"square"` | the peg's section |
    | `peg_size` | `0.02` | the peg's side (m) |
    | `peg_length` | `0.06` | the peg's length (m) |
    | `clearance` | `5e-4` | total clearance (m): the hole's side is peg_size + clearance |
    | `depth` | `0.04` | the hole's depth (m) |
    | `chamfer` | `1e-3` | the hole's top-edge chamfer (m, 45°); 0: sharp edges |
    | `compliance` | `"rigid"` | `"rigid"` or `"rcc"` |
    | `rcc_kwargs` | `None` | fields of `robot_envs.core.urdf.RCCSpec` (stiffness, damping, compliance centre) |
    | `hole_spread` | `0.05` | the true hole's spread about its nominal position (m, per horizontal axis) |
    | `hole_position_noise` | `1e-3` | σ of the estimate's position error per horizontal axis (m) |
    | `hole_yaw_noise` | `0.017453292519943295` | σ of the estimate's yaw error (rad; 1°) |
    | `grasp_noise` | `0.0` | σ of the peg's grasp error in the hand, per lateral axis of the flange (m), unknown to the controller |
    | `grasp_yaw_noise` | `0.0` | σ of the peg's grasp error in yaw (rad), unknown to the controller |
    | `force_setpoint` | `10.0` | `task="press"`: the normal force to hold (N) |
    | `force_limit` | `50.0` | a contact force beyond it ends the episode (N) |
    | `ft_noise_std` | `0.1` | σ of the F/T sensor's force noise per axis (N; moments × 0.01 m) |
    | `ft_cutoff_hz` | `100.0` | the F/T reading's first-order low-pass cut-off (Hz; inf: none) |
    | `strategy_kwargs` | `None` | fields of `robot_envs.tasks.insertion.StrategyConfig` |
    | `strategy` | `"legacy"` | `"legacy"` or `"twist"`: the preset of StrategyConfig that `strategy_kwargs` overrides |
    | `grasp_tilt_noise` | `0.0` | σ of the peg's grasp tilt about the flange's x and y (rad), unknown to the controller |
    | `hole_tilt_noise` | `0.0` | σ of the true hole's tilt about its frame's x and y (rad), unknown to the estimate |
    | `friction_range` | `None` | (μ_low, μ_high): the block's friction drawn U(μ_low, μ_high) per reset; None: μ = 0.3 |
    | `ft_bias_drift` | `0.0` | σ of the F/T bias drift rate per force axis (N/s; moments × 0.01 m), from zero at the reset |
    | `action_gains` | `False` | three more actions scale the stiffness (variable impedance) |
    | `episode_seconds` | `10.0` | episode length (s) |
    | `physics_dt`, `control_dt` | `0.001`, `0.05` | physics and agent steps (s) |
    | `residual_scale` | `1.0` | multiplies the residual's range |
    | `payload_mass`, `model_mass_error`, `viscous_friction`, `coulomb_friction`, `torque_noise_std`, `encoder_noise_std`, `velocity_noise_std` | `0.0`, `0.0`, `0.0`, `0.0`, `0.0`, `0.0`, `0.0` | plant uncertainties unknown to the controller's model, as in JointTracking-v0 |
    | `sensor_timing` | `None` | the sensors' rate, delay, noise and bias (`robot_envs.sim.sensor_timing.SensorTiming`): `"encoders"` as in JointTracking-v0, `"ft"` on the raw wrench [f; μ] (N, N·m) before the driver's compensation and filter, sampled each physics step, e.g. `{"ft": {"delay": 2, "drift_std": 0.05}}` (an F/T sensor's thermal drift, N/√s) |
    | `controller_model` | `None` | the controller's model: `None`/`"nominal"` (the plant's nominal links), or `"identified:PATH"` (a `robot-envs identify` JSON: [identification](identification.md)) |
    | `distance_scale` | `0.05` | reward: the distance to the goal (m) that costs 1 per step |
    | `force_weight` | `1.0` | reward: weight of (peak force / force_limit)² |
    | `success_bonus` | `100.0` | reward on success |
    | `force_limit_penalty` | `50.0` | reward when the force limit ends the episode (negated) |
    | `action_weight` | `1e-3` | reward: weight of ‖a‖²/dim |
    | `unstable_penalty` | `100.0` | the reward of a step that ends unstable is −`unstable_penalty` |
    | `render_mode` | `None` | `None`, `"rgb_array"` (480×360 close-up of the peg and the block), `"human"` |
    | `drive` | `"direct"` | `"direct"` (joint torque on the links), `"rigid"` or `"elastic"`: a DC motor, current loop and reduction per joint (docs/drive_train.md); the controller's torque becomes the motor's current reference τ/(n_r K); the interaction controllers run unchanged and do not know the rotors. "rigid" puts the last physics step's contact and friction torque into the rotors' acceleration, so that the rotors' inertia n_r²J_m takes no share of a static force (docs/drive_train.md) |
    | `drive_params` | `None` | per-joint drive overrides, as JointTracking's (`robot_envs.sim.drive_params.OVERRIDE_KEYS`) |

    ## Version History
    v0: first version.
    """

    metadata = {**ArmEnv.metadata, "render_fps": 20}
    # The rendered view: a close-up of the block and the peg (copper, apart from the grey hand), markers small
    # enough not to hide the 2 cm peg; a narrow field of view from 35° above, the hand's top may leave the frame.
    view_camera = Camera(azimuth=np.radians(-35.0), elevation=np.radians(35.0), fov=np.radians(30.0))
    markers = {"actual": (0.003, (1.0, 0.85, 0.0)), "desired": (0.0025, (0.1, 0.8, 0.2)), "path": (0.0015, (0.85, 0.1, 0.75))}
    frame_bars = (0.02, 0.0015)
    link_colours = {PEG_LINK: (0.85, 0.45, 0.15, 1.0)}

    def __init__(
        self,
        robot: str = "panda",
        controller: Any = None,
        controller_kwargs: dict | None = None,
        task: str = "insert",
        peg: str = "square",
        peg_size: float = 0.02,
        peg_length: float = 0.06,
        clearance: float = 5e-4,
        depth: float = 0.04,
        chamfer: float = 1e-3,
        compliance: str = "rigid",
        rcc_kwargs: dict | None = None,
        hole_spread: float = 0.05,
        hole_position_noise: float = 1e-3,
        hole_yaw_noise: float = float(np.radians(1.0)),
        grasp_noise: float = 0.0,
        grasp_yaw_noise: float = 0.0,
        force_setpoint: float = 10.0,
        force_limit: float = 50.0,
        ft_noise_std: float = 0.1,
        ft_cutoff_hz: float = 100.0,
        strategy_kwargs: dict | None = None,
        strategy: str = "legacy",
        grasp_tilt_noise: float = 0.0,
        hole_tilt_noise: float = 0.0,
        friction_range: tuple | None = None,
        ft_bias_drift: float = 0.0,
        action_gains: bool = False,
        episode_seconds: float = 10.0,
        physics_dt: float = 1e-3,
        control_dt: float = 0.05,
        residual_scale: float = 1.0,
        payload_mass: float = 0.0,
        model_mass_error: float = 0.0,
        viscous_friction=0.0,
        coulomb_friction=0.0,
        torque_noise_std: float = 0.0,
        encoder_noise_std: float = 0.0,
        velocity_noise_std: float = 0.0,
        sensor_timing: dict | None = None,
        controller_model: str | None = None,
        distance_scale: float = 0.05,
        force_weight: float = 1.0,
        success_bonus: float = 100.0,
        force_limit_penalty: float = 50.0,
        action_weight: float = 1e-3,
        unstable_penalty: float = 100.0,
        render_mode: str | None = None,
        drive: str = "direct",
        drive_params=None,
    ):
        check_numeric_arguments(PegInHoleEnv.__init__, locals())
        if task not in TASKS:
            raise ValueError(f"unknown task '{task}'; choose one of: {', '.join(TASKS)}")
        if peg not in PEGS:
            raise ValueError(f"unknown peg '{peg}'; choose one of: {', '.join(PEGS)} (a round hole with exact clearance "
                             "cannot be built from PyBullet's primitives)")
        if compliance not in COMPLIANCES:
            raise ValueError(f"unknown compliance '{compliance}'; choose one of: {', '.join(COMPLIANCES)}")
        for name, value in (("peg_size", peg_size), ("peg_length", peg_length), ("clearance", clearance), ("depth", depth),
                            ("force_limit", force_limit), ("distance_scale", distance_scale)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0 m" + (" (a peg larger than the hole has clearance <= 0)" if name == "clearance" else "")
                                 + f", got {value}")
        for name, value in (("chamfer", chamfer), ("hole_spread", hole_spread), ("hole_position_noise", hole_position_noise),
                            ("hole_yaw_noise", hole_yaw_noise), ("grasp_noise", grasp_noise),
                            ("grasp_yaw_noise", grasp_yaw_noise), ("force_setpoint", force_setpoint), ("ft_noise_std", ft_noise_std),
                            ("force_weight", force_weight), ("success_bonus", success_bonus),
                            ("force_limit_penalty", force_limit_penalty)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        for name, value in (("grasp_tilt_noise", grasp_tilt_noise), ("hole_tilt_noise", hole_tilt_noise), ("ft_bias_drift", ft_bias_drift)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        if friction_range is not None:
            friction_range = tuple(float(x) for x in friction_range)
            if len(friction_range) != 2 or not 0 <= friction_range[0] <= friction_range[1]:
                raise ValueError(f"friction_range must be (μ_low, μ_high) with 0 <= μ_low <= μ_high, got {friction_range}")
        if not ft_cutoff_hz > 0:
            raise ValueError(f"ft_cutoff_hz must be > 0 Hz (inf: no filter), got {ft_cutoff_hz}")
        if not depth < peg_length:
            raise ValueError(f"depth ({depth} m) must be less than peg_length ({peg_length} m): the hand would hit the block")
        if not chamfer < BLOCK_SIDE / 2 - (peg_size + clearance) / 2:
            raise ValueError(f"chamfer ({chamfer} m) does not fit in the block's wall")
        if not isinstance(action_gains, (bool, np.bool_)):
            raise ValueError(f"action_gains must be True or False, got {action_gains!r}")
        if controller is None and controller_kwargs:
            raise ValueError("controller_kwargs given without a controller")
        self.strategy_config = strategy_config(strategy, **dict(strategy_kwargs or {}))
        rcc = build_config(RCCSpec, dict(rcc_kwargs or {}), "rcc_kwargs") if compliance == "rcc" else None
        if rcc_kwargs and compliance != "rcc":
            raise ValueError("rcc_kwargs given with compliance='rigid'; use compliance='rcc'")
        self.peg_spec = PegSpec(size=peg_size, length=peg_length)
        self.tool = PegTool(self.peg_spec, rcc)
        super().__init__(**arm_arguments(locals()), world_config=PEG_WORLD, tool=self.tool)
        n = self.n
        if n < 6:
            self.close()
            raise ValueError(f"PegInHole needs an arm with at least 6 joints; this one has {n}")
        self.task, self.compliance = task, compliance
        self.clearance, self.depth, self.chamfer = float(clearance), float(depth), float(chamfer)
        self.hole_spread, self.hole_position_noise, self.hole_yaw_noise = float(hole_spread), float(hole_position_noise), float(hole_yaw_noise)
        self.grasp_noise, self.grasp_yaw_noise = float(grasp_noise), float(grasp_yaw_noise)
        self._plant_args = (robot, payload_mass, model_mass_error)
        self._drive_args = (drive, drive_params)
        self._unmodelled = unmodelled_torque(self.plant_model, physics_dt)
        self.grasp_error = np.zeros(3)
        self.grasp_tilt_noise, self.hole_tilt_noise, self.ft_bias_drift = float(grasp_tilt_noise), float(hole_tilt_noise), float(ft_bias_drift)
        self.friction_range = friction_range
        self.grasp_tilt, self.hole_tilt, self.friction, self._drift = np.zeros(2), np.zeros(2), FRICTION, np.zeros(6)
        self.force_setpoint, self.force_limit = float(force_setpoint), float(force_limit)
        self.distance_scale, self.force_weight = float(distance_scale), float(force_weight)
        self.success_bonus, self.force_limit_penalty = float(success_bonus), float(force_limit_penalty)
        self.action_gains = bool(action_gains)
        try:
            self.controller = make_controller("impedance" if controller is None else controller, self.model, physics_dt,
                                              registry=INTERACTION_CONTROLLERS, **(controller_kwargs or {}))
        except Exception:
            self.close()
            raise
        self.raw = controller is None
        self.strategy = InsertionStrategy(self.strategy_config, task, force_setpoint, clearance, chamfer)
        self.block = HoleBlock(self.world, HOLE_NOMINAL, 0.0, hole_size=peg_size + clearance, depth=depth, outer_size=BLOCK_SIDE,
                               chamfer=chamfer)
        self._framed_bodies = []  # the view frames the block's top and the peg's path (_task_extent), not the whole block
        self.sensor = ForceTorqueSensor(self.model, FT_JOINT, physics_dt, ft_noise_std, ft_cutoff_hz)
        timing = self.sensor_timing.get("ft")
        self._ft = None if timing is None or timing.identity else TimedSensor(timing)
        self.robot.enable_wrench_sensor(FT_JOINT)
        dim = (7 if self.action_gains else 4)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)
        drive_block = 0 if self.drive_train is None else 3 * n  # drive train (issue 21): (q_m, q̇_m, i) appended
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(30 + 2 * n + drive_block,), dtype=np.float32)
        self._initial_state = self.world.save_state()
        self.hole_true = None

    # -- reset ---------------------------------------------------------------------------------------
    reset_options = {"hole_error": "the hole estimate's error (dx m, dy m, dyaw rad), in place of a draw"}
    sensors = {**ArmEnv.sensors, "ft": "the raw wrench [f; μ] across the sensor joint (N, N·m), each physics step"}
    reward_terms = ("distance", "force", "action", "success", "force_limit", "unstable")

    def _reset_task(self, options: dict):
        rng = self.np_random
        error = None
        if "hole_error" in options:
            error = np.asarray(options["hole_error"], float)
            if error.shape != (3,) or not np.all(np.isfinite(error)):
                raise ValueError(f"hole_error must be 3 finite values (dx m, dy m, dyaw rad), got {options['hole_error']}")
        self.world.restore_state(self._initial_state)
        if self.grasp_noise > 0 or self.grasp_yaw_noise > 0 or self.grasp_tilt_noise > 0:
            grasp = np.r_[self.grasp_noise * rng.standard_normal(2), self.grasp_yaw_noise * rng.standard_normal()]
            self.grasp_tilt = self.grasp_tilt_noise * rng.standard_normal(2) if self.grasp_tilt_noise > 0 else np.zeros(2)
            self._grasp(grasp)
        true_p = HOLE_NOMINAL + np.r_[rng.uniform(-self.hole_spread, self.hole_spread, 2), 0.0]
        true_yaw = float(rng.uniform(-np.pi / 6, np.pi / 6))
        drawn = np.r_[self.hole_position_noise * rng.standard_normal(2), self.hole_yaw_noise * rng.standard_normal()]
        error = drawn if error is None else error
        self.hole_true = (true_p, true_yaw)
        self.hole_estimate = (true_p + np.r_[error[:2], 0.0], true_yaw + float(error[2]))
        self.hole_error = error.copy()
        self.block.move(true_p, true_yaw)
        est_p, est_yaw = self.hole_estimate
        self._frame = _yaw_frame(est_yaw)
        self._R_hole = peg_down_rotation(est_yaw)
        start = est_p + np.r_[0.0, 0.0, START_HEIGHT] + rng.uniform(-START_SPREAD, START_SPREAD, 3)
        self._cell_unknowns(rng, true_p, true_yaw)
        q0, ok = self.plant_model.inverse_kinematics(start, self._R_hole, self.model.home)
        if not ok:
            raise RuntimeError(f"the start pose {start} is out of the {self.robot_spec.name}'s reach")
        self.robot.set_state(q0, np.zeros(self.n))
        self._external = np.zeros(self.n)  # drive train (issue 21): at rest in free space PyBullet adds nothing
        self.sensor.reset()
        if self._ft is not None:
            force, moment = self.robot.wrench(FT_JOINT)
            self._ft.reset(np.r_[force, moment], rng, self.physics_dt, self.world.steps)
        self.sensor.rng = rng
        # The strategy starts from where the controller's kinematics put the tip (the inverse kinematics' q0).
        self.strategy.reset(est_p, est_yaw, self.depth, self.model.forward_kinematics(q0)[0])
        self._gamma = np.zeros(6)
        self._setpoint = np.r_[start, 0.0]  # raw mode: position and yaw offset
        self._offset = np.zeros(4)
        self._scale = np.ones(6)
        self._max_force, self._max_spike, self._max_penetration, self._force_exceeded = 0.0, 0.0, 0.0, False
        self._force_window, self._window_index = np.zeros((FORCE_WINDOW, 3)), 0
        self._phase = "approach" if not self.raw else "raw"
        q, qd = self.robot.state()
        obs, info = self._observe(q, qd)
        info.update(self._episode_info(np.zeros(3), 0.0))
        return obs, info

    def _cell_unknowns(self, rng, true_p: np.ndarray, true_yaw: float) -> None:
        """Draw the tiers' further unknowns, each only when its knob is set (so the default draws stay as they were),
        after every other draw of the reset: the hole's tilt (plant), the friction μ (plant), the F/T drift rate
        (measurement)."""
        self.hole_tilt = self.hole_tilt_noise * rng.standard_normal(2) if self.hole_tilt_noise > 0 else np.zeros(2)
        if self.hole_tilt_noise > 0:
            self.block.move(true_p, true_yaw, self.hole_tilt)
        self._R_true = self.block.rotation
        if self.friction_range is not None:
            self.friction = float(rng.uniform(*self.friction_range))
            self.block.set_friction(self.friction)
        self._drift = (np.r_[np.full(3, self.ft_bias_drift), np.full(3, self.ft_bias_drift * MOMENT_NOISE_ARM)] * rng.standard_normal(6)
                       if self.ft_bias_drift > 0 else np.zeros(6))

    def _grasp(self, error: np.ndarray) -> None:
        """Reload the arm with the peg grasped `error` = (dx, dy (m), dyaw (rad)) off the nominal grasp, in the
        sensor flange's axes; the controller keeps its model (the nominal grasp), the truth (plant_model) follows."""
        self.robot.remove()
        tool = dataclasses.replace(self.tool, grasp=((float(error[0]), float(error[1]), 0.0),
                                                     (float(self.grasp_tilt[0]), float(self.grasp_tilt[1]), float(error[2]))))
        robot, payload_mass, model_mass_error = self._plant_args
        plant = make_plant(self.world, robot, payload_mass, model_mass_error, tool)
        self.robot, self.plant_model = plant.robot, plant.plant_model
        # drive train (issue 21): the new arm's, its rigid coupling on the new plant's dynamics
        self.drive_train = make_drive(*self._drive_args, self.robot, self.plant_model, self.physics_dt)
        self._unmodelled = unmodelled_torque(self.plant_model, self.physics_dt)
        self.robot.set_coulomb_friction(self.coulomb)
        self.robot.enable_wrench_sensor(FT_JOINT)
        self.world.remove_state(self._initial_state)
        self._initial_state = self.world.save_state()
        self.grasp_error = error.copy()

    # -- step ----------------------------------------------------------------------------------------
    def _plan(self, action: np.ndarray, tip: np.ndarray, depth_estimate: float, tip_yaw: float):
        """The step's set-point: start position (m), velocity (m/s), rotation, γ_d, Σ, stiffness scale."""
        dt = self.control_dt
        if self.raw:
            est_p, _ = self.hole_estimate
            z_lo, z_hi = -(self.depth + 0.01), 0.09
            local = np.r_[action[:2] * SETPOINT_RANGE_XY, z_lo + (action[2] + 1) / 2 * (z_hi - z_lo)]
            goal = est_p + self._frame @ local
            delta = goal - self._setpoint[:3]
            distance = float(np.linalg.norm(delta))
            v = delta * min(1.0, SETPOINT_SPEED * dt / distance) / dt if distance > 1e-12 else np.zeros(3)
            yaw = float(action[3]) * SETPOINT_YAW
            p0 = self._setpoint[:3].copy()
            self._setpoint = np.r_[p0 + v * dt, yaw]
            R = _yaw_frame(yaw) @ self._R_hole
            zero = np.zeros(6)
            return p0, v, R, zero, zero
        sp = self.strategy.update(tip, depth_estimate, self._gamma, dt, tip_yaw)
        self._phase = sp.phase
        offset = action[:4] * RESIDUAL_RANGE * self.residual_scale
        offset_rate = (offset - self._offset) / dt
        p0 = sp.p + self._frame @ np.r_[self._offset[:3]]
        v = sp.v + self._frame @ offset_rate[:3]
        self._yaw_rate = offset_rate[3]
        self._yaw0 = self._offset[3]
        self._offset = offset
        return p0, v, sp.R, sp.wrench, sp.selection

    def step(self, action):
        action = self._begin_step(action)
        if self.action_gains:
            g = GAIN_RANGE ** action[4:7]
            self._scale = np.r_[g[0], g[0], g[1], g[2], g[2], g[2]]
        q, qd = self.robot.state()
        # the planner's kinematics from the encoders: noisy or timed ones, or (drive train) the motor encoders q_m/n
        measured = self.encoder_noise_std > 0 or self._encoders is not None or self.drive_train is not None
        q_m, _ = self._measured(q, qd) if measured else (q, qd)
        tip, R_tip = self.model.forward_kinematics(q_m)
        depth_estimate = float(self.hole_estimate[0][2] - tip[2])
        p0, v, R, wrench_d, selection = self._plan(action, tip, depth_estimate, float(np.arctan2(R_tip[1, 0], R_tip[0, 0])))
        ctrl, dt = self.controller, self.physics_dt
        robot, world, block, sensor = self.robot, self.world, self.block, self.sensor
        v6 = np.r_[v, 0.0, 0.0, 0.0 if self.raw else self._yaw_rate]
        zero6 = np.zeros(6)
        frame, scale = self._frame, self._scale
        yaw_step = not self.raw and (self._yaw_rate != 0.0 or self._yaw0 != 0.0)
        applied = [self._tau_prev]
        noisy = self.noisy
        coupled = self.drive_train if self.drive_train is not None and self.drive_train.kind == "rigid" else None
        k0 = self._step_count * self.frame_skip
        peak, spike, penetration, exceeded = 0.0, 0.0, 0.0, False
        contact = np.zeros(3)
        window, w = self._force_window, self._window_index
        for i in range(self.frame_skip):
            s = i * dt
            Rk = _yaw_frame(self._yaw0 + self._yaw_rate * s) @ R if yaw_step else R
            reference = InteractionReference(p0 + v * s, Rk, v6, zero6, wrench_d, selection, frame, scale)
            q_m, qd_m = self._measured(q, qd) if noisy else (q, qd)
            tau = ctrl(InteractionState(q_m, qd_m, (k0 + i) * dt, self._gamma), reference, None)
            if coupled is not None:  # drive train (issue 21), rigid: the last step's unmodelled torque in the rotors' q̈
                disturbance = self._disturbance(qd) if noisy else None
                applied.append(robot.apply_torque(tau, disturbance, self._external))
                sent = coupled.tau_l if disturbance is None else coupled.tau_l + disturbance
            else:
                applied.append(robot.apply_torque(tau, self._disturbance(qd)) if noisy else robot.apply_torque(tau))
            world.step()
            q1, qd1 = robot.state()
            if coupled is not None:
                self._external = self._unmodelled(q, qd, qd1, sent)
            force, moment = robot.wrench(FT_JOINT)
            if self._ft is not None:
                timed = self._ft.read(np.r_[force, moment], world.steps)
                force, moment = timed[:3], timed[3:]
            self._gamma = sensor.update(force, moment, q_m, qd_m, (qd1 - qd) / dt)
            if self.ft_bias_drift > 0:
                self._gamma = self._gamma + self._drift * ((k0 + i + 1) * dt)  # F/T bias drift since the tare at t = 0
            f_block, depth_in = block.contact(robot)
            spike = max(spike, float(np.linalg.norm(f_block)))
            window[w % FORCE_WINDOW] = f_block
            w += 1
            mean = window.mean(axis=0)
            magnitude = float(np.linalg.norm(mean))
            if magnitude > peak:
                peak, contact = magnitude, mean
            penetration = max(penetration, depth_in)
            q, qd = q1, qd1
            if magnitude > self.force_limit:
                exceeded = True
                break
        self._window_index = w
        tv, saturation = self._torque_log(applied)
        self._step_count += 1
        unstable = not np.isfinite(tv) or self._diverged(q, qd)
        self._max_force = max(self._max_force, peak)
        self._max_spike = max(self._max_spike, spike)
        self._max_penetration = max(self._max_penetration, penetration)
        self._force_exceeded = exceeded
        if unstable:
            obs, info = self._last_obs.copy(), {"is_success": False, "insertion_depth": np.nan, "distance_to_goal": np.nan,
                                                 "wrench": np.full(6, np.nan), "normal_force": np.nan}
            terms = self.unstable_terms()
            success = False
        else:
            obs, info = self._observe(q, qd)
            success = info["is_success"]
            terms = self._reward(info, action, peak, exceeded)
        reward = self.total(terms)
        self._unstable = unstable
        info.update(self._episode_info(contact, penetration))
        terminated = bool(success) and self.task == "insert"
        truncated = not terminated and (unstable or exceeded or self._step_count >= self.episode_steps)
        info.update({"time": self._step_count * self.control_dt, **self.torque_info(self._tau_prev, tv, saturation), "unstable": unstable,
                     **self.reward_info(terms)})
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, truncated, info

    def _reward(self, info: dict, action: np.ndarray, peak: float, exceeded: bool) -> dict:
        """The step's reward terms: −distance_to_goal/distance_scale, −force_weight·(peak/force_limit)², −action_weight·‖a‖²/dim a,
        +success_bonus on success, −force_limit_penalty when the force limit was hit."""
        return {"distance": -info["distance_to_goal"] / self.distance_scale, "force": -(self.force_weight * (peak / self.force_limit) ** 2),
                "action": -(self.action_weight * float(action @ action) / len(action)), "success": self.success_bonus * info["is_success"],
                "force_limit": -(self.force_limit_penalty * exceeded), "unstable": 0.0}

    def _ended(self) -> bool:
        """As ArmEnv's, and an episode that succeeded or hit the force limit has ended too."""
        return super()._ended() or self._force_exceeded or self._succeeded

    # -- rendering -------------------------------------------------------------------------------------
    def _started(self) -> bool:
        return self.hole_true is not None


entry_point = registration_entry_point(PegInHoleEnv)
