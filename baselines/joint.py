"""Joint-space controllers of the notes (decentralized and centralized control).

Notation: q̃ = q̄ − q, q̃̇ = q̄̇ − q̇; b = diag B(q₀). Every class is built as Cls(model, dt, **gains), has
`reset()` and `__call__(state, reference, residual=None) -> τ` (N·m); a residual torque is added to τ.
Default gains come from one spec (ω_n, ζ) through baselines.gains.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Sequence

import numpy as np
import pinocchio as pin
from scipy.linalg import solve_continuous_lyapunov

from baselines import gains as G
from baselines.base import BaseController
from robot_envs.core.control import JointReference, JointState, per_joint
from robot_envs.core.seeds import TUNING_SEEDS

Vector = Sequence[float] | None


@dataclass(frozen=True)
class PDGains:
    """omega_n (rad/s), zeta: the closed-loop spec (default: the robot's, baselines.gains.ROBOT_SPECS);
    kp (N·m/rad), kd (N·m·s/rad): explicit per-joint torque-level gains that override the spec."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "N·m/rad", "kd": "N·m·s/rad"}

    omega_n: float | None = None
    zeta: float | None = None
    kp: Vector = None
    kd: Vector = None


class _JointController(BaseController):
    Gains = PDGains

    def bind(self, model) -> None:
        super().bind(model)
        #: b = diag B(q₀), the inertia each joint sees at the nominal posture (kg·m²).
        self.b = np.diag(model.inertia_matrix(model.home)).copy()
        self._rnea = pin.rnea

    def torque(self, state: JointState, ref: JointReference) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, state: JointState, reference: JointReference, residual: np.ndarray | None = None) -> np.ndarray:
        tau = self.torque(state, reference)
        return tau if residual is None else tau + residual

    def _gain(self, name: str, derived: np.ndarray) -> np.ndarray:
        """The gain the user gave in `name` (scalar or per joint), else the one derived from the spec."""
        value = getattr(self.gains, name)
        return derived if value is None else per_joint(value, self.n, f"gain '{name}'")

    def _torque_pd(self) -> tuple[np.ndarray, np.ndarray]:
        kp, kd = G.pd(self.spec, self.b)
        return self._gain("kp", kp), self._gain("kd", kd)


@dataclass(frozen=True)
class PIDGains:
    """omega_n (rad/s), zeta: spec; kp (N·m/rad), ki (N·m/(rad·s)), kd (N·m·s/rad): explicit overrides."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "N·m/rad", "ki": "N·m/(rad·s)", "kd": "N·m·s/rad"}

    omega_n: float | None = None
    zeta: float | None = None
    kp: Vector = None
    ki: Vector = None
    kd: Vector = None


class PID(_JointController):
    """Independent joint PID: τ = K_P q̃ + K_I ∫q̃ dt + K_D q̃̇ (gravity and coupling are disturbances)."""

    Gains = PIDGains

    def setup(self):
        kp, ki, kd = G.pid(self.spec, self.b)
        self.kp, self.ki, self.kd = self._gain("kp", kp), self._gain("ki", ki), self._gain("kd", kd)

    def reset(self):
        super().reset()
        self.integral = np.zeros(self.n)

    def torque(self, state, ref):
        e = ref.q - state.q
        self.integral += e * self.dt
        return self.kp * e + self.ki * self.integral + self.kd * (ref.qd - state.qd)


@dataclass(frozen=True)
class CascadeGains:
    """omega_n (rad/s), zeta: spec; k_ff: velocity feed-forward (1 = full); kp (1/s) position gain, kv
    (N·m·s/rad) and ki (N·m/rad) velocity PI gains: explicit overrides."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "1/s", "kv": "N·m·s/rad", "ki": "N·m/rad"}

    omega_n: float | None = None
    zeta: float | None = None
    k_ff: float = 1.0
    kp: Vector = None
    kv: Vector = None
    ki: Vector = None


class PICascade(_JointController):
    """P position / PI velocity cascade: v_e = K_P q̃ + k_ff q̄̇ − q̇, τ = K_V v_e + K_I ∫v_e dt."""

    Gains = CascadeGains

    def setup(self):
        kp, kv, ki = G.pi_cascade(self.spec, self.b)
        self.kp, self.kv, self.ki = self._gain("kp", kp), self._gain("kv", kv), self._gain("ki", ki)

    def reset(self):
        super().reset()
        self.integral = np.zeros(self.n)

    def torque(self, state, ref):
        ve = self.kp * (ref.q - state.q) + self.gains.k_ff * ref.qd - state.qd
        self.integral += ve * self.dt
        return self.kv * ve + self.ki * self.integral


