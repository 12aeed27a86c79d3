"""The Cartesian baselines' control laws (CLIK: the first call, the inner loop on q_r, q̇_r, the clamp, the velocity
limit, the null space, the augmented task; operational space), one call at a time, against the law written out here
from model quantities (B, C, g, J, J̇q̇ of the Pinocchio model, each checked independently in test_model /
test_kinematics).

Each test puts the state off the reference (q̃, q̃̇ ≠ 0, q̇ ≠ 0) and passes every gain explicitly, so a wrong
sign, a gain off by a factor, a missing term or a term taken at the wrong point (q instead of q̄, q̇_r instead
of q̇, …) changes τ by far more than the tolerance (printed as the `margin` of each test). No simulator: with
the other test_laws_*.py files (split from test_laws.py) this is the per-mutant test set of scripts/mutation.sh.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _laws import ATOL, DT, _check, _clik_state, _n, _pose_reference

import baselines
from robot_envs.core.control import CartesianReference, JointState

# -- CLIK: the kinematic law on the first call, the inner loop on q_r, q̇_r, the clamp ---------------------
#: CLIK laws written out without the correction cap (tested on its own in test_clik_first_call_law).
UNCAPPED = {"max_correction_speed": 1e3, "max_correction_rate": 1e3}


def _pose_error(model, q, ref):
    p, R = model.forward_kinematics(q)
    return np.concatenate([ref.p - p, pin.log3(ref.R @ R.T)])


def _inner_loop(model, omega_n, zeta, q, qd, q_r, qd_r, qdd_r):
    """τ = B(q)(q̈_r + K_D(q̇_r − q̇) + K_P(q_r − q)) + n(q, q̇), K_P = ω_n², K_D = 2ζω_n."""
    y = qdd_r + 2 * zeta * omega_n * (qd_r - qd) + omega_n**2 * (q_r - q)
    return model.inertia_matrix(q) @ y + _n(model, q, qd)


def _weighted_pinv(J, W):
    wi = np.linalg.inv(W)
    return wi @ J.T @ np.linalg.inv(J @ wi @ J.T)


CLIK_INVERSES = {
    "clik_pinv": ({}, lambda model, q, J: np.linalg.pinv(J)),
    "clik_weighted": ({}, lambda model, q, J: _weighted_pinv(J, model.inertia_matrix(q))),
    "clik_weighted_diag": ({"weights": [3.0, 2.0, 1.5, 1.0, 0.5, 0.4, 0.2]}, lambda model, q, J: _weighted_pinv(J, np.diag([3.0, 2.0, 1.5, 1.0, 0.5, 0.4, 0.2]))),
    "clik_dls": ({"limit_velocity": False, "manipulability_threshold": 1.0, "damping_max": 0.2},
                 lambda model, q, J: J.T @ np.linalg.inv(J @ J.T + 0.2**2 * (1 - np.linalg.det(J @ J.T)) * np.eye(6))),
}


@pytest.mark.parametrize("variant", list(CLIK_INVERSES))
def test_clik_first_call_law(model, variant):
    """On the first call q_r = q, so x̃ at q_r and at q coincide: q̇_r = G(q)(x̄̇ + K x̃), τ = B K_D(q̇_r − q̇) + n
    (q̈_r = 0, q_r − q = 0); then q_r = q + dt q̇_r."""
    extra, inverse = CLIK_INVERSES[variant]
    omega_n, zeta, k = 13.0, 0.9, 37.0
    name = "clik_weighted" if variant == "clik_weighted_diag" else variant
    ctrl = baselines.make(name, model, DT, omega_n=omega_n, zeta=zeta, k=k, **extra, **UNCAPPED)
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    J = model.jacobian(state.q)
    x_err = _pose_error(model, state.q, ref)
    qd_r = inverse(model, state.q, J) @ (ref.v + k * x_err)
    tau = ctrl(state, ref)
    np.testing.assert_allclose(ctrl.qd_r, qd_r, rtol=0, atol=1e-9)
    # The correction K x̃ capped in norm, linear and angular part apart.
    caps = np.array([0.5, 0.5]) * [np.linalg.norm(k * x_err[:3]), np.linalg.norm(k * x_err[3:])]
    capped = baselines.make(name, model, DT, omega_n=omega_n, zeta=zeta, k=k, **extra,
                            max_correction_speed=caps[0], max_correction_rate=caps[1])
    capped(state, ref)
    np.testing.assert_allclose(capped.qd_r, inverse(model, state.q, J) @ (ref.v + 0.5 * k * x_err), rtol=0, atol=1e-9)
    wrong_k = inverse(model, state.q, J) @ (ref.v + 0.5 * k * x_err)
    assert np.abs(wrong_k - qd_r).max() > 1e-3
    _check(tau, _inner_loop(model, omega_n, zeta, state.q, state.qd, state.q, qd_r, 0.0),
           {"no n(q, q̇)": _inner_loop(model, omega_n, zeta, state.q, state.qd, state.q, qd_r, 0.0) - _n(model, state.q, state.qd)})
    np.testing.assert_allclose(ctrl.q_r, state.q + DT * qd_r, rtol=0, atol=1e-15)


@pytest.mark.parametrize("differentiate_feedback", [True, False])
def test_clik_inner_loop_tracks_its_own_reference(model, differentiate_feedback):
    """The second call: τ from the controller's own q_r (integrated) and q̇_r (this call's), q̈_r the backward
    difference of q̇_r (or of its feed-forward part G x̄̇ only) — however q̇_r itself is computed."""
    omega_n, zeta = 13.0, 0.9
    ctrl = baselines.make("clik_pinv", model, DT, omega_n=omega_n, zeta=zeta, k=37.0, differentiate_feedback=differentiate_feedback)
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    ctrl(state, ref)
    q_r1, qd_r0 = ctrl.q_r.copy(), ctrl.qd_r.copy()
    ff0 = np.linalg.pinv(model.jacobian(state.q)) @ ref.v
    state2 = JointState(state.q + DT * state.qd, state.qd + 0.01, DT)
    ref2 = CartesianReference(ref.p + DT * ref.v[:3], pin.exp3(DT * ref.v[3:]) @ ref.R, ref.v + DT * ref.a, ref.a)
    tau = ctrl(state2, ref2)
    qd_r1 = ctrl.qd_r
    ff1 = np.linalg.pinv(model.jacobian(state2.q)) @ ref2.v
    qdd_r = (qd_r1 - qd_r0) / DT if differentiate_feedback else (ff1 - ff0) / DT
    expected = _inner_loop(model, omega_n, zeta, state2.q, state2.qd, q_r1, qd_r1, qdd_r)
    _check(tau, expected, {"q̈_r = 0": _inner_loop(model, omega_n, zeta, state2.q, state2.qd, q_r1, qd_r1, 0.0),
                           "q_r = q": _inner_loop(model, omega_n, zeta, state2.q, state2.qd, state2.q, qd_r1, qdd_r)})
    np.testing.assert_allclose(ctrl.q_r, q_r1 + DT * qd_r1, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["clik_pinv", "clik_weighted", "clik_dls", "clik_nullspace", "clik_augmented"])
def test_clik_residual_is_added_to_qd_r_exactly(model, name):
    """The residual (rad/s) is added to q̇_r, and so integrated into q_r: with − without = r and dt·r."""
    kwargs = {"limit_velocity": False} if name == "clik_dls" else {}
    plain, with_r = (baselines.make(name, model, DT, **kwargs) for _ in range(2))
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    r = np.linspace(-0.3, 0.4, model.nq)
    tau0, tau1 = plain(state, ref), with_r(state, ref, r)
    np.testing.assert_allclose(with_r.qd_r - plain.qd_r, r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(with_r.q_r - plain.q_r, DT * r, rtol=0, atol=1e-15)
    # ... and the inner loop sees it: τ changes by B(q)·(q̈_r + K_D) r on the first call (q̈_r = 0 there).
    kd = 2 * with_r.spec.zeta * with_r.spec.omega_n
    np.testing.assert_allclose(tau1 - tau0, model.inertia_matrix(state.q) @ (kd * r), rtol=0, atol=ATOL)


@pytest.mark.parametrize("side", ["upper", "lower"])
def test_clik_reference_is_clamped_to_the_joint_limits(model, side):
    """q_r never leaves [q_min, q_max]: a joint 1e-4 rad from its limit, pushed towards it at 1 rad/s,
    has q_r exactly at the limit after one call (the others integrate freely) and stays there."""
    j = 3
    sign = 1.0 if side == "upper" else -1.0
    limit = model.upper[j] if side == "upper" else model.lower[j]
    q = model.home.copy()
    q[j] = limit - sign * 1e-4
    state = JointState(q, np.zeros(model.nq), 0.0)
    p, R = model.forward_kinematics(q)
    ref = CartesianReference(p, R, np.zeros(6), np.zeros(6))
    r = np.zeros(model.nq)
    r[j] = sign * 1.0
    ctrl = baselines.make("clik_pinv", model, DT)
    for _ in range(3):
        ctrl(state, ref, r)
        assert ctrl.q_r[j] == limit
        assert np.all(ctrl.q_r >= model.lower) and np.all(ctrl.q_r <= model.upper)
    free = np.arange(model.nq) != j
    first = baselines.make("clik_pinv", model, DT)
    first(state, ref, r)
    np.testing.assert_allclose(first.q_r[free], q[free] + DT * first.qd_r[free], rtol=0, atol=1e-15)
    assert first.qd_r[j] == 0.0  # held at the limit: a position reference, no velocity feed-forward
    assert (q[j] + DT * r[j] - limit) * sign > 5e-4  # the residual alone would have carried it past the limit


def test_clik_velocity_limit_scales_qd_r_uniformly(model):
    """limit_velocity: q̇_r ← q̇_r / max_i(|q̇_r,i| / (fraction · v_max,i)) when that exceeds 1."""
    fraction = 0.5
    plain = baselines.make("clik_pinv", model, DT, k=37.0)
    limited = baselines.make("clik_pinv", model, DT, k=37.0, limit_velocity=True, velocity_fraction=fraction)
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    r = 1.5 * model.velocity_limit  # far beyond half the limits
    plain(state, ref, r)
    limited(state, ref, r)
    ratio = np.max(np.abs(plain.qd_r) / (fraction * model.velocity_limit))
    assert ratio > 1.5
    np.testing.assert_allclose(limited.qd_r, plain.qd_r / ratio, rtol=1e-12, atol=0)
    assert limited.diagnostics["velocity_scale"] == pytest.approx(1.0 / ratio, rel=1e-12)


def test_clik_nullspace_adds_the_projected_gradient(model):
    """q̇_r = J†(x̄̇ + K x̃) + (I − J†J) k₀ ∂w/∂q, ∂w/∂q of the joint-limit objective written out here."""
    k0, k = 15.0, 37.0
    ctrl = baselines.make("clik_nullspace", model, DT, objective="joint_limits", k0=k0, k=k, **UNCAPPED)
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    J = model.jacobian(state.q)
    pinv = np.linalg.pinv(J)
    mid, span = 0.5 * (model.lower + model.upper), model.upper - model.lower
    grad = -(state.q - mid) / span**2 / model.nq  # ∂/∂q of −1/(2n) Σ((q − q̄)/(q_M − q_m))²
    qd_r = pinv @ (ref.v + k * _pose_error(model, state.q, ref)) + (np.eye(model.nq) - pinv @ J) @ (k0 * grad)
    ctrl(state, ref)
    np.testing.assert_allclose(ctrl.qd_r, qd_r, rtol=0, atol=1e-10)
    assert np.linalg.norm((np.eye(model.nq) - pinv @ J) @ (k0 * grad)) > 1e-3


def test_clik_augmented_solves_the_square_system(model):
    """Away from singularities [J; J_ψ] q̇_r = [x̄̇ + K x̃; K_ψ(ψ̄ − ψ)], ψ̄ the first call's ψ (so 0 there)."""
    k = 37.0
    ctrl = baselines.make("clik_augmented", model, DT, k=k, **UNCAPPED)
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    ctrl(state, ref)
    _, j_psi, _ = model.arm_angle(state.q)
    rhs = np.r_[ref.v + k * _pose_error(model, state.q, ref), 0.0]
    np.testing.assert_allclose(np.vstack([model.jacobian(state.q), j_psi]) @ ctrl.qd_r, rhs, rtol=0, atol=1e-9)


