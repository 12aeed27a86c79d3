"""A drive train per joint beside PyBullet's links: DC motor, current loop, reduction, rigid or elastic transmission.

The notes' chapter 4 model, per joint (motor side; symbols of robot_envs.sim.drive_params):

    J_m q̈_m + D_m q̇_m = τ_m − τ_lm,   τ_m = K i,   J_l q̈_l = n τ_lm − τ_l
    rigid:   q_m = n q_l                 elastic: τ_lm = k_el(q_m − n q_l) + d_el(q̇_m − n q̇_l)
    current: L di/dt = V − R i − K q̇_m,  V = k_pi(i_ref − i) + ∫k_ii(i_ref − i), |V| ≤ V_max, |i_ref| ≤ i_max

The command is the joint-side torque a controller asks for, τ_c (N·m): the drive turns it into the current
reference i_ref = τ_c/(n K). The link side stays PyBullet's: the drive returns the joint torque τ_l to apply.

Coupling schemes (stepped once per physics step dt, before PyBullet's step, from the state the step starts from):

- current: the PI's zero on the electrical pole (k_pi = L ω_ci, k_ii = R ω_ci: the loop is ω_ci/(s + ω_ci)) and the
  back-EMF E = K q̇_m held over the step as the slow disturbance the integral rejects; the linear 2-state loop
  (i, PI integral) is discretized exactly (matrix exponential, zero-order hold on i_ref and E), so ω_ci dt ≫ 1 is
  stable; the torque over the step is K ī, ī the exact mean current of the step. Where the start-of-step voltage
  exceeds V_max the step is the RL circuit's exact response to ±V_max instead, integral frozen (anti-windup): the
  torque–speed line. current_bandwidth=None: an ideal current source, i = i_ref clipped to the current limit and to
  the torque–speed line (|V| = |R i + K q̇_m| ≤ V_max).
- rigid: PyBullet has no joint armature, and adding −n²J_m q̈ from an estimated q̈ is unstable once n²J_m exceeds
  the link's own inertia (a one-step-delayed negative inertia). Instead the drive asks the articulated-body
  algorithm of the plant's model with armature n²J_m (Pinocchio, `armature_dynamics`, built by the env) for the
  acceleration q̈ the arm with its rotors would have under τ_d = n τ_m − n²D_m q̇ (+ the plant-side disturbance),
  and applies τ_l = τ_d − n²J_m q̈: PyBullet's arm, armature-free, then accelerates by exactly that q̈. Exact at
  the step's start (no stability limit of its own); the motor state is q_m = n q_l. What PyBullet adds inside its
  step (Coulomb friction, contacts, joint limits) is not in that q̈ unless the caller passes an estimate as
  `external` (PegInHole: the last step's, `robot_envs.envs.drive_setup.unmodelled_torque`); without it such a
  force acts on the link without the rotors' inertia, and a static one loses the share n²J_m/(B + n²J_m) of the
  torque that holds it.
- elastic: the motor side is integrated here, semi-implicitly: q̇_m⁺ = (q̇_m + dt (τ_m − τ_lm)/J_m)/(1 + dt D_m/J_m),
  q_m⁺ = q_m + dt q̇_m⁺, with τ_lm from the start-of-step state of both sides; PyBullet gets τ_l = n τ_lm and takes
  its own semi-implicit Euler step. For the transmission's relative coordinate x = q_m − n q_l this is symplectic
  Euler with explicit damping, ẍ = −k_el c x − d_el c ẋ, c = 1/J_m + n²/J_l: stable iff
  (k_el c) dt² + 2 d_el c dt < 4 (`elastic_stability_number`). J_l is the posture-dependent link inertia; the env
  checks the number at diag B(q₀) against 0.8 × 4.

Cost: without saturation every part above but the ABA is linear in x = [i, z, (q_m, q̇_m); τ_c, (q,) q̇], so a step is
one product y = G x with G (the law written out, `DriveTrain._explicit`, probed once on unit vectors) whose last rows
are ±V/V_max at the step's start; a step where one exceeds 1 is `_explicit` with the saturation. The outputs (state,
link torque, ī, the elastic encoders q_m/n, q̇_m/n) are views of y, a new array each step.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from scipy.linalg import expm

from robot_envs.sim.drive_params import JointDrive

#: Where `elastic_stability_number` must stay, and the share of it a construction accepts (J_l varies with posture).
STABILITY_LIMIT = 4.0
STABILITY_MARGIN = 0.8


def elastic_stability_number(dt: float, k_el, d_el, J_m, J_l, n) -> np.ndarray:
    """(k_el c) dt² + 2 d_el c dt with c = 1/J_m + n²/J_l: the coupled step is stable below 4 (per joint)."""
    c = 1.0 / np.asarray(J_m, float) + np.asarray(n, float) ** 2 / np.asarray(J_l, float)
    return np.asarray(k_el) * c * dt**2 + 2.0 * np.asarray(d_el) * c * dt


def current_loop_gains(L, R, bandwidth):
    """(k_pi, k_ii) = (L ω_ci, R ω_ci): the PI's zero cancels the electrical pole R/L, closed loop ω_ci/(s + ω_ci)."""
    return np.asarray(L) * bandwidth, np.asarray(R) * bandwidth