class FeedforwardCompensation(_JointController):
    """Decentralized PD + feed-forward computed on the desired trajectory:
    τ = d̂ + K_P q̃ + K_D q̃̇, d̂ = B(q̄) q̄̈ + n(q̄, q̄̇)."""

    def setup(self):
        self.kp, self.kd = self._torque_pd()

    def torque(self, state, ref):
        return self._rnea(self._model, self._data, ref.q, ref.qd, ref.qdd) + self.kp * (ref.q - state.q) + self.kd * (ref.qd - state.qd)


class PDGravity(_JointController):
    """PD with gravity compensation: τ = g(q) + K_P q̃ + K_D q̃̇ (at a fixed set-point, the notes'
    τ = g(q) + K_P q̃ − K_D q̇)."""

    def setup(self):
        self.kp, self.kd = self._torque_pd()

    def torque(self, state, ref):
        return pin.computeGeneralizedGravity(self._model, self._data, state.q) + self.kp * (ref.q - state.q) + self.kd * (ref.qd - state.qd)


@dataclass(frozen=True)
class InverseDynamicsGains:
    """omega_n (rad/s), zeta: spec; kp (1/s²), kd (1/s): explicit acceleration-level overrides."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "1/s²", "kd": "1/s"}

    omega_n: float | None = None
    zeta: float | None = None
    kp: Vector = None
    kd: Vector = None


class ComputedTorque(_JointController):
    """Inverse dynamics with decoupled PD: τ = B(q) y + n(q, q̇), y = q̄̈ + K_D q̃̇ + K_P q̃."""

    Gains = InverseDynamicsGains

    def setup(self):
        kp, kd = G.pd(self.spec, np.ones(self.n))
        self.kp, self.kd = self._gain("kp", kp), self._gain("kd", kd)

    def outer_loop(self, state, ref) -> np.ndarray:
        """y = q̄̈ + K_D q̃̇ + K_P q̃ (resolved acceleration)."""
        return ref.qdd + self.kd * (ref.qd - state.qd) + self.kp * (ref.q - state.q)

    def torque(self, state, ref):
        return self._rnea(self._model, self._data, state.q, state.qd, self.outer_loop(state, ref))

    def __call__(self, state, reference, residual=None):
        # The hot path of every env step: one call deep, B(q)y + n(q, q̇) by a single RNEA.
        tau = self._rnea(self._model, self._data, state.q, state.qd, self.outer_loop(state, reference))
        return tau if residual is None else tau + residual


@dataclass(frozen=True)
class RobustGains:
    """omega_n (rad/s), zeta: spec of the nominal loop; rho (rad/s²): a constant bound on the uncertainty ‖η‖,
    default rho_margin × the largest ‖η‖ along the tuning seeds' references for an unmodelled end-effector load
    of `uncertainty_payload` kg (the margin covers η's growth off the reference, see _size_rho);
    bound: "constant" (ρ as above) or "state_dependent" (the notes' ρ(‖ξ‖) = β₀ + β₁‖ξ‖ + β₂‖ξ‖², see
    _size_betas; rho and rho_margin are then unused);
    inertia_estimate: "model" (B̂ = the model's B(q)) or "constant" (the notes' B̂ = 2/(B_M + B_m) I, B_m, B_M the
    bounds of eig B⁻¹ for payloads 0 … uncertainty_payload along the tuning references; n̂ stays the model's);
    layer_gain_dt: the gain inside the boundary layer times dt (sets ε; stability needs < 2);
    sliding_slope (1/s): P is chosen so that z ∝ q̃̇ + λq̃ with λ = sliding_slope (default ω_n)."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"kp": "1/s²", "kd": "1/s", "rho": "rad/s²", "eps": "(units of z)", "alpha": "(max ‖I − B⁻¹B̂‖ with the sizing payload; the notes need < 1)"}

    omega_n: float | None = None
    zeta: float | None = None
    rho: float | None = None
    uncertainty_payload: float = 3.0
    rho_margin: float = 2.0
    bound: str = "constant"
    inertia_estimate: str = "model"
    layer_gain_dt: float = 0.2
    sliding_slope: float | None = None


#: Samples per tuning-seed reference for the robust law's sizing (every 0.25 s of the 10 s references).
_SIZING_SAMPLES = 41


class RobustInverseDynamics(ComputedTorque):
    """Robust inverse dynamics: τ = B̂(q)(q̄̈ + K_D q̃̇ + K_P q̃ + w) + n̂, w = ρ z/‖z‖ (ρ z/ε inside
    ‖z‖ < ε), z = DᵀQξ, ξ = [q̃; q̃̇], H̃ᵀQ + QH̃ = −P; ρ constant or ρ(‖ξ‖) = β₀ + β₁‖ξ‖ + β₂‖ξ‖².

    ε = ρ₀ q22 dt / layer_gain_dt (ρ₀ = ρ, or β₀), so the gain inside the layer on q̃̇ is layer_gain_dt/dt at
    ξ = 0 and layer_gain_dt·ρ(‖ξ‖)/β₀ /dt with the state-dependent bound (discrete-stable while that stays < 2;
    the notes' ε is a constant). Every sup the sizing needs is a max over samples of the tuning seeds'
    references (and of the joint box for the load's n), not a proof."""

    Gains = RobustGains

    def setup(self):
        g, n = self.gains, self.n
        if not 0 < g.layer_gain_dt < 2:
            raise ValueError(f"layer_gain_dt must be in (0, 2) for a stable boundary layer, got {g.layer_gain_dt}")
        if g.bound not in ("constant", "state_dependent"):
            raise ValueError(f"bound must be 'constant' or 'state_dependent', got {g.bound!r}")
        if g.inertia_estimate not in ("model", "constant"):
            raise ValueError(f"inertia_estimate must be 'model' or 'constant', got {g.inertia_estimate!r}")
        self.kp, self.kd = G.pd(self.spec, np.ones(n))
        lam = g.sliding_slope if g.sliding_slope is not None else self.spec.omega_n
        if not 0 < lam < 2 * self.spec.zeta * self.spec.omega_n:
            raise ValueError(f"sliding_slope must be in (0, 2ζω_n) so that P > 0, got {lam}")
        # Scalar Lyapunov solution: q12 = p1/(2kp), q22 = (q12 + p2/2)/kd; q12/q22 = λ needs p2 = p1 (kd−λ)/(λ kp).
        p1 = 1.0
        p2 = p1 * (self.kd[0] - lam) / (lam * self.kp[0])
        self.P = np.diag(np.r_[np.full(n, p1), np.full(n, p2)])
        h = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(self.kp), -np.diag(self.kd)]])
        self.Q = solve_continuous_lyapunov(h.T, -self.P)
        self.DtQ = self.Q[n:, :].copy()
        if not g.rho_margin >= 1:
            raise ValueError(f"rho_margin must be >= 1, got {g.rho_margin}")
        if not g.uncertainty_payload >= 0:
            raise ValueError(f"uncertainty_payload must be >= 0 kg, got {g.uncertainty_payload}")
        self._loaded = self.model.perturbed(payload_mass=g.uncertainty_payload)
        self._states = G.reference_states(self.model, seeds=TUNING_SEEDS, samples=_SIZING_SAMPLES)
        #: (B_m, B_M): bounds of eig B(q)⁻¹ for payloads from 0 to uncertainty_payload (B grows with the load's
        #: mass, so the extremes are at the two ends); only the constant B̂ and the state-dependent ρ need them.
        needs_bounds = g.inertia_estimate == "constant" or g.bound == "state_dependent"
        self.inverse_inertia_bounds = self._inverse_inertia_bounds() if needs_bounds else None
        #: B̂ = b̂ I with b̂ = 2/(B_M + B_m) (kg·m²), or None for the model's B(q).
        self.b_hat = 2.0 / sum(self.inverse_inertia_bounds) if g.inertia_estimate == "constant" else None
        self.alpha = float("nan")
        self.betas = None
        if g.bound == "state_dependent":
            self.betas = self._size_betas()
            self.rho = self.betas[0]
        else:
            self.rho = float(g.rho) if g.rho is not None else g.rho_margin * self._size_rho()
        # Inside the layer w = (ρ/ε) z; its gain on q̃̇ is (ρ/ε)·q22, kept at layer_gain_dt/dt.
        q22 = float(np.max(np.diag(self.DtQ[:, n:])))
        self.eps = self.rho * q22 * self.dt / g.layer_gain_dt

    def _inertia_estimate(self, q) -> np.ndarray:
        return self.b_hat * np.eye(self.n) if self.b_hat is not None else self.model.inertia_matrix(q)

    def _inverse_inertia_bounds(self) -> tuple[float, float]:
        low, high = np.inf, 0.0
        for q in self._states[0]:
            low = min(low, 1.0 / np.linalg.eigvalsh(self._loaded.inertia_matrix(q)).max())
            high = max(high, 1.0 / np.linalg.eigvalsh(self.model.inertia_matrix(q)).min())
        return float(low), float(high)

    def _mismatch(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(B, I − B⁻¹B̂) at q, B the loaded plant's."""
        b_true = self._loaded.inertia_matrix(q)
        return b_true, np.eye(self.n) - np.linalg.solve(b_true, self._inertia_estimate(q))

    def _size_rho(self) -> float:
        """max ‖η‖ over the tuning references' states for a plant carrying the unmodelled payload: on the
        reference (y = q̄̈) the notes' η = (I − B⁻¹B̂) q̄̈ + B⁻¹(n − n̂), B and n the loaded plant's.

        Off the reference η also carries (I − B⁻¹B̂)(K_D q̃̇ + K_P q̃ + w); with a payload ‖I − B⁻¹B̂‖ exceeds 1
        on the Panda and the iiwa, so the notes' sufficient condition (α < 1) cannot hold and no ρ is
        guaranteed: the margin applied by the caller is a heuristic, not a bound."""
        worst, self.alpha = 0.0, 0.0
        for q, qd, qdd in zip(*self._states):
            b_true, mismatch = self._mismatch(q)
            n_error = self._loaded.nonlinear_effects(q, qd) - self.model.nonlinear_effects(q, qd)
            worst = max(worst, float(np.linalg.norm(mismatch @ qdd + np.linalg.solve(b_true, n_error))))
            #: α = max ‖I − B⁻¹B̂‖₂ along the references: the notes' robust law needs α < 1.
            self.alpha = max(self.alpha, float(np.linalg.norm(mismatch, 2)))
        return worst

    def _size_betas(self) -> np.ndarray:
        """(β₀, β₁, β₂) of ρ(‖ξ‖) as in the notes: ‖η‖ ≤ α(Q_M + ‖K‖‖ξ‖ + ρ) + B_M Φ(‖ξ‖) < ρ gives
        β₀ = (αQ_M + B_M α₀)/(1−α), β₁ = (α‖K‖ + B_M α₁)/(1−α), β₂ = B_M α₂/(1−α), with Q_M = sup‖q̄̈‖,
        B_M = sup‖B⁻¹‖, α = sup‖I − B⁻¹B̂‖ and Φ = α₀ + α₁‖ξ‖ + α₂‖ξ‖² ≥ ‖ñ‖.

        ñ = n̂ − n is the load's n, −(g_L(q) + C_L(q, q̇)q̇), so ‖ñ‖ ≤ g_M + c_M‖q̇‖² with g_M = sup‖g_L‖,
        c_M = sup over unit v of ‖C_L(q, v)v‖, and ‖q̇‖ ≤ V_M + ‖ξ‖ (V_M = sup‖q̄̇‖): α₀ = g_M + c_M V_M²,
        α₁ = 2c_M V_M, α₂ = c_M. Where α ≥ 1 (the model's B̂ with a payload on the Panda or the iiwa) no β
        satisfies the notes' inequality: the β's then bound only the uncertainty without the switching term's
        own mismatch, ‖(I − B⁻¹B̂)(q̄̈ + Kξ) − B⁻¹ñ‖ (1 in place of 1 − α), and `guaranteed` is False."""
        q_ref, qd_ref, qdd_ref = self._states
        self.alpha = max(float(np.linalg.norm(self._mismatch(q)[1], 2)) for q in q_ref)
        q_max = float(np.linalg.norm(qdd_ref, axis=1).max())
        v_max = float(np.linalg.norm(qd_ref, axis=1).max())
        b_max = self.inverse_inertia_bounds[1]
        # The load's n at postures off the references too: the references and uniform draws in the joint box.
        rng = np.random.default_rng(TUNING_SEEDS[0])
        postures = np.concatenate([q_ref, rng.uniform(self.model.lower, self.model.upper, (len(q_ref), self.n))])
        directions = np.concatenate([np.eye(self.n), rng.standard_normal((3 * self.n, self.n))])
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        g_max, c_max, zero = 0.0, 0.0, np.zeros(self.n)
        for q in postures:
            g_load = self._loaded.nonlinear_effects(q, zero) - self.model.nonlinear_effects(q, zero)
            g_max = max(g_max, float(np.linalg.norm(g_load)))
            for v in directions:
                c_load = self._loaded.nonlinear_effects(q, v) - self.model.nonlinear_effects(q, v) - g_load
                c_max = max(c_max, float(np.linalg.norm(c_load)))
        #: (α₀, α₁, α₂) of Φ(‖ξ‖) ≥ ‖ñ‖ (N·m, N·m per unit ‖ξ‖, per unit ‖ξ‖²).
        self.phi = np.array([g_max + c_max * v_max**2, 2.0 * c_max * v_max, c_max])
        self.guaranteed = self.alpha < 1.0
        gain_norm = float(np.sqrt(self.kp[0] ** 2 + self.kd[0] ** 2))  # ‖K‖₂ of K = [K_P K_D], both scalar × I
        scale = 1.0 / (1.0 - self.alpha) if self.guaranteed else 1.0
        return scale * np.array([self.alpha * q_max + b_max * self.phi[0], self.alpha * gain_norm + b_max * self.phi[1],
                                 b_max * self.phi[2]])

    def outer_loop(self, state, ref):
        e, ed = ref.q - state.q, ref.qd - state.qd
        xi = np.concatenate([e, ed])
        z = self.DtQ @ xi
        norm = float(np.sqrt(z @ z))
        if self.betas is None:
            rho = self.rho
        else:
            size = float(np.sqrt(xi @ xi))
            rho = self.betas[0] + size * (self.betas[1] + size * self.betas[2])
        w = z * (rho / max(norm, self.eps))
        return ref.qdd + self.kd * ed + self.kp * e + w

    def __call__(self, state, reference, residual=None):
        y = self.outer_loop(state, reference)
        if self.b_hat is None:
            tau = self._rnea(self._model, self._data, state.q, state.qd, y)
        else:
            tau = self.b_hat * y + pin.nonLinearEffects(self._model, self._data, state.q, state.qd)
        return tau if residual is None else tau + residual

    def torque(self, state, ref):
        return self(state, ref)


@dataclass(frozen=True)
class AdaptiveGains:
    """omega_n (rad/s), zeta: spec (Λ = ω_n, K_D = (2ζ−1)ω_n b: both error poles at ω_n when ζ = 1);
    adaptation_rate γ and normalization ν: K_π⁻¹ = γ I / (1 + ‖Y‖²_F / ν²); normalization=None gives the
    notes' constant K_π⁻¹ = γ I (the law of the notes' Lyapunov proof); friction: append the friction
    columns [diag q̇, diag sgn q̇] to Y and estimate F_v, F_s per joint from 0; friction_adaptation_rate: γ_f,
    their block of K_π⁻¹ (default γ); freeze_on_saturation: no update while the commanded τ exceeds an effort
    limit (the plant does not feel that τ, so adapting to it winds the estimate up)."""

    #: The units of the gains `robot-envs gains` prints: the controller's attributes of these names.
    UNITS: ClassVar[dict[str, str]] = {"lam": "1/s", "kd": "N·m·s/rad", "gamma": "", "nu": ""}
    #: `robot-envs tune`'s search beyond ω_n and ζ: the adaptation rates and whether to estimate friction (an engineer's
    #: switch for a plant with unmodelled joint friction).
    SEARCH: ClassVar[dict[str, tuple]] = {"adaptation_rate": ("log", 1.0, 100.0), "friction": ("choice", (False, True)),
                                          "friction_adaptation_rate": ("log", 1.0, 300.0)}

    omega_n: float | None = None
    zeta: float | None = None
    adaptation_rate: float = 10.0
    normalization: float | None = 10.0
    friction: bool = False
    friction_adaptation_rate: float | None = None
    freeze_on_saturation: bool = True


class AdaptiveInverseDynamics(_JointController):
    """Slotine–Li adaptive control: τ = Y(q, q̇, q̇_r, q̈_r) π̂ + K_D σ, π̂̇ = K_π⁻¹ Yᵀ σ, with
    q̇_r = q̄̇ + Λq̃, q̈_r = q̄̈ + Λq̃̇, σ = q̇_r − q̇.

    The notes' law is the constant gain K_π⁻¹ = γI (`normalization=None`): with it
    V = ½σᵀBσ + q̃ᵀΛK_Dq̃ + ½π̃ᵀK_ππ̃ has V̇ = −q̃̇ᵀK_Dq̃̇ − q̃ᵀΛK_DΛq̃ (tested on an exact run). With friction
    columns (`friction=True`, Y_f = [diag q̇, diag sgn q̇]) the plant τ = Yπ + F_v q̇ + F_s sgn q̇ stays linear in
    the parameters and the proof is unchanged, K_π⁻¹ = blockdiag(γI, γ_f I).

    Departure from the notes (the default): the gain is normalized, K_π⁻¹ = γI/(1 + ‖Y‖²_F/ν²) (the
    normalized gradient law of Ioannou & Sun, Robust Adaptive Control, ch. 8). The notes' Lyapunov proof does
    not cover it: with a time-varying gain V's π̃ term no longer cancels σᵀYπ̃ (and Ioannou & Sun's proof is
    for a different error signal), so V̇ ≤ 0 is not shown for it. Why it is the default: at 1 kHz a constant
    γI large enough to learn a 2 kg payload in seconds drives the light wrist links' inertia estimates
    through zero within one env step after a 0.2 rad step error (B̂ indefinite, divergence); the
    normalization bounds the per-step update where ‖Y‖ is large and leaves smooth tracking, where ‖Y‖ ≲ ν,
    close to the notes' law. Second departure: the update is frozen while the commanded torque exceeds an
    effort limit (the UR5 after a 0.2 rad step error saturates for 0.4 s, and adapting to torques the plant
    never received drove the error to 0.78 rad)."""

    Gains = AdaptiveGains

    def setup(self):
        if self.spec.zeta <= 0.5:
            raise ValueError(f"adaptive control needs zeta > 0.5 (K_D = (2ζ−1)ω_n b > 0), got {self.spec.zeta}")
        self.lam = self.spec.omega_n
        self.kd = (2 * self.spec.zeta - 1) * self.spec.omega_n * self.b
        self.gamma = float(self.gains.adaptation_rate)
        gamma_f = self.gains.friction_adaptation_rate
        self.gamma_f = self.gamma if gamma_f is None else float(gamma_f)
        nu = self.gains.normalization
        if self.gamma < 0 or self.gamma_f < 0 or (nu is not None and not nu > 0):
            raise ValueError(f"adaptation_rate and friction_adaptation_rate must be >= 0 and normalization > 0 (or None), "
                             f"got {self.gamma}, {self.gamma_f}, {nu}")
        self.nu = nu
        self.inv_nu2 = 0.0 if nu is None else 1.0 / nu**2
        rigid = self.model.parameters()
        #: π̂ at reset: the model's inertial parameters, then F_v = F_s = 0 with friction columns.
        self.pi0 = np.concatenate([rigid, np.zeros(2 * self.n)]) if self.gains.friction else rigid
        #: K_π⁻¹'s diagonal (before normalization).
        self.rates = np.full(len(self.pi0), self.gamma)
        self.rates[len(rigid):] = self.gamma_f
        self.effort = np.where(np.isfinite(self.model.effort_limit) & (self.model.effort_limit > 0), self.model.effort_limit, np.inf)

    def reset(self):
        super().reset()
        self.pi_hat = self.pi0.copy()

    def regressor(self, state, qd_r, qdd_r) -> np.ndarray:
        """Y(q, q̇, q̇_r, q̈_r), with the friction columns [diag q̇, diag sgn q̇] appended where asked."""
        y = self.model.slotine_li_regressor(state.q, state.qd, qd_r, qdd_r)
        return np.hstack([y, self.model.friction_regressor(state.qd)]) if self.gains.friction else y

    def __call__(self, state, reference, residual=None):
        e, ed = reference.q - state.q, reference.qd - state.qd
        lam_e = self.lam * e
        qd_r = reference.qd + lam_e
        qdd_r = reference.qdd + self.lam * ed
        sigma = ed + lam_e
        y = self.regressor(state, qd_r, qdd_r)
        tau = y @ self.pi_hat + self.kd * sigma
        if residual is not None:
            tau = tau + residual
        # The saturation test is on the torque actually commanded, residual included.
        # (The array methods rather than np.any and np.sum: the same reductions without their Python wrappers, per physics step.)
        if not (self.gains.freeze_on_saturation and (np.abs(tau) > self.effort).any()):
            self.pi_hat += (self.dt / (1.0 + self.inv_nu2 * float((y * y).sum()))) * self.rates * (y.T @ sigma)
        return tau

    def torque(self, state, ref):
        return self(state, ref)