# -- operational space ------------------------------------------------------------------------------------
def _osc_state(model, seed=0):
    rng = np.random.default_rng(seed)
    q = np.clip(model.home + rng.uniform(-0.4, 0.4, model.nq), model.lower + 0.1, model.upper - 0.1)
    return JointState(q, rng.uniform(-0.5, 0.5, model.nq), 0.0)


def test_osc_inverse_dynamics_law_with_its_null_space_posture_term(model):
    omega_n, zeta, null_wn = 13.0, 0.9, 4.0
    posture = model.home + 0.3
    ctrl = baselines.make("osc_inverse_dynamics", model, DT, omega_n=omega_n, zeta=zeta, null_omega_n=null_wn, posture=posture)
    state = _osc_state(model)
    q, qd = state.q, state.qd
    ref = _pose_reference(model, q)
    J = model.jacobian(q)
    pinv = np.linalg.pinv(J)
    kp, kd = omega_n**2, 2 * zeta * omega_n
    a = ref.a + kd * (ref.v - J @ qd) + kp * _pose_error(model, q, ref) - model.jacobian_dot_times_qdot(q, qd)
    y_null = (np.eye(model.nq) - pinv @ J) @ (null_wn**2 * (posture - q) - 2 * zeta * null_wn * qd)
    B, n = model.inertia_matrix(q), _n(model, q, qd)
    _check(ctrl(state, ref), B @ (pinv @ a + y_null) + n, {
        "no null-space term": B @ (pinv @ a) + n,
        "unprojected posture term": B @ (pinv @ a + null_wn**2 * (posture - q) - 2 * zeta * null_wn * qd) + n,
        "no J̇q̇": B @ (pinv @ (a + model.jacobian_dot_times_qdot(q, qd)) + y_null) + n,
    })


