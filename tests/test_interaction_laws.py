"""The interaction laws (baselines.interaction), one call at a time, against each law written out here in numpy from
model quantities (B, C q̇ + g, J, J̇q̇ of the Pinocchio model, checked in test_model / test_kinematics).

Every case is off its reference (x̃, x̃̇ ≠ 0), in a task frame R_t that is not the world's, with a selection Σ of both
kinds, a stiffness scale ≠ 1, γ ≠ 0 and γ_d ≠ 0, and every gain given explicitly and distinct per axis, so a wrong
sign, a gain off by a factor, a missing term or a gain on the wrong axis changes τ by far more than the tolerance.
Stateful laws are called three times, so the integrators and filters are checked too. No simulator.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import baselines
from baselines import gains as G
from robot_envs.core.control import INTERACTION_CONTROLLERS, REGISTRIES, InteractionReference, InteractionState, make_controller
from robot_envs.core.env_table import controller_names
from robot_envs.model import RobotModel

DT = 1e-3
ATOL = 1e-8
SIGMA = np.array([0.0, 1.0, 1.0, 0.0, 1.0, 0.0])


def _case(model, seed):
    rng = np.random.default_rng(seed)
    n = model.nq
    q = np.clip(model.home + rng.uniform(-0.3, 0.3, n), model.lower + 0.2, model.upper - 0.2)
    qd = rng.uniform(-0.5, 0.5, n)
    p, R = model.forward_kinematics(q)
    ref = InteractionReference(
        p=p + rng.uniform(-0.02, 0.02, 3), R=pin.exp3(rng.uniform(-0.1, 0.1, 3)) @ R, v=rng.uniform(-0.2, 0.2, 6),
        a=rng.uniform(-1.0, 1.0, 6), wrench=rng.uniform(-10.0, 10.0, 6), selection=SIGMA,
        frame=pin.exp3(np.array([0.3, -0.4, 0.5])), stiffness_scale=rng.uniform(0.5, 2.0, 6))
    return InteractionState(q, qd, 0.01 * seed, rng.uniform(-5.0, 5.0, 6)), ref


def _check(got, expected, wrong):
    np.testing.assert_allclose(got, expected, rtol=0, atol=ATOL)
    for name, value in wrong.items():
        margin = np.abs(value - expected).max()
        assert margin > 1e3 * ATOL, f"the test cannot tell the law from '{name}' (differ by {margin:.3g})"


class Written:
    """The model quantities of one state and the task-frame matrices of one reference, written out."""

    def __init__(self, model, state, ref, posture, null_omega):
        q, qd = state.q, state.qd
        self.B = model.inertia_matrix(q)
        self.n = model.coriolis_matrix(q, qd) @ qd + model.gravity(q)
        p, R = model.forward_kinematics(q)
        self.p, self.R = p, R
        self.J = model.jacobian(q)
        self.jdqd = model.jacobian_dot_times_qdot(q, qd)
        self.error = np.r_[ref.p - p, pin.log3(ref.R @ R.T)]
        self.verror = ref.v - self.J @ qd
        self.T = np.kron(np.eye(2), ref.frame)
        self.S = self.diag(ref.selection)
        self.pinv = self.J.T @ np.linalg.inv(self.J @ self.J.T)
        self.lam = np.linalg.inv(self.J @ np.linalg.inv(self.B) @ self.J.T)
        self.y0 = null_omega**2 * (posture - q) - 2 * null_omega * qd  # the robots' spec ζ = 1

    def diag(self, k):
        return self.T @ np.diag(k) @ self.T.T

    def resolved(self, a):
        return self.pinv @ a + (np.eye(len(self.y0)) - self.pinv @ self.J) @ self.y0

    def khatib(self, a, force):
        Jbar_t = self.lam @ self.J @ np.linalg.inv(self.B)
        return self.n + self.J.T @ (self.lam @ a + force) + (np.eye(len(self.y0)) - self.J.T @ Jbar_t) @ self.B @ self.y0


def _null(model):
    return dict(posture=model.home + 0.1, null_omega_n=4.0)


K = np.array([1500.0, 2500.0, 1800.0, 15.0, 25.0, 30.0])
M = np.array([4.0, 6.0, 3.0, 0.04, 0.07, 0.05])
ZETA = 0.8


def test_registry_names_the_env():
    assert REGISTRIES["PegInHole-v0"] is INTERACTION_CONTROLLERS
    assert set(INTERACTION_CONTROLLERS) == {"impedance", "impedance_no_ft", "admittance", "hybrid", "force_explicit",
                                            "force_implicit", "position"}
    assert set(INTERACTION_CONTROLLERS) <= set(controller_names())


def test_impedance_law(model):
    ctrl = baselines.make("impedance", model, DT, stiffness=K, mass=M, zeta=ZETA, **_null(model))
    for seed in range(3):
        state, ref = _case(model, seed)
        w = Written(model, state, ref, model.home + 0.1, 4.0)
        k = ref.stiffness_scale * K
        Md, Dd, Kd = w.diag(M), w.diag(2 * ZETA * np.sqrt(k * M)), w.diag(k)
        g, gd = state.wrench, w.S @ ref.wrench

        def law(drive, jt=True, Kd=Kd, Dd=Dd):
            a = np.linalg.solve(Md, Md @ ref.a + Dd @ w.verror + Kd @ w.error - Md @ w.jdqd - drive)
            return w.B @ w.resolved(a) + w.n + (w.J.T @ g if jt else 0)

        _check(ctrl(state, ref), law(g - gd), {
            "+γ in y": law(-g - gd), "no Jᵀγ": law(g - gd, jt=False), "γ_d not shifted": law(g),
            "γ_d on every axis": law(g - ref.wrench), "K_d ×0.1": law(g - gd, Kd=0.1 * Kd),
            "unscaled K_d": law(g - gd, Kd=w.diag(K)), "D_d ×0.1": law(g - gd, Dd=0.1 * Dd),
            "gains on world axes": law(g - gd, Kd=np.diag(k))})


def test_impedance_no_ft_law(model):
    ctrl = baselines.make("impedance_no_ft", model, DT, stiffness=K, mass=M, zeta=ZETA, **_null(model))
    for seed in range(3):
        state, ref = _case(model, seed)
        w = Written(model, state, ref, model.home + 0.1, 4.0)
        k = ref.stiffness_scale * K
        kp, kd = w.diag(k / M), w.diag(2 * ZETA * np.sqrt(k * M) / M)

        def law(ff=w.S @ ref.wrench, kp=kp, kd=kd):
            return w.B @ w.resolved(ref.a + kd @ w.verror + kp @ w.error - w.jdqd) + w.n + w.J.T @ ff

        _check(ctrl(state, ref), law(), {"no γ_d feed-forward": law(np.zeros(6)), "measured γ used": law(state.wrench),
                                         "K_P ×0.1": law(kp=0.1 * kp), "K_D sign": law(kd=-kd)})


def test_admittance_filter_and_inner_loop(model):
    w_inner = 40.0
    ctrl = baselines.make("admittance", model, DT, stiffness=K, mass=M, zeta=ZETA, motion_omega_n=w_inner, **_null(model))
    offset, rate = np.zeros(6), np.zeros(6)
    for seed in range(3):
        state, ref = _case(model, seed)
        w = Written(model, state, ref, model.home + 0.1, 4.0)
        k = ref.stiffness_scale * K
        Md, Dd, Kd = w.diag(M), w.diag(2 * ZETA * np.sqrt(k * M)), w.diag(k)
        acc = np.linalg.solve(Md, w.S @ ref.wrench - state.wrench - Dd @ rate - Kd @ offset)
        rate_new = rate + DT * acc
        offset_new = offset + DT * rate_new

        def law(o=offset_new, r=rate_new, a_o=acc):
            p_c, R_c = ref.p + o[:3], pin.exp3(o[3:]) @ ref.R
            e = np.r_[p_c - w.p, pin.log3(R_c @ w.R.T)]
            a = ref.a + a_o + 2 * w_inner * (ref.v + r - w.J @ state.qd) + w_inner**2 * e - w.jdqd
            return w.B @ w.resolved(a) + w.n

        expected = law()
        _check(ctrl(state, ref), expected, {"set-point not moved": law(np.zeros(6), np.zeros(6), np.zeros(6)),
                                            "offset the other way": law(-offset_new, -rate_new, -acc)})
        np.testing.assert_allclose(ctrl.diagnostics["admittance_offset"], offset_new, atol=1e-15)
        offset, rate = offset_new, rate_new
    assert np.abs(offset).max() > 1e-6


def test_position_law(model):
    kp, kd = np.array([900.0, 1600.0, 2500.0, 400.0, 900.0, 1200.0]), np.array([60.0, 80.0, 100.0, 40.0, 60.0, 70.0])
    ctrl = baselines.make("position", model, DT, kp=kp, kd=kd, **_null(model))
    for seed in range(3):
        state, ref = _case(model, seed)
        w = Written(model, state, ref, model.home + 0.1, 4.0)
        s = ref.stiffness_scale

        def law(KP=w.diag(s * kp), KD=w.diag(np.sqrt(s) * kd)):
            return w.B @ w.resolved(ref.a + KD @ w.verror + KP @ w.error - w.jdqd) + w.n

        _check(ctrl(state, ref), law(), {"unscaled K_P": law(KP=w.diag(kp)), "K_D ×0.1": law(KD=w.diag(0.1 * np.sqrt(s) * kd)),
                                         "with Jᵀγ": law() + w.J.T @ state.wrench})


MOTION_KP = np.array([900.0, 1600.0, 2500.0, 400.0, 900.0, 1200.0])
MOTION_KD = np.array([60.0, 80.0, 100.0, 40.0, 60.0, 70.0])


def _force_case(model, name, **gains):
    return baselines.make(name, model, DT, kp=MOTION_KP, kd=MOTION_KD, force_damping=70.0, **_null(model), **gains)


@pytest.mark.parametrize("name", ["hybrid", "force_explicit"])
def test_hybrid_and_explicit_force_laws(model, name):
    kpf, kif = 0.7, 15.0
    ctrl = _force_case(model, name, **({"force_kp": kpf, "force_ki": kif} if name == "hybrid" else {"force_ki": kif}))
    integral = np.zeros(6)
    for seed in range(3):
        state, ref = _case(model, seed)
        w = Written(model, state, ref, model.home + 0.1, 4.0)
        s = ref.stiffness_scale
        a_m = ref.a + w.diag(np.sqrt(s) * MOTION_KD) @ w.verror + w.diag(s * MOTION_KP) @ w.error
        desired = SIGMA * (w.T.T @ ref.wrench)
        error = desired - SIGMA * (w.T.T @ state.wrench)
        integral = integral + DT * error

        def law(sign=1.0, kv=70.0, ki=kif, kp=kpf, ff=1.0, project=True):
            a = (np.eye(6) - w.S) @ a_m if project else a_m
            a = a - kv * w.S @ w.J @ state.qd - w.jdqd
            f = ff * desired + kp * sign * error + ki * sign * integral if name == "hybrid" else ki * sign * integral
            return w.khatib(a, w.T @ (SIGMA * f))

        _check(ctrl(state, ref), law(), {"force error sign": law(-1.0), "no force damping": law(kv=0.0),
                                         "K_I ×0.1": law(ki=0.1 * kif), "motion on Σ axes": law(project=False)}
               | ({"no feed-forward": law(ff=0.0), "K_P ×0.1": law(kp=0.1 * kpf)} if name == "hybrid" else {}))


def test_implicit_force_law(model):
    spec = G.Spec(40.0, 1.0)
    kp, ki, kd = (np.full(6, float(v)) for v in G.pid(spec, 1.0))
    kpf, kif = 25.0, 150.0
    ctrl = baselines.make("force_implicit", model, DT, omega_n=40.0, force_kp=kpf, force_ki=kif, **_null(model))
    np.testing.assert_allclose([ctrl.kp, ctrl.ki, ctrl.kd], [kp, ki, kd])
    f_int, offset, rate, p_int = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)
    for seed in range(3):
        state, ref = _case(model, seed)
        w = Written(model, state, ref, model.home + 0.1, 4.0)
        s = ref.stiffness_scale
        error_f = SIGMA * (w.T.T @ (ref.wrench - state.wrench))
        f_int = f_int + DT * error_f
        lam = np.diag(w.T.T @ w.lam @ w.T)
        drive = (kpf * error_f + kif * f_int) / lam
        # The PID scaled as ω_n → √s ω_n (K_P s, K_D √s, K_I s^{3/2}), in the loop and in C(s) = 1/(K_D s² + K_P s + K_I).
        kps, kds, kis = s * kp, np.sqrt(s) * kd, s**1.5 * ki
        acc = (drive - kps * rate - kis * offset) / kds
        rate_new = SIGMA * (rate + DT * acc)
        offset_new = SIGMA * (offset + DT * rate_new)
        ow, rw = w.T @ offset_new, w.T @ rate_new
        e = np.r_[ref.p + ow[:3] - w.p, pin.log3(pin.exp3(ow[3:]) @ ref.R @ w.R.T)]
        p_int_new = p_int + DT * e

        def law(e=e, rw=rw, KI=w.diag(kis), pi=p_int_new, KD=w.diag(kds)):
            a = ref.a + KD @ (ref.v + rw - w.J @ state.qd) + w.diag(kps) @ e + KI @ pi - w.jdqd
            return w.B @ w.resolved(a) + w.n

        e0 = np.r_[ref.p - w.p, pin.log3(ref.R @ w.R.T)]
        _check(ctrl(state, ref), law(), {"set-point not moved": law(e0, np.zeros(6), pi=p_int + DT * e0),
                                         "no PID integral": law(KI=np.zeros((6, 6))),
                                         "K_D, K_I unscaled (only K_P scaled)": law(KI=w.diag(ki), KD=w.diag(kd))})
        f_int, offset, rate, p_int = f_int, offset_new, rate_new, p_int_new
    assert np.abs(offset[SIGMA == 1]).min() > 0 and np.all(offset[SIGMA == 0] == 0)


def test_force_states_reset_and_are_zero_off_the_selection(model):
    state, ref = _case(model, 0)
    for name in ("hybrid", "force_explicit", "force_implicit"):
        ctrl = baselines.make(name, model, DT)
        first = ctrl(state, ref)
        ctrl(state, ref)
        assert np.all(ctrl.force_integral[SIGMA == 0] == 0) and np.all(ctrl.force_integral[SIGMA == 1] != 0)
        ctrl.reset()
        np.testing.assert_array_equal(ctrl(state, ref), first)
        ctrl(state, ref._replace(selection=np.zeros(6)))  # every axis back to motion control: the force states clear
        assert not np.any(ctrl.force_integral) and not np.any(getattr(ctrl, "offset", 0.0))


def test_default_gains_are_the_documented_spec():
    model = RobotModel.from_urdf("panda")
    spec = G.interaction_spec("panda")
    imp = baselines.make("impedance", model, DT)
    np.testing.assert_allclose(imp.stiffness, [2000, 2000, 2000, 20, 20, 20])
    np.testing.assert_allclose(imp.mass, np.repeat(spec.stiffness, 3) / spec.omega_n**2)
    np.testing.assert_allclose(imp.damping, 2 * spec.zeta * np.sqrt(imp.stiffness * imp.mass))
    assert baselines.make("position", model, DT).spec.omega_n == spec.position_omega_n == 150.0
    assert baselines.make("hybrid", model, DT).spec.omega_n == spec.motion_omega_n
    assert baselines.make("force_explicit", model, DT).force_ki == spec.force_omega < spec.force_damping


def test_bad_gains_name_the_problem():
    model = RobotModel.from_urdf("panda")
    with pytest.raises(ValueError, match="stiffness must be a scalar, 2 values"):
        baselines.make("impedance", model, DT, stiffness=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="valid: .*force_ki"):
        baselines.make("force_explicit", model, DT, force_kp=1.0)
    with pytest.raises(ValueError, match="'impedance' is a PegInHole-v0 controller"):
        make_controller("impedance", model, DT)


# -- gaps found by scripts/mutation.sh interaction (mutants that survived the tests above) -----------------------
def test_default_gains_are_derived_from_the_spec_as_documented(model):
    """Each default that the tests above override: the null-space loop at ω_n/4 of the robot's joint spec
    (K_Pn = ω², K_Dn = 2ζω); the motion loops' K_P = ω_n², K_D = 2ζω_n with ζ = 1 (position: position_omega_n;
    hybrid: motion_omega_n) or the given ζ; M_d = K_d/ω_n² of a given ω_n; D_d = 2ζ√(K_d M_d) of the given ζ; the
    impedance's reported spec (√(K_d/M_d) of the first axis, ζ); admittance's inner loop at motion_omega_n (ζ = 1);
    force_implicit's k_If = k_Pf²/4 and its PID from (ω_n, ζ)."""
    s, joint = G.interaction_spec(model.name), G.closed_loop_spec(model.name)
    imp = baselines.make("impedance", model, DT)
    w = joint.omega_n / 4
    assert imp.kp_null == pytest.approx(w**2, rel=1e-12) and imp.kd_null == pytest.approx(2 * joint.zeta * w, rel=1e-12)
    pos = baselines.make("position", model, DT)
    np.testing.assert_allclose(pos.kp, s.position_omega_n**2, rtol=1e-12)
    np.testing.assert_allclose(pos.kd, 2 * s.position_omega_n, rtol=1e-12)
    pos = baselines.make("position", model, DT, omega_n=30.0, zeta=0.7)
    np.testing.assert_allclose([pos.kp, pos.kd], [np.full(6, 900.0), np.full(6, 2 * 0.7 * 30.0)], rtol=1e-12)
    assert (pos.spec.omega_n, pos.spec.zeta) == pytest.approx((30.0, 0.7))
    hyb = baselines.make("hybrid", model, DT)
    np.testing.assert_allclose([hyb.kp, hyb.kd], [np.full(6, s.motion_omega_n**2), np.full(6, 2 * s.motion_omega_n)], rtol=1e-12)
    imp = baselines.make("impedance", model, DT, stiffness=K, omega_n=25.0, zeta=ZETA)
    np.testing.assert_allclose(imp.mass, K / 25.0**2, rtol=1e-12)
    np.testing.assert_allclose(imp.damping, 2 * ZETA * np.sqrt(K * K / 25.0**2), rtol=1e-12)
    imp = baselines.make("impedance", model, DT, stiffness=K, mass=M, zeta=ZETA)
    assert (imp.spec.omega_n, imp.spec.zeta) == pytest.approx((np.sqrt(K[0] / M[0]), ZETA), rel=1e-12)
    adm = baselines.make("admittance", model, DT)
    np.testing.assert_allclose([adm.kp, adm.kd], [np.full(6, s.motion_omega_n**2), np.full(6, 2 * s.motion_omega_n)], rtol=1e-12)
    imp_f = baselines.make("force_implicit", model, DT, force_kp=12.0)
    assert imp_f.force_ki == pytest.approx(12.0**2 / 4, rel=1e-12)
    assert baselines.make("force_implicit", model, DT).force_kp == pytest.approx(s.force_omega)
    imp_f = baselines.make("force_implicit", model, DT, omega_n=30.0, zeta=0.6)
    kp, ki, kd = G.pid(G.Spec(30.0, 0.6), 1.0)
    np.testing.assert_allclose([imp_f.kp, imp_f.ki, imp_f.kd], [np.full(6, float(kp)), np.full(6, float(ki)), np.full(6, float(kd))], rtol=1e-12)


