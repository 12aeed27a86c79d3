"""Operational-space control (chapter 5.2 of the notes), torque commands, for redundant arms too.

Pose error x̃ = [p̄ − p; e_O], e_O the axis-angle of R̄Rᵀ (world frame), with the geometric Jacobian J
(world-aligned). Departure from the notes' minimal representation φ and its analytic Jacobian: with φ = log R
the difference φ̄ − φ jumps at the branch cut ‖φ‖ = π, and the Panda's hand-down home sits on it (‖log R‖ =
π; the iiwa's 2.50 rad). At a fixed pose the notes' argument carries over with J_A the Jacobian of the error
coordinates, ∂x̃/∂q = −blockdiag(I, Jlog3(R̄Rᵀ)) J: since Jlog3(E)ᵀ e_O = e_O, J_Aᵀ K_P x̃ = Jᵀ K_P x̃ for a
scalar stiffness per block, and V = ½q̇ᵀBq̇ + ½x̃ᵀK_P x̃ gives V̇ = −q̇ᵀJᵀK_D J q̇ − (null-space damping) ≤ 0,
for regulation as in the notes. Inverse dynamics becomes resolved-acceleration control (Luh, Walker & Paul
1980), exponentially stable with the axis-angle error for small errors (Caccavale, Natale, Siciliano &
Villani 1998). Where the notes stop (a square J_A), the redundant arm gets J† and a null-space term.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Sequence

import numpy as np
import pinocchio as pin

from baselines import gains as G
from baselines.base import BaseController
from robot_envs.core.control import CartesianReference, JointState
from robot_envs.model.kinematics import pose_error

Vector = Sequence[float] | None


def task_inertia(J: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Λ(q) = (J B⁻¹ Jᵀ)⁻¹: the operational-space inertia (6×6)."""
    return np.linalg.inv(J @ np.linalg.solve(B, J.T))