def test_osc_pd_gravity_law(model):
    kpp, kpo, kdp, kdo, k_n = 900.0, 60.0, 50.0, 6.0, 7.0
    ctrl = baselines.make("osc_pd_gravity", model, DT, kp=(kpp, kpo), kd=[kdp] * 3 + [kdo] * 3, null_damping=k_n)
    state = _osc_state(model)
    q, qd = state.q, state.qd
    ref = _pose_reference(model, q)
    J, B = model.jacobian(q), model.inertia_matrix(q)
    kp, kd = np.r_[[kpp] * 3, [kpo] * 3], np.r_[[kdp] * 3, [kdo] * 3]
    lam = np.linalg.inv(J @ np.linalg.inv(B) @ J.T)
    # The default damping="error": K_D(x̄̇ − Jq̇), as the joint-space pd_gravity's K_D q̃̇.
    task = J.T @ (kp * _pose_error(model, q, ref) + kd * (ref.v - J @ qd))
    null = -k_n * (B - J.T @ lam @ J) @ qd
    _check(ctrl(state, ref), model.gravity(q) + task + null, {"no null damping": model.gravity(q) + task,
                                                              "+K_D": model.gravity(q) + J.T @ (kp * _pose_error(model, q, ref) - kd * (ref.v - J @ qd)) + null,
                                                              "damping on Jq̇ only": model.gravity(q) + J.T @ (kp * _pose_error(model, q, ref) - kd * (J @ qd)) + null})


