"""What an environment knows of a controller: a small protocol and a registry of entry-point strings.

A controller is built as `Controller(model, dt, **gains)`, then `reset()` at each episode start and
`controller(state, reference, residual) -> τ` at every physics step. JointTracking also hands a controller that has
one `plan_episode(reference)` after `reset()`: the episode's whole desired trajectory, a JointReference of arrays
(N, n) whose sample k is the reference of the call at t = k dt (what a law may precompute once per episode).
Names resolve lazily ("computed_torque" -> "baselines.joint:ComputedTorque"), the way Gymnasium resolves env entry
points, so robot_envs never imports baselines at module level and a user can pass a controller object of their own.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


class JointState(NamedTuple):
    """Measured state: q (rad), q̇ (rad/s) over the arm joints, and time t (s) since the episode start."""

    q: np.ndarray
    qd: np.ndarray
    t: float


class JointReference(NamedTuple):
    """Desired joint trajectory sample: q̄ (rad), q̄̇ (rad/s), q̄̈ (rad/s²)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class CartesianReference(NamedTuple):
    """Desired end-effector trajectory sample (world frame): position p̄ (m), rotation R̄ (3×3), twist
    v̄ = [p̄̇; ω̄] (m/s; rad/s) and its derivative a = [p̄̈; ω̄̇] (m/s²; rad/s²)."""

    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    a: np.ndarray


class InteractionState(NamedTuple):
    """Measured state for interaction control: q (rad), q̇ (rad/s) over the arm joints, time t (s) since the episode
    start, and the measured wrench γ = [f; μ] (6,; N, N·m): what the end effector exerts on the environment, world
    axes, μ about the end-effector frame's origin (the peg tip), compensated for the tool's own load."""

    q: np.ndarray
    qd: np.ndarray
    t: float
    wrench: np.ndarray


class InteractionReference(NamedTuple):
    """Desired interaction (world frame): end-effector pose p̄ (m), R̄ (3×3); twist v̄ = [p̄̇; ω̄] (m/s; rad/s) and its
    derivative a (m/s²; rad/s²); desired wrench γ_d (6,; N, N·m, the notes' sign: exerted on the environment; zeros in
    free motion); selection Σ (6,) of 0/1 in the task frame (1: force-controlled axis); frame R_t (3×3), the task
    frame's rotation; stiffness_scale (6,) multiplying the law's stiffness K_d / K_P on the task axes (ones: nominal)."""

    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    a: np.ndarray
    wrench: np.ndarray
    selection: np.ndarray
    frame: np.ndarray
    stiffness_scale: np.ndarray


class VisualModel(NamedTuple):
    """What a visual controller is built with (in place of a robot model): the intrinsics it believes (possibly
    miscalibrated, robot_envs.vision.Intrinsics), the target's points in the target frame (n × 3, m, on its z = 0
    plane: the model PnP needs), and, where an arm moves the camera, its joint limits (rad; None for the free
    camera)."""

    intrinsics: Any
    target_points: np.ndarray
    joint_lower: np.ndarray | None = None
    joint_upper: np.ndarray | None = None


class VisualState(NamedTuple):
    """What a visual controller measures at a camera frame. features (n × 2, px): the notes' centred image coordinates
    x = u − ĉ_x, y = v − ĉ_y of each target point, ĉ the principal point the controller believes (NaN where missing);
    pixels (n × 2, px): the raw (u, v) (NaN where missing), for pose-from-points; visible (n,) bool; depth (n,) m:
    the depth estimate Ẑ of each point (the env's `depth=` option); q (rad), q̇ (rad/s) over the arm joints and
    camera_jacobian J_c (6 × n_joints): q̇ ↦ the camera twist [v; ω] in the camera frame, as the controller's model
    (its believed hand–eye transform) has it — for eye-to-hand the twist of the camera relative to the moving target;
    empty arrays for the free camera. t (s) since the episode start."""

    features: np.ndarray
    pixels: np.ndarray
    visible: np.ndarray
    depth: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    camera_jacobian: np.ndarray
    t: float


class VisualReference(NamedTuple):
    """The visual task: desired features s* (n × 2, px, centred with the believed ĉ: where the points are in the image
    taught at the desired pose), their depths Z* (n,; m) at the desired pose, and the desired camera-to-target pose
    ᶜ*T_t (4 × 4) as the controller believes it (VisualServo's goal="taught": Z* and ᶜ*T_t from PnP of the taught
    pixels with the believed intrinsics; "true": the exact ones)."""

    features: np.ndarray
    depth: np.ndarray
    pose: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """τ = controller(state, reference, residual); `residual` is in the controller's command space."""

    def reset(self) -> None: ...

    def __call__(self, state: JointState, reference: JointReference, residual: np.ndarray | None = None) -> np.ndarray: ...