def _current_step_matrix(L: float, R: float, kp: float, ki: float, dt: float) -> np.ndarray:
    """3×4 map [i, z, i_ref, E] → [i⁺, z⁺, ī] of the PI current loop over dt, inputs held (exact discretization)."""
    a = np.zeros((5, 5))
    # states i, z (the PI integral, V), s = ∫i dt; inputs i_ref, E (constant: zero rows)
    a[0, :] = [-(kp + R) / L, 1.0 / L, 0.0, kp / L, -1.0 / L]
    a[1, :] = [-ki, 0.0, 0.0, ki, 0.0]
    a[2, 0] = 1.0
    phi = expm(a * dt)
    rows = phi[[0, 1, 2]][:, [0, 1, 3, 4]]
    rows[2] /= dt  # ī = (s(dt) − s(0))/dt with s(0) = 0
    return rows


class DriveTrain:
    """The drive trains of an arm's joints: `reset(q, q̇)` at an episode start, `link_torque(τ_c, q, q̇)` once per physics
    step (then PyBullet's step), `measurements(q, q̇)` the motor-side sensors (q_m, q̇_m, i).

    Per step the drive is one linear map y = G x of x = [state; inputs] — state (i, z) of the current loop and, elastic,
    (q_m, q̇_m); inputs the clipped command τ_c and the link state (q,) q̇ — whenever no voltage saturates: G is the
    law written out (`_explicit`, the reference) probed once on unit vectors. Its last rows are ±V/V_max at the step's
    start; where one exceeds 1 the step is `_explicit` with the saturation instead. Rigid adds one ABA call."""

    def __init__(self, kind: str, drives: Sequence[JointDrive], dt: float,
                 armature_dynamics: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
                 link_inertia=None, command_limit=None):
        if kind not in ("rigid", "elastic"):
            raise ValueError(f"DriveTrain kind must be 'rigid' or 'elastic' (\"direct\" has no drive train), got {kind!r}")
        if not dt > 0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        if kind == "rigid" and armature_dynamics is None:
            raise ValueError("a rigid drive train needs armature_dynamics(q, q̇, τ) -> q̈ of the arm with armature n²J_m")
        self.kind, self.drives, self.dt, self.nj = kind, tuple(drives), float(dt), len(drives)
        arr = lambda f: np.array([f(d) for d in self.drives], dtype=float)  # noqa: E731
        self.ratio, self.J_m, self.D_m, self.K = arr(lambda d: d.n), arr(lambda d: d.J_m), arr(lambda d: d.D_m), arr(lambda d: d.K)
        self.k_el, self.d_el = arr(lambda d: d.k_el), arr(lambda d: d.d_el)
        self.R, self.L = arr(lambda d: d.motor.resistance), arr(lambda d: d.motor.inductance)
        self.V_max, self.i_max = arr(lambda d: d.motor.supply_voltage), arr(lambda d: d.i_max)
        #: n²J_m, n²D_m: the rotor's inertia and friction seen from the link (kg·m², N·m·s/rad).
        self.armature, self.reflected_friction = self.ratio**2 * self.J_m, self.ratio**2 * self.D_m
        self._to_current = 1.0 / (self.ratio * self.K)
        #: The command's ceiling (N·m, joint side): the current limit, i_ref = τ_c/(n K) clipped to ±i_max.
        self._tau_max = self.i_max * self.ratio * self.K
        self._tau_min = -self._tau_max
        #: The caller (Robot.apply_torque) clips τ_c to ±command_limit first: where that is within the drive's ceiling,
        #: the drive's own clip would change nothing and is skipped.
        self._clip = command_limit is None or bool(np.any(self._tau_max < np.asarray(command_limit, float)))
        self._armature_dynamics = armature_dynamics
        bandwidths = [d.current_bandwidth for d in self.drives]
        if any(b is None for b in bandwidths) and not all(b is None for b in bandwidths):
            raise ValueError("current_bandwidth must be None (ideal current) for every joint or for none")
        self.current_loop = bandwidths[0] is not None
        if self.current_loop:
            self.bandwidth = np.array(bandwidths, float)
            self.k_pi, self.k_ii = current_loop_gains(self.L, self.R, self.bandwidth)
            # (3, 4, nj): per joint the map [i, z, i_ref, E] → [i⁺, z⁺, ī]
            self._A = np.stack([_current_step_matrix(*p, self.dt) for p in zip(self.L, self.R, self.k_pi, self.k_ii)], axis=-1)
            self._decay = np.exp(-self.R / self.L * self.dt)
            self._mean_decay = (1.0 - self._decay) / (self.R / self.L * self.dt)
        if kind == "elastic":
            self._implicit = 1.0 / (1.0 + self.dt * self.D_m / self.J_m)
            if link_inertia is not None:
                number = elastic_stability_number(self.dt, self.k_el, self.d_el, self.J_m, link_inertia, self.ratio)
                bad = np.flatnonzero(number >= STABILITY_MARGIN * STABILITY_LIMIT)
                if bad.size:
                    raise ValueError(f"elastic drive unstable at dt = {self.dt} s on joints {bad.tolist()}: the stability number "
                                     f"(k_el c) dt² + 2 d_el c dt = {np.round(number[bad], 3).tolist()} must stay below "
                                     f"{STABILITY_MARGIN} × {STABILITY_LIMIT} (c = 1/J_m + n²/J_l); use a smaller physics_dt or a "
                                     f"softer 'stiffness' in drive_params")
        self._layout()
        # G by probing the law with saturation off (linear): column k is the step's response to the unit vector e_k.
        self._G = np.column_stack([self._explicit(e, saturate=False) for e in np.eye(self._nx)])
        self.reset(np.zeros(self.nj), np.zeros(self.nj))

    def _layout(self) -> None:
        """Slices of x (state then inputs) and y (the same state rows first, then outputs), blocks of nj."""
        state = (("i", "z") if self.current_loop else ()) + (("q_m", "qd_m") if self.kind == "elastic" else ())
        inputs = ("tau_c", "qd") if self.kind == "rigid" else ("tau_c", "q", "qd")
        outputs = ("tau_d", "i_mean") if self.kind == "rigid" else ("tau_l", "i_mean", "q_enc", "qd_enc")
        nj = self.nj
        block = lambda names, at=0: {name: slice(at + k * nj, at + (k + 1) * nj) for k, name in enumerate(names)}  # noqa: E731
        self._ns = len(state) * nj
        self._xs = block(state + inputs)
        self._ys = block(state + outputs + ("v_hi", "v_lo"))
        self._nx, self._ny = len(state + inputs) * nj, len(state + outputs + ("v_hi", "v_lo")) * nj
        self._v = slice(self._ys["v_hi"].start, self._ny)
        # the hot path's slices: x's link-state inputs (q: elastic only), y's link-side torque (rigid: τ_d before the ABA)
        self._q_at, self._qd_at = self._xs.get("q"), self._xs["qd"]
        self._tau_at = self._ys["tau_d" if self.kind == "rigid" else "tau_l"]

    # -- state ----------------------------------------------------------------------------------------
    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Motor on the link (q_m = n q, q̇_m = n q̇, no twist), zero current, the PI integral at the back-EMF."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        self._x = x = np.zeros(self._nx)
        xs = self._xs
        if self.current_loop:
            x[xs["z"]] = self.K * self.ratio * qd
        if self.kind == "elastic":
            x[xs["q_m"]], x[xs["qd_m"]] = self.ratio * q, self.ratio * qd
        self._tau_c = x[xs["tau_c"]]  # a view: the clipped command is written into x in place
        y = np.zeros(self._ny)
        y[:self._ns] = x[:self._ns]
        if self.kind == "elastic":
            y[self._ys["q_enc"]], y[self._ys["qd_enc"]] = q, qd
        self._y = y
        self._tau_l = np.zeros(self.nj)

    def _out(self, name: str) -> np.ndarray:
        return self._y[self._ys[name]]

    @property
    def current(self) -> np.ndarray:
        """i at the end of the last step (A)."""
        return self._out("i" if self.current_loop else "i_mean")

    @property
    def mean_current(self) -> np.ndarray:
        """ī over the last step (A): τ_m = K ī."""
        return self._out("i_mean")

    @property
    def integral(self) -> np.ndarray:
        """The current PI's integral (V); zeros for an ideal current source."""
        return self._out("z") if self.current_loop else np.zeros(self.nj)

    @property
    def tau_m(self) -> np.ndarray:
        """τ_m = K ī over the last step (N·m, motor side)."""
        return self.K * self._out("i_mean")

    @property
    def tau_l(self) -> np.ndarray:
        """τ_l over the last step (N·m, joint side): the torque the links were sent (the disturbance not included)."""
        return self._tau_l if self.kind == "rigid" else self._out("tau_l")

    @property
    def tau_lm(self) -> np.ndarray:
        """τ_lm over the last step (N·m, motor side): τ_l/n."""
        return self.tau_l / self.ratio

    def _motor_state(self, name: str) -> np.ndarray:
        if self.kind == "rigid":
            raise AttributeError(f"a rigid drive has no motor state of its own ({name} = n × the link's); use measurements(q, q̇)")
        return self._out(name)

    def _set_motor_state(self, name: str, value) -> None:
        self._motor_state(name)
        self._x[self._xs[name]] = value
        self._y = self._y.copy()  # views handed out before stay as they were
        self._y[self._ys[name]] = value

    q_m = property(lambda self: self._motor_state("q_m"), lambda self, v: self._set_motor_state("q_m", v),
                   doc="Elastic: the motor angle q_m (rad) at the end of the last step.")
    qd_m = property(lambda self: self._motor_state("qd_m"), lambda self, v: self._set_motor_state("qd_m", v),
                    doc="Elastic: the motor speed q̇_m (rad/s) at the end of the last step.")

    def measurements(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Motor-side sensors (q_m rad, q̇_m rad/s, i A) at the link state (q, q̇) (rigid: q_m = n q)."""
        if self.kind == "rigid":
            return self.ratio * q, self.ratio * qd, self.current
        return self.q_m, self.qd_m, self.current

    def encoders(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The motor encoders seen from the joint, (q_m/n, q̇_m/n): what a joint controller measures (rigid: q, q̇)."""
        if self.kind == "rigid":
            return q, qd
        return self._out("q_enc"), self._out("qd_enc")

    # -- one physics step ----------------------------------------------------------------------------
    def _current(self, i, z, i_ref, emf, saturate: bool):
        """(i⁺, z⁺, ī, V) of one step of the current loop (ideal source: i = i_ref, z = 0), V the voltage at the step's
        start; saturate: the RL circuit's exact response to ±V_max where |V| > V_max (integral frozen), or for the ideal
        source i clipped to the torque–speed line."""
        if not self.current_loop:
            voltage = self.R * i_ref + emf
            i = np.minimum(np.maximum(i_ref, (-self.V_max - emf) / self.R), (self.V_max - emf) / self.R) if saturate else i_ref
            return i, np.zeros(self.nj), i, voltage
        A = self._A
        i_new, z_new, i_mean = A[:, 0] * i + A[:, 1] * z + A[:, 2] * i_ref + A[:, 3] * emf
        voltage = self.k_pi * (i_ref - i) + z
        saturated = np.abs(voltage) > self.V_max
        if saturate and saturated.any():
            i_ss = (np.sign(voltage) * self.V_max - emf) / self.R
            i_new = np.where(saturated, i_ss + (i - i_ss) * self._decay, i_new)
            i_mean = np.where(saturated, i_ss + (i - i_ss) * self._mean_decay, i_mean)
            z_new = np.where(saturated, np.minimum(np.maximum(z, -self.V_max), self.V_max), z_new)
        return i_new, z_new, i_mean, voltage

    def _explicit(self, x: np.ndarray, saturate: bool = True) -> np.ndarray:
        """y of one step from x = [state; τ_c (clipped); (q;) q̇], the laws of the module docstring written out."""
        X = lambda name: x[self._xs[name]]  # noqa: E731
        n, y, ys = self.ratio, np.empty(self._ny), self._ys
        qd = X("qd")
        qd_m = n * qd if self.kind == "rigid" else X("qd_m")
        state = (X("i"), X("z")) if self.current_loop else (np.zeros(self.nj),) * 2
        i_new, z_new, i_mean, voltage = self._current(*state, X("tau_c") * self._to_current, self.K * qd_m, saturate)
        tau_m = self.K * i_mean
        if self.current_loop:
            y[ys["i"]], y[ys["z"]] = i_new, z_new
        y[ys["i_mean"]] = i_mean
        if self.kind == "rigid":
            y[ys["tau_d"]] = n * tau_m - self.reflected_friction * qd
        else:
            q_m = X("q_m")
            tau_lm = self.k_el * (q_m - n * X("q")) + self.d_el * (qd_m - n * qd)
            qd_m = (qd_m + self.dt * (tau_m - tau_lm) / self.J_m) * self._implicit
            q_m = q_m + self.dt * qd_m
            y[ys["q_m"]], y[ys["qd_m"]], y[ys["tau_l"]] = q_m, qd_m, n * tau_lm
            y[ys["q_enc"]], y[ys["qd_enc"]] = q_m / n, qd_m / n
        y[ys["v_hi"]] = voltage / self.V_max
        y[ys["v_lo"]] = -voltage / self.V_max
        return y

    def current_step(self, tau_c: np.ndarray, qd_m: np.ndarray) -> np.ndarray:
        """Step the current loop alone over dt at an imposed motor speed q̇_m (the motor's state untouched); return
        τ_m = K ī (N·m, motor side)."""
        i_ref = np.minimum(np.maximum(tau_c, self._tau_min), self._tau_max) * self._to_current
        x, y, xs, ys = self._x, self._y.copy(), self._xs, self._ys
        state = (x[xs["i"]], x[xs["z"]]) if self.current_loop else (np.zeros(self.nj),) * 2
        i_new, z_new, i_mean, _ = self._current(*state, i_ref, self.K * np.asarray(qd_m, float), True)
        if self.current_loop:
            x[xs["i"]], x[xs["z"]] = y[ys["i"]], y[ys["z"]] = i_new, z_new
        y[ys["i_mean"]] = i_mean
        self._y = y
        return self.K * i_mean

    def link_torque(self, tau_c: np.ndarray, q: np.ndarray, qd: np.ndarray, disturbance: np.ndarray | None = None,
                    external: np.ndarray | None = None) -> np.ndarray:
        """The joint torque τ_l (N·m) PyBullet must apply over the next step for the joint-side command τ_c, at the link
        state (q, q̇) the step starts from; `disturbance` is the plant-side torque added to τ_l (friction, noise), which
        the rigid coupling's q̈ must include; `external` the torque PyBullet adds on its own (contacts, Coulomb
        friction: an estimate, the last step's), which enters the rigid coupling's q̈ only. With `command_limit`
        given, τ_c must be within it."""
        x, command = self._x, self._tau_c
        if self._clip:
            np.minimum(tau_c, self._tau_max, out=command)
            np.maximum(command, self._tau_min, out=command)
        else:
            command[:] = tau_c
        if self._q_at is not None:
            x[self._q_at] = q
        x[self._qd_at] = qd
        y = self._G.dot(x)
        if max(y[self._v].tolist()) > 1.0:  # a voltage saturates: the law with its saturation
            y = self._explicit(x)
        x[:self._ns] = y[:self._ns]
        self._y = y
        if self._q_at is not None:
            return y[self._tau_at]
        tau_d = y[self._tau_at]
        load = tau_d if disturbance is None else tau_d + disturbance
        qdd = self._armature_dynamics(q, qd, load if external is None else load + external)
        self._tau_l = tau_l = tau_d - self.armature * qdd
        return tau_l