@pytest.mark.parametrize("scaling", ["block", "axis"])
def test_osc_pd_gravity_spec_gains_scale_with_the_task_inertia_at_home(model, scaling):
    """K_P = ω_n² λ, K_D = 2ζω_n λ, λ from Λ(q₀) = (J B⁻¹ Jᵀ)⁻¹ at home: each block's mean diagonal ("block") or
    each axis's own diagonal ("axis"); a wrong λ (the other scaling, Λ at another q, B for Λ) misses by far."""
    w, z = 37.0, 0.8
    ctrl = baselines.make("osc_pd_gravity", model, DT, omega_n=w, zeta=z, scaling=scaling)
    J, B = model.jacobian(model.home), model.inertia_matrix(model.home)
    diag = np.diag(np.linalg.inv(J @ np.linalg.inv(B) @ J.T))
    block = np.r_[np.full(3, diag[:3].mean()), np.full(3, diag[3:].mean())]
    lam = diag if scaling == "axis" else block
    np.testing.assert_allclose(ctrl.kp, w * w * lam, rtol=1e-9)
    np.testing.assert_allclose(ctrl.kd, 2 * z * w * lam, rtol=1e-9)
    other = block if scaling == "axis" else diag
    assert np.max(np.abs(ctrl.kp / (w * w * other) - 1)) > 0.5  # the two scalings differ on this arm's rotation axes
    with pytest.raises(ValueError, match="unknown scaling 'diag'; choose one of: block, axis"):
        baselines.make("osc_pd_gravity", model, DT, scaling="diag")