def test_a_translational_rotational_pair_is_three_values_each():
    model = RobotModel.from_urdf("panda")
    imp = baselines.make("impedance", model, DT, stiffness=(1000.0, 10.0), mass=(2.0, 0.02))
    np.testing.assert_allclose(imp.stiffness, [1000.0] * 3 + [10.0] * 3, rtol=0)
    np.testing.assert_allclose(imp.mass, [2.0] * 3 + [0.02] * 3, rtol=0)


@pytest.mark.parametrize("name, gains, message", [
    ("impedance", {"stiffness": np.inf}, "stiffness must be finite and >= 0"),
    ("impedance", {"stiffness": -1.0}, "stiffness must be finite and >= 0"),
    ("impedance", {"stiffness": 0.0, "mass": 1.0}, "stiffness, mass, omega_n and zeta must be > 0"),
    ("impedance", {"mass": [1.0, 2.0, 3.0]}, "mass must be a scalar, 2 values"),
    ("position", {"kp": [1.0, 2.0, 3.0]}, "kp must be a scalar, 2 values"), ("position", {"kd": [1.0, 2.0, 3.0]}, "kd must be a scalar"),
    ("force_implicit", {"kp": [1.0, 2.0, 3.0]}, "kp must be a scalar"), ("force_implicit", {"ki": [1.0, 2.0, 3.0]}, "ki must be a scalar"),
    ("force_implicit", {"kd": [1.0, 2.0, 3.0]}, "kd must be a scalar"),
    ("impedance", {"mass": 0.0}, "stiffness, mass, omega_n and zeta must be > 0"),
    ("impedance", {"zeta": 0.0}, "zeta must be > 0"),
    ("impedance", {"omega_n": -1.0}, "omega_n and zeta must be > 0"),
    ("impedance", {"posture": [0.0] * 3}, "posture must have 7 values, got shape"),
    ("position", {"kp": 0.0}, "kp and kd must be > 0"), ("position", {"kd": 0.0}, "kp and kd must be > 0"),
    ("hybrid", {"force_kp": -0.1}, "force_kp and force_ki must be >= 0"), ("hybrid", {"force_ki": -0.1}, "force_kp and force_ki must be >= 0"),
    ("hybrid", {"force_damping": -1.0}, r"force_damping must be >= 0 \(1/s\)"),
    ("force_explicit", {"force_ki": 0.0}, r"force_ki must be > 0 \(1/s\)"),
    ("force_implicit", {"kp": 0.0}, "kp, ki, kd must be > 0 and force_kp, force_ki >= 0"),
    ("force_implicit", {"ki": 0.0}, "kp, ki, kd must be > 0 and force_kp, force_ki >= 0"),
    ("force_implicit", {"kd": 0.0}, "kp, ki, kd must be > 0 and force_kp, force_ki >= 0"),
    ("force_implicit", {"force_kp": -1.0}, "kp, ki, kd must be > 0 and force_kp, force_ki >= 0"),
    ("force_implicit", {"force_ki": -1.0}, "kp, ki, kd must be > 0 and force_kp, force_ki >= 0"),
])
def test_each_gain_is_checked_at_its_bound(name, gains, message):
    with pytest.raises(ValueError, match=message):
        baselines.make(name, RobotModel.from_urdf("panda"), DT, **gains)