@dataclass(frozen=True)
class OSCGains:
    """omega_n (rad/s), zeta: spec (default: the robot's); kp (N/m ×3, N·m/rad ×3), kd (N·s/m ×3, N·m·s/rad ×3):
    explicit overrides of the spec's K_P = ω_n² λ, K_D = 2ζω_n λ (λ the mean translational / rotational diagonal of
    Λ(q₀)), each a scalar (every axis), a pair (translation, rotation) or 6 task-axis values, as every law's kp, kd; null_damping k_N (1/s): the
    null-space joint damping τ_N = −k_N (B − JᵀΛJ) q̇ (default 2ζω_n); damping: "error" (K_D(x̄̇ − Jq̇), the
    damping of the velocity error, as the joint-space pd_gravity's K_D q̃̇; default) or "velocity" (−K_D J q̇,
    the notes' regulator, which also damps the desired motion: a lag of about K_D x̄̇/K_P = 2ζ‖x̄̇‖/ω_n on a
    moving pose). The two agree at a fixed pose (x̄̇ = 0), where the Lyapunov argument holds. scaling: which λ the
    spec's gains are scaled by — "block" (default: the mean translational and the mean rotational diagonal of
    Λ(q₀)) or "axis" (each task axis its own diagonal entry Λ_ii(q₀)). On the Panda Λ's rotational diagonal at home
    is (0.147, 0.390, 0.008) kg·m²: "block" makes the roll axis 23× stiffer than ω_n asks, so at 1 kHz its damping
    rate 2ζω_n · 23 passes the explicit step's limit near ζω_n ≈ 45 s⁻¹ and the orientation loop chatters (docs/
    benchmark.md); "axis" keeps every axis at ω_n."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "N/m ×3, N·m/rad ×3", "kd": "N·s/m ×3, N·m·s/rad ×3", "null_damping": "1/s"}
    #: `robot-envs tune` searches the scaling too (beside the spec's ω_n and ζ).
    SEARCH: ClassVar[dict[str, tuple]] = {"scaling": ("choice", ("block", "axis"))}

    omega_n: float | None = None
    zeta: float | None = None
    kp: Vector = None
    kd: Vector = None
    null_damping: float | None = None
    damping: str = "error"
    scaling: str = "block"


DAMPING = ("error", "velocity")
SCALING = ("block", "axis")


def task_axes(value, default: np.ndarray, name: str) -> np.ndarray:
    """A task-space gain: the default (6,) where None, else a scalar (every axis), a pair (translation ×3, rotation ×3)
    or 6 values; another shape raises naming the gain."""
    if value is None:
        return default
    v = np.asarray(value, dtype=float)
    if v.shape == ():
        return np.full(6, float(v))
    if v.shape == (2,):
        return np.repeat(v, 3)
    if v.shape == (6,):
        return v.copy()
    raise ValueError(f"{name} must be a scalar, a pair (translation, rotation) or 6 task-axis values, got shape {v.shape}")


def _pose_error(model, q, reference):
    p, R, J = model.ee_kinematics(q)
    return pose_error(reference.p, reference.R, p, R), J


class OSCPDGravity(BaseController):
    """τ = g(q) + Jᵀ(K_P x̃ + K_D(x̄̇ − J q̇)) − k_N (B − JᵀΛJ) q̇ (damping="velocity": the notes' −K_D J q̇ in
    place of K_D(x̄̇ − J q̇); the last term: null-space joint damping, zero on a 6-joint arm, dissipative and
    invisible to the task: J̄ᵀτ_N = 0 with J̄ the dynamically consistent inverse)."""

    Gains = OSCGains

    def setup(self):
        model, g, s = self.model, self.gains, self.spec
        if g.scaling not in SCALING:
            raise ValueError(f"unknown scaling '{g.scaling}'; choose one of: {', '.join(SCALING)}")
        _, _, J0 = model.ee_kinematics(model.home)
        lam = np.diag(task_inertia(J0, model.inertia_matrix(model.home)))
        scale = lam if g.scaling == "axis" else np.repeat([lam[:3].mean(), lam[3:].mean()], 3)
        w, z = s.omega_n, s.zeta
        pick = lambda value, default: float(default if value is None else value)  # noqa: E731
        kp = task_axes(g.kp, w * w * scale, "kp")
        kd = task_axes(g.kd, 2 * z * w * scale, "kd")
        if not (np.all(kp > 0) and np.all(kd > 0)):
            raise ValueError(f"stiffness and damping must be > 0, got kp={kp}, kd={kd}")
        self.kp, self.kd = kp, kd
        self.null_damping = pick(g.null_damping, 2 * z * w)
        if not self.null_damping >= 0:
            raise ValueError(f"null_damping must be >= 0, got {self.null_damping}")
        if g.damping not in DAMPING:
            raise ValueError(f"unknown damping '{g.damping}'; choose one of: {', '.join(DAMPING)}")
        self.damp_error = g.damping == "error"

    def __call__(self, state: JointState, reference: CartesianReference, residual: np.ndarray | None = None) -> np.ndarray:
        q, qd = state.q, state.qd
        error, J = _pose_error(self.model, q, reference)
        velocity_error = reference.v - J @ qd if self.damp_error else -(J @ qd)
        tau = self.model.gravity(q) + J.T @ (self.kp * error + self.kd * velocity_error)
        if self.null_damping and self.n > 6:
            B = self.model.inertia_matrix(q)
            lam = task_inertia(J, B)
            tau -= self.null_damping * (B @ qd - J.T @ (lam @ (J @ qd)))
        return tau if residual is None else tau + residual


@dataclass(frozen=True)
class OSCInverseDynamicsGains:
    """omega_n (rad/s), zeta: spec of the task error dynamics ẍ̃ + K_D ẋ̃ + K_P x̃ = 0 (K_P = ω_n², K_D = 2ζω_n,
    default the robot's); kp, kd: explicit overrides (1/s², 1/s; scalar or 6-vector); posture: q₀ of the
    null-space term (default the robot's home); null_omega_n (rad/s): its spec, default ω_n/4 (a slow pull: from an
    elbow swung 1 rad away, ω_n/2 drives the Panda's joints past their velocity limits)."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "1/s²", "kd": "1/s", "kp_null": "1/s² (posture)", "kd_null": "1/s (posture)"}

    omega_n: float | None = None
    zeta: float | None = None
    kp: Vector = None
    kd: Vector = None
    posture: Vector = None
    null_omega_n: float | None = None


class OSCInverseDynamics(BaseController):
    """τ = B(q) y + n(q, q̇), y = J†(x̄̈ + K_D(x̄̇ − Jq̇) + K_P x̃ − J̇q̇) + (I − J†J)(K_Pn(q₀ − q) − K_Dn q̇)."""

    Gains = OSCInverseDynamicsGains

    def setup(self):
        model, g, s = self.model, self.gains, self.spec
        kp, kd = G.pd(s, np.ones(6))
        self.kp = kp if g.kp is None else np.broadcast_to(np.asarray(g.kp, float), (6,)).copy()
        self.kd = kd if g.kd is None else np.broadcast_to(np.asarray(g.kd, float), (6,)).copy()
        self.posture = model.home.copy() if g.posture is None else np.asarray(g.posture, float)
        if self.posture.shape != (self.n,):
            raise ValueError(f"posture must have {self.n} values, got shape {self.posture.shape}")
        wn = s.omega_n / 4 if g.null_omega_n is None else float(g.null_omega_n)
        self.kp_null, self.kd_null = wn * wn, 2 * s.zeta * wn

    def __call__(self, state: JointState, reference: CartesianReference, residual: np.ndarray | None = None) -> np.ndarray:
        q, qd = state.q, state.qd
        error, J = _pose_error(self.model, q, reference)
        a = reference.a + self.kd * (reference.v - J @ qd) + self.kp * error - self.model.jacobian_dot_times_qdot(q, qd)
        pinv = np.linalg.pinv(J)
        y = pinv @ a
        if self.n > 6:
            y0 = self.kp_null * (self.posture - q) - self.kd_null * qd
            y += y0 - pinv @ (J @ y0)
        tau = pin.rnea(self._model, self._data, q, qd, y)
        return tau if residual is None else tau + residual