@pytest.mark.parametrize("name", ["osc_pd_gravity", "osc_inverse_dynamics"])
def test_osc_residual_is_added_to_the_torque_exactly(model, name):
    plain, with_r = (baselines.make(name, model, DT) for _ in range(2))
    state = _osc_state(model)
    ref = _pose_reference(model, state.q)
    r = np.linspace(-3.0, 4.0, model.nq)
    np.testing.assert_allclose(with_r(state, ref, r) - plain(state, ref), r, rtol=0, atol=1e-12)


# -- gaps found by scripts/mutation.sh (mutants that survived the tests above) ------------------------------
def test_clik_velocity_limit_scales_only_beyond_the_bound_and_the_feedforward_with_it(model):
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    bound = 0.5 * model.velocity_limit
    plain = baselines.make("clik_pinv", model, DT, k=37.0)
    plain(state, ref)
    for target in (0.5, 1.3):  # q̇_r inside the bound (untouched), then 1.3× beyond it
        r = np.zeros(model.nq)
        plain_ratio = np.max(np.abs(plain.qd_r) / bound)
        limited = baselines.make("clik_pinv", model, DT, k=37.0, limit_velocity=True, velocity_fraction=0.5,
                                 differentiate_feedback=False)
        r = plain.qd_r * (target / plain_ratio - 1.0)  # makes max |q̇_r|/bound = target
        limited(state, ref, r)
        expected_scale = 1.0 if target <= 1 else 1.0 / target
        assert limited.diagnostics["velocity_scale"] == pytest.approx(expected_scale, rel=1e-12)
        np.testing.assert_allclose(limited.qd_r, (plain.qd_r + r) * expected_scale, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(limited.qd_ff, np.linalg.pinv(model.jacobian(state.q)) @ ref.v * expected_scale, rtol=1e-9, atol=1e-12)


def test_spd_solve_gives_nan_of_the_right_shape_where_the_matrix_is_not_positive_definite():
    from baselines.kinematic import _spd_solve

    b = np.ones((6, 2))
    out = _spd_solve(np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 0.0]), b)
    assert out.shape == (6, 2) and np.all(np.isnan(out))
    np.testing.assert_allclose(_spd_solve(2.0 * np.eye(6), b), 0.5 * b, rtol=1e-15)


def test_clik_dls_schedule_and_its_diagnostics(model):
    """λ² = λ_max²(1 − (w/w₀)²) for w < w₀ (w = √det JJᵀ), 0 above; diagnostics report λ and the flag."""
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    J = model.jacobian(state.q)
    w = np.sqrt(np.linalg.det(J @ J.T))
    for w0 in (2.0 * w, 0.5 * w):
        ctrl = baselines.make("clik_dls", model, DT, limit_velocity=False, manipulability_threshold=w0, damping_max=0.3, k=37.0, **UNCAPPED)
        ctrl(state, ref)
        lam2 = 0.3**2 * (1 - (w / w0) ** 2) if w < w0 else 0.0
        expected = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), ref.v + 37.0 * _pose_error(model, state.q, ref))
        np.testing.assert_allclose(ctrl.qd_r, expected, rtol=0, atol=1e-9)
        assert ctrl.diagnostics["damping"] == pytest.approx(np.sqrt(lam2), rel=1e-12, abs=0)
        assert ctrl.diagnostics["singular"] is (w < w0)