@pytest.mark.parametrize("name, gains", [
    ("impedance", {"stiffness": 0.5, "mass": 0.5, "zeta": 0.5}), ("impedance", {"stiffness": 0.5, "omega_n": 0.5}),
    ("position", {"kp": 0.5, "kd": 0.5}), ("hybrid", {"force_kp": 0.0, "force_ki": 0.0, "force_damping": 0.0}),
    ("hybrid", {"force_kp": 0.5, "force_ki": 0.5, "force_damping": 0.5}), ("force_explicit", {"force_ki": 0.5}),
    ("force_implicit", {"kp": 0.5, "ki": 0.5, "kd": 0.5, "force_kp": 0.0, "force_ki": 0.0}),
    ("force_implicit", {"force_kp": 0.5, "force_ki": 0.5}),
])
def test_gains_just_inside_their_bounds_are_accepted(name, gains):
    baselines.make(name, RobotModel.from_urdf("panda"), DT, **gains)


@pytest.mark.parametrize("name", sorted(INTERACTION_CONTROLLERS))
def test_a_residual_torque_is_added_and_a_new_frame_or_selection_takes_effect(model, name):
    """τ(residual r) = τ + r; after a call with one task frame and selection (and a reset of the law's states), a call
    with another gives what a fresh controller gives with it (the frame and selection caches follow their inputs)."""
    state, ref = _case(model, 1)
    r = np.linspace(-1.0, 1.0, model.nq)
    a, b = baselines.make(name, model, DT), baselines.make(name, model, DT)
    np.testing.assert_allclose(a(state, ref, r), b(state, ref) + r, rtol=0, atol=1e-9)
    gains = {"position": dict(kp=MOTION_KP, kd=MOTION_KD), "hybrid": dict(kp=MOTION_KP, kd=MOTION_KD),
             "force_explicit": dict(kp=MOTION_KP, kd=MOTION_KD), "force_implicit": {}}.get(name, dict(stiffness=K, mass=M))
    for change, other in (("frame", ref._replace(frame=pin.exp3(np.array([-0.2, 0.6, 0.1])))),
                          ("selection", ref._replace(selection=1.0 - SIGMA))):
        a, b, c = (baselines.make(name, model, DT, **gains) for _ in range(3))
        a(state, ref)
        a.reset()  # the law's states cleared; its caches kept
        stale = {} if (name, change) == ("position", "selection") else {f"the first {change}": c(state, ref)}
        _check(a(state, other), b(state, other), stale)