JOINT_CONTROLLERS: dict[str, str] = {
    "pid": "baselines.joint:PID",
    "pi_cascade": "baselines.joint:PICascade",
    "feedforward": "baselines.joint:FeedforwardCompensation",
    "pd_gravity": "baselines.joint:PDGravity",
    "computed_torque": "baselines.joint:ComputedTorque",
    "robust": "baselines.joint:RobustInverseDynamics",
    "adaptive": "baselines.joint:AdaptiveInverseDynamics",
}


#: Kinematic (chapter 1: command space joint velocity) and operational-space (chapter 5.2: torque) control.
CARTESIAN_CONTROLLERS: dict[str, str] = {
    "clik_pinv": "baselines.kinematic:CLIKPseudoInverse",
    "clik_weighted": "baselines.kinematic:CLIKWeighted",
    "clik_dls": "baselines.kinematic:CLIKDampedLeastSquares",
    "clik_nullspace": "baselines.kinematic:CLIKNullSpace",
    "clik_augmented": "baselines.kinematic:CLIKAugmented",
    "osc_pd_gravity": "baselines.operational:OSCPDGravity",
    "osc_inverse_dynamics": "baselines.operational:OSCInverseDynamics",
}


#: Interaction control (chapter 6: torque), called with InteractionState / InteractionReference.
INTERACTION_CONTROLLERS: dict[str, str] = {
    "impedance": "baselines.interaction:Impedance",
    "impedance_no_ft": "baselines.interaction:ImpedanceNoFT",
    "admittance": "baselines.interaction:Admittance",
    "hybrid": "baselines.interaction:HybridForcePosition",
    "force_explicit": "baselines.interaction:ExplicitForce",
    "force_implicit": "baselines.interaction:ImplicitForce",
    "position": "baselines.interaction:StiffPosition",
}


#: Visual servoing (chapter 7), called with VisualState / VisualReference once per camera frame; command space the
#: camera twist [v; ω] (m/s; rad/s, camera frame), or the joint velocity for ibvs_joint.
VISUAL_CONTROLLERS: dict[str, str] = {
    "ibvs": "baselines.visual:IBVS",
    "ibvs_desired": "baselines.visual:IBVSDesired",
    "ibvs_mean": "baselines.visual:IBVSMean",
    "ibvs_joint": "baselines.visual:IBVSJoint",
    "pbvs": "baselines.visual:PBVS",
}


#: Every env's registry by env name ("JointTracking-v0"), filled by the env table's rows (robot_envs.core.env_table):
#: to name the env a controller belongs to when it is asked of another.
REGISTRIES: dict[str, dict[str, str]] = {}


def load_entry_point(entry_point: str) -> Any:
    module, _, attr = entry_point.partition(":")
    return getattr(importlib.import_module(module), attr)


def make_controller(controller: Any, model, dt: float, registry: dict[str, str] = JOINT_CONTROLLERS, **gains) -> Controller:
    """A controller from a registered name, a class built as cls(model, dt, **gains), or a ready object."""
    if isinstance(controller, str):
        if controller not in registry:
            elsewhere = [env for env, names in REGISTRIES.items() if controller in names and names is not registry]
            where = f" ('{controller}' is a {elsewhere[0]} controller)" if elsewhere else ""
            raise ValueError(f"unknown controller '{controller}'{where}; choose one of: {', '.join(registry)}, "
                             "or None (\"none\" through gymnasium.make: the raw command, RL from scratch)")
        controller = load_entry_point(registry[controller])
    if isinstance(controller, type):
        return controller(model, dt, **gains)
    if gains:
        raise ValueError(f"controller_kwargs {sorted(gains)} given with a ready controller object; build the object with them instead")
    if not isinstance(controller, Controller):
        raise TypeError(
            f"controller must be a name ({', '.join(registry)}), a controller class, or an object with reset() and "
            f"__call__(state, reference, residual); got {type(controller).__name__}"
        )
    return controller


def build_config(config_cls, values: dict, owner: str):
    """Instantiate a gains/config dataclass, naming the valid keys when one is unknown."""
    fields = [f.name for f in dataclasses.fields(config_cls)]
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ValueError(f"unknown option(s) {', '.join(map(repr, unknown))} for {owner}; valid: {', '.join(fields)}")
    return config_cls(**values)


def per_joint(value, n: int, name: str) -> np.ndarray:
    """A finite per-joint vector from a scalar or an n-vector, or a ValueError that names `name` and n."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a vector of {n} numbers (one per joint), got {value!r}") from None
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"{name} must be a scalar or a vector of {n} values (one per joint), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value}")
    return np.broadcast_to(arr, (n,)).copy()