def _obstacle_objective(model, q, joints, centre, radius, d0):
    """w(q) = −(d₀/3)(1 − d/d₀)³ (d < d₀), d the clearance of the nearest control point (joint origins and
    midpoints between consecutive ones)."""
    points = model.joint_origins(q, joints)[0]
    points = np.concatenate([points, 0.5 * (points[1:] + points[:-1])])
    d = np.min(np.linalg.norm(points - centre, axis=1)) - radius
    return -(d0 / 3) * (1 - d / d0) ** 3 if d < d0 else 0.0


def test_clik_nullspace_obstacle_gradient_is_the_gradient_of_the_distance_objective(model):
    ctrl = baselines.make("clik_nullspace", model, DT, objective="obstacle")
    assert ctrl.control_joints == tuple(range(2, model.nq))
    q = _clik_state(model).q
    points = model.joint_origins(q, ctrl.control_joints)[0]
    mid = 0.5 * (points[1] + points[2])  # the nearest control point is a midpoint
    centre, radius = mid + np.array([0.03, 0.08, -0.02]), 0.04
    ctrl.set_obstacle(centre, radius)
    grad = ctrl.gradient(q, model.jacobian(q))
    h = 1e-6
    fd = np.array([(_obstacle_objective(model, q + h * e, ctrl.control_joints, centre, radius, 0.2)
                    - _obstacle_objective(model, q - h * e, ctrl.control_joints, centre, radius, 0.2)) / (2 * h) for e in np.eye(model.nq)])
    np.testing.assert_allclose(grad, fd, rtol=0, atol=1e-8)
    assert np.linalg.norm(grad) > 1e-2
    clearance = np.linalg.norm(mid - centre) - radius
    assert ctrl.diagnostics["control_point_clearance"] == pytest.approx(clearance, rel=1e-12)


def test_clik_nullspace_manipulability_gradient_matches_finite_differences(model):
    ctrl = baselines.make("clik_nullspace", model, DT, objective="manipulability")
    q = _clik_state(model).q
    from robot_envs.model.kinematics import manipulability

    h = 1e-5
    fd = np.array([(manipulability(model.jacobian(q + h * e)) - manipulability(model.jacobian(q - h * e))) / (2 * h) for e in np.eye(model.nq)])
    np.testing.assert_allclose(ctrl.gradient(q, model.jacobian(q)), fd, rtol=0, atol=1e-8)
    assert np.linalg.norm(fd) > 1e-3


def _augmented_singular_law(model, q, xd_task, s0, k_psi_error):
    """Chiaverini (1997), written out: the pose task first (J†, damped with λ² = s0² − σ_min(J)² where J itself
    is singular), the arm-angle task in its null space with a damped inverse, λ² = s0² − σ_min([J; J_ψ])²."""
    J = model.jacobian(q)
    _, j_psi, _ = model.arm_angle(q)
    s_task = np.linalg.svd(J, compute_uv=False)[-1]
    s_aug = np.linalg.svd(np.vstack([J, j_psi]), compute_uv=False)[-1]
    pinv = np.linalg.pinv(J) if s_task >= s0 else J.T @ np.linalg.inv(J @ J.T + (s0**2 - s_task**2) * np.eye(6))
    primary = pinv @ xd_task
    null = np.eye(model.nq) - pinv @ J
    jn = j_psi @ null
    return primary + null @ j_psi * (k_psi_error - j_psi @ primary) / (jn @ jn + s0**2 - s_aug**2), bool(s_task >= s0)