def test_resolved_acceleration_on_a_square_and_on_a_singular_jacobian():
    """y = J⁻¹a without a posture term (6 joints); a J whose JJᵀ LAPACK finds singular (a zero row: an exactly zero
    pivot) falls back to the SVD pseudo-inverse. (Two equal rows do not: LU then returns a solution at cond ≈ 1e33
    without raising — the fallback covers exact zeros only.)"""
    rng = np.random.default_rng(0)
    J, a = rng.standard_normal((6, 6)), rng.standard_normal(6)
    np.testing.assert_allclose(baselines.interaction.resolved_acceleration(J, a, None), np.linalg.solve(J, a), atol=1e-9)
    J = rng.standard_normal((6, 7))
    J[5] = 0.0  # rank 5: JJᵀ singular
    y0 = rng.standard_normal(7)
    got = baselines.interaction.resolved_acceleration(J, a, y0)
    pinv = np.linalg.pinv(J)
    np.testing.assert_allclose(got, pinv @ a + (np.eye(7) - pinv @ J) @ y0, atol=1e-9)


@pytest.mark.parametrize("name", sorted(INTERACTION_CONTROLLERS))
def test_diagnostics_are_the_documented_quantities(model, name):
    state, ref = _case(model, 2)
    ctrl = baselines.make(name, model, DT)
    ctrl(state, ref)
    w = Written(model, state, ref, model.home, 1.0)
    e0 = w.error
    d = ctrl.diagnostics
    error_t = SIGMA * (w.T.T @ (ref.wrench - state.wrench))
    if name in ("impedance", "impedance_no_ft"):
        np.testing.assert_allclose(d["displacement"], -e0, atol=1e-12)
        if name == "impedance":
            np.testing.assert_allclose(d["drive_wrench"], state.wrench - w.S @ ref.wrench, atol=1e-12)
    elif name == "admittance":
        o = d["admittance_offset"]
        np.testing.assert_allclose(d["inner_error"], np.r_[ref.p + o[:3] - w.p, pin.log3(pin.exp3(o[3:]) @ ref.R @ w.R.T)], atol=1e-12)
    else:
        if name == "force_implicit":
            o = d["setpoint_offset"]
            assert np.any(o) and np.allclose(w.T.T @ o * (1 - SIGMA), 0.0, atol=1e-15)
            np.testing.assert_allclose(d["pose_error"], np.r_[ref.p + o[:3] - w.p, pin.log3(pin.exp3(o[3:]) @ ref.R @ w.R.T)], atol=1e-12)
        else:
            np.testing.assert_allclose(d["pose_error"], e0, atol=1e-12)
        if name != "position":
            np.testing.assert_allclose(d["force_error"], w.T @ error_t, atol=1e-12)
        if name in ("hybrid", "force_explicit"):
            kpf = ctrl.force_kp if name == "hybrid" else 0.0
            f = (SIGMA * (w.T.T @ ref.wrench) if name == "hybrid" else 0.0) + kpf * error_t + ctrl.force_ki * DT * error_t
            np.testing.assert_allclose(d["force_command"], w.T @ (SIGMA * f), atol=1e-9)
