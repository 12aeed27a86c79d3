"""The decentralized controllers of the notes' chapter 4 and 5.1.1 designed from a drive train (issue 21).

With a drive on (robot_envs.sim.drive.DriveTrain: reduction n, rotor inertia J_m, for "elastic" the stiffness k_el),
an env builds these in place of `pid`, `pi_cascade`, `feedforward` (robot_envs.envs.drive_setup.DRIVE_CONTROLLERS):
same laws as baselines.joint, gains from baselines.decentralized_design instead of the (ω_n, ζ) spec. J_l = diag B(q₀)
of the controller's model. Speed loop: ω_cv = `omega_cv`, default DEFAULT_OMEGA_CV capped, for an elastic
transmission, at 0.7 ω_z per joint; position loop ω_cp = `omega_cp`, default ω_cv/10.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines import decentralized_design as D
from baselines.joint import PID, CascadeGains, PICascade, PIDGains
from robot_envs.core.control import JointReference

#: The rigid design's speed-loop crossover (rad/s): ω_cv·dt = 0.2 at the 1 kHz physics rate (a digital loop keeps
#: ω_cv below about a tenth of its sampling rate ω_s = 2π/dt ≈ 6300 rad/s), far below the current loop's 3000 rad/s.
DEFAULT_OMEGA_CV = 200.0


@dataclass(frozen=True)
class DriveGains(CascadeGains):
    """CascadeGains plus the drive design: drive (the env's DriveTrain), omega_cv, omega_cp (rad/s; default
    DEFAULT_OMEGA_CV — elastic: min with 0.7 ω_z — and ω_cv/10), zero_ratio (the PI zero at zero_ratio·ω_cv).
    omega_n and zeta are unused; explicit kp, kv, ki (joint side) override the design."""

    drive: Any = None
    omega_cv: float | None = None
    omega_cp: float | None = None
    zero_ratio: float = D.DEFAULT_ZERO_RATIO


def drive_design(drive, link_inertia, omega_cv=None, omega_cp=None, zero_ratio=D.DEFAULT_ZERO_RATIO, k_ff=1.0) -> D.CascadeDesign:
    """The motor-side P/PI design per joint for a DriveTrain and J_l (kg·m², per joint)."""
    if drive is None:
        raise ValueError("a drive controller needs drive= (the env's DriveTrain); use drive='rigid' or 'elastic' in the env")
    J_l = np.asarray(link_inertia, float)
    if omega_cv is None:
        omega_cv = np.full(len(J_l), DEFAULT_OMEGA_CV)
        if drive.kind == "elastic":
            omega_cv = np.minimum(omega_cv, D.elastic_speed_bandwidth(drive.k_el, J_l, drive.ratio))
    omega_cv = np.broadcast_to(np.asarray(omega_cv, float), J_l.shape)
    omega_cp = omega_cv / 10.0 if omega_cp is None else np.broadcast_to(np.asarray(omega_cp, float), J_l.shape)
    return D.cascade(drive.J_m, J_l, drive.ratio, omega_cv, omega_cp, zero_ratio, k_ff)


class DriveCascade(PICascade):
    """P/PI cascade (baselines.joint.PICascade's law, v_e = K_P q̃ + k_ff q̄̇ − q̇, τ = K_V v_e + K_I ∫v_e) with the
    notes' 4.3 design: K_P = ω_cp, K_V = n² ω_cv (J_m + J_l/n²), K_I = K_V · zero_ratio · ω_cv."""

    Gains = DriveGains

    def setup(self):
        g = self.gains
        self.design = drive_design(g.drive, self.b, g.omega_cv, g.omega_cp, g.zero_ratio, g.k_ff)
        kp, kv, ki = D.joint_side(self.design, g.drive.ratio)
        self.kp, self.kv, self.ki = self._gain("kp", kp), self._gain("kv", kv), self._gain("ki", ki)


#: What DriveFeedforward adds to the cascade (DriveFeedforwardGains.compensation).
COMPENSATIONS = ("model", "d_hat")


@dataclass(frozen=True)
class DriveFeedforwardGains(DriveGains):
    """DriveGains plus compensation: "model" (default) — the drive's inverse model on the desired trajectory (d̂, the
    rotors' and the average link inertia, the motor friction; elastic: the transmission's twist); "d_hat" — d̂ alone,
    the notes' 5.1.1 as written. precompute: the open-loop part computed once per episode on the whole desired
    trajectory the env hands over (`DriveFeedforward.plan_episode`) instead of at every call (default False)."""

    compensation: str = "model"
    precompute: bool = False

    def __post_init__(self):
        if self.compensation not in COMPENSATIONS:
            raise ValueError(f"unknown compensation {self.compensation!r}; choose one of: {', '.join(COMPENSATIONS)}")


class DriveFeedforward(DriveCascade):
    """The decentralized P/PI plus an open-loop torque computed on the desired trajectory (q̄, q̄̇, q̄̈), joint side
    (θ = q_m/n the motor angle seen from the joint, τ_J = B(q̄)q̄̈ + C(q̄, q̄̇)q̄̇ + g(q̄) by RNEA):

    - "d_hat" (the notes' 5.1.1): τ = cascade(q̄, q̄̇) + d̂, d̂ = τ_J − B̄ q̄̈, B̄ = diag B(q₀) — the disturbance d of
      eq. 4.2 only; the SISO plant (J_m + B̄/n²) s the cascade was designed for is left to the feedback's lag.
    - "model": the SISO plant fed forward too (decentralized feedforward compensation, Siciliano et al. 2009, ch. 8):
      τ = cascade(θ̄, θ̄̇) + n²J_m θ̄̈ + n²D_m θ̄̇ + τ_J — for a rigid transmission θ̄ = q̄, the whole arm-with-rotors
      inverse dynamics. For an elastic one the link moves only once the transmission is twisted by τ_J: θ̄ = q̄ + φ̄,
      K φ̄ + D φ̄̇ = τ_J (K = n²k_el, D = n²d_el, joint side), φ̄ ≈ τ_J/K − (D/K²) τ̇_J — the elastic-joint
      feedforward of Spong (1987) and De Luca (2000), the motor reference from the link reference plus τ/K. τ̇_J and
      τ̈_J by second-order backward differences of τ_J over the controller's calls (one per dt; zero for the first).

    The open-loop part — τ_J, hence d̂ or the model's torque and the (twisted, sensed-speed) reference the cascade
    follows — depends on the desired trajectory only. With `precompute=True` it is computed once per episode, on the
    whole trajectory: JointTracking hands it to `plan_episode(reference)` after `reset()` (samples k at t = k dt, dt
    this controller's period), and a call at time t takes sample k = round(t/dt) of the plan — the RNEA and the
    differences are not evaluated per call, and the `reference` argument is not read (it is the plan's sample k). The
    torque equals the per-call law's to rounding (the open-loop terms are summed before the feedback is added), the
    elastic rates too when the calls are the plan's samples in order, as in the env."""

    Gains = DriveFeedforwardGains

    def setup(self):
        super().setup()
        d = self.gains.drive
        self._armature, self._friction = d.armature, d.reflected_friction
        self._elastic = d.kind == "elastic"
        if self._elastic:
            self._stiffness, self._damping = d.ratio**2 * d.k_el, d.ratio**2 * d.d_el

    def reset(self):
        super().reset()
        self._history = []  # τ_J at the last calls, newest last (elastic "model")
        self._plan = None  # precompute: (cascade reference q, q̇, open-loop torque) per sample of the episode

    def plan_episode(self, reference: JointReference) -> None:
        """The episode's desired trajectory, arrays (N, n) sampled at t_k = k dt (the env calls this after reset());
        with `precompute` the open-loop part is computed here for every sample, else nothing is done."""
        if not self.gains.precompute:
            return
        q, qd, qdd = (np.asarray(a, float) for a in reference)
        tau_j = np.array([self._rnea(self._model, self._data, *sample) for sample in zip(q, qd, qdd)])
        if self.gains.compensation == "d_hat":
            self._plan = (q, qd, tau_j - self.b * qdd)
            return
        if self._elastic:
            rate, accel = np.zeros_like(tau_j), np.zeros_like(tau_j)
            # the per-call backward differences, from the fourth sample on
            f0, f1, f2, f3 = tau_j[3:], tau_j[2:-1], tau_j[1:-2], tau_j[:-3]
            rate[3:], accel[3:] = (3 * f0 - 4 * f1 + f2) / (2 * self.dt), (2 * f0 - 5 * f1 + 4 * f2 - f3) / self.dt**2
            K, D = self._stiffness, self._damping
            q, qd, qdd = q + tau_j / K - D / K**2 * rate, qd + rate / K - D / K**2 * accel, qdd + accel / K
        self._plan = (q, qd - 0.5 * self.dt * qdd, self._armature * qdd + self._friction * qd + tau_j)

    def _rates(self, tau_j):
        """(τ̇_J, τ̈_J) by second-order backward differences (zeros until four values are known)."""
        h = self._history
        h.append(tau_j)
        if len(h) > 4:
            del h[0]
        if len(h) < 4:
            return np.zeros_like(tau_j), np.zeros_like(tau_j)
        f0, f1, f2, f3 = h[3], h[2], h[1], h[0]
        dt = self.dt
        return (3 * f0 - 4 * f1 + f2) / (2 * dt), (2 * f0 - 5 * f1 + 4 * f2 - f3) / dt**2

    def torque(self, state, ref):
        if self.gains.precompute:
            if self._plan is None:
                raise ValueError("DriveFeedforward(precompute=True) needs the episode's desired trajectory before its first call: "
                                 "plan_episode(reference) after reset() (JointTracking-v0 does it), or precompute=False")
            q, qd, open_loop = self._plan
            k = round(state.t / self.dt)
            return super().torque(state, JointReference(q[k], qd[k], None)) + open_loop[k]
        tau_j = self._rnea(self._model, self._data, ref.q, ref.qd, ref.qdd)
        if self.gains.compensation == "d_hat":
            return super().torque(state, ref) + tau_j - self.b * ref.qdd
        if self._elastic:
            rate, accel = self._rates(tau_j)
            K, D = self._stiffness, self._damping
            ref = JointReference(ref.q + tau_j / K - D / K**2 * rate, ref.qd + rate / K - D / K**2 * accel, ref.qdd + accel / K)
        # The speed the sensor reports along the reference: a backward difference, q̄̇ − (dt/2) q̄̈ (see the docstring).
        sensed = JointReference(ref.q, ref.qd - 0.5 * self.dt * ref.qdd, ref.qdd)
        return super().torque(state, sensed) + self._armature * ref.qdd + self._friction * ref.qd + tau_j


@dataclass(frozen=True)
class DrivePIDGains(PIDGains):
    """PIDGains plus the drive design (as DriveGains); explicit kp, ki, kd (joint side) override it."""

    drive: Any = None
    omega_cv: float | None = None
    omega_cp: float | None = None
    zero_ratio: float = D.DEFAULT_ZERO_RATIO


class DrivePID(PID):
    """The notes' 4.3.1.4, position measured only: the PID on q̃ equal to the P/PI with the speed differentiated
    from the position, K_P = n²(k_pv k_pp + k_iv), K_I = n² k_iv k_pp, K_D = n² k_pv (joint side)."""

    Gains = DrivePIDGains

    def setup(self):
        g = self.gains
        self.design = drive_design(g.drive, self.b, g.omega_cv, g.omega_cp, g.zero_ratio)
        n2 = np.asarray(g.drive.ratio, float) ** 2
        kp, ki, kd = (n2 * k for k in D.position_only_pid(self.design))
        self.kp, self.ki, self.kd = self._gain("kp", kp), self._gain("ki", ki), self._gain("kd", kd)