@pytest.mark.parametrize("case", ["algorithmic", "kinematic"])
def test_clik_augmented_singular_branch_law(model, case):
    from test_kinematics import ALGORITHMIC

    if case == "algorithmic":
        q, s0 = np.array(ALGORITHMIC[model.name]), 0.02
    else:  # a threshold above σ_min(J): J is damped too
        q, s0 = _clik_state(model).q, 10.0
    ctrl = baselines.make("clik_augmented", model, DT, k=37.0, singular_threshold=s0)
    p, R = model.forward_kinematics(q)
    xd = np.array([0.05, -0.02, 0.03, 0.1, -0.05, 0.02])
    ctrl(JointState(q, np.zeros(model.nq), 0.0), CartesianReference(p, R, xd, np.zeros(6)))
    expected, algorithmic = _augmented_singular_law(model, q, xd, s0, 0.0)
    assert algorithmic is (case == "algorithmic")
    np.testing.assert_allclose(ctrl.qd_r, expected, rtol=0, atol=1e-9)
    assert ctrl.diagnostics["algorithmic_singularity"] is algorithmic and ctrl.algorithmic_singular_steps == int(algorithmic)
    assert ctrl.diagnostics["sigma_min"] == pytest.approx(np.linalg.svd(np.vstack([model.jacobian(q), model.arm_angle(q)[1]]),
                                                                        compute_uv=False)[-1], rel=1e-9)
    ctrl(JointState(q, np.zeros(model.nq), DT), CartesianReference(p, R, xd, np.zeros(6)))
    assert ctrl.algorithmic_singular_steps == 2 * int(algorithmic)


def test_clik_augmented_wraps_the_arm_angle_error(model):
    """ψ̄ − ψ is taken in (−π, π]: a reference 2π − 0.1 rad away is 0.1 rad the other way."""
    k_psi = 20.0
    ctrl = baselines.make("clik_augmented", model, DT, k=37.0, k_psi=k_psi)
    state = _clik_state(model)
    psi, j_psi, _ = model.arm_angle(state.q)
    ref = _pose_reference(model, state.q)
    ctrl.psi_ref = psi + 2 * np.pi - 0.1
    ctrl(state, ref)
    assert ctrl.diagnostics["arm_angle"] == pytest.approx(psi, rel=1e-12)
    assert j_psi @ ctrl.qd_r == pytest.approx(k_psi * -0.1, rel=1e-8)


def test_clik_augmented_reference_axis_and_feedforward_column(model):
    """The arm angle is measured from the plane through the shoulder–wrist line and `reference_axis`; the
    feed-forward part (differentiate_feedback=False) solves [J; J_ψ] q̇ = [x̄̇; 0]."""
    axis = (1.0, 0.0, 0.0)
    ctrl = baselines.make("clik_augmented", model, DT, k=37.0, reference_axis=axis, differentiate_feedback=False)
    state = _clik_state(model)
    ref = _pose_reference(model, state.q)
    ctrl(state, ref)
    psi, j_psi, _ = model.arm_angle(state.q, axis=axis)
    assert ctrl.diagnostics["arm_angle"] == pytest.approx(psi, rel=1e-12)
    assert abs(psi - model.arm_angle(state.q)[0]) > 0.1
    np.testing.assert_allclose(np.vstack([model.jacobian(state.q), j_psi]) @ ctrl.qd_ff, np.r_[ref.v, 0.0], rtol=0, atol=1e-10)


def test_clik_augmented_damping_just_below_the_threshold(model):
    """σ_min([J; J_ψ]) just under the threshold σ₀ (and σ_min(J) above it): λ² = σ₀² − σ_min² is small, so the
    damped arm-angle step is dominated by it."""
    q = _clik_state(model).q
    J = model.jacobian(q)
    s_aug = np.linalg.svd(np.vstack([J, model.arm_angle(q)[1]]), compute_uv=False)[-1]
    s0 = 1.02 * s_aug
    assert np.linalg.svd(J, compute_uv=False)[-1] > s0
    ctrl = baselines.make("clik_augmented", model, DT, k=37.0, singular_threshold=s0)
    p, R = model.forward_kinematics(q)
    xd = np.array([0.05, -0.02, 0.03, 0.1, -0.05, 0.02])
    ctrl(JointState(q, np.zeros(model.nq), 0.0), CartesianReference(p, R, xd, np.zeros(6)))
    expected, algorithmic = _augmented_singular_law(model, q, xd, s0, 0.0)
    assert algorithmic
    np.testing.assert_allclose(ctrl.qd_r, expected, rtol=0, atol=1e-9)
