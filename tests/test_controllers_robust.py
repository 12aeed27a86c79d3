"""The robust inverse-dynamics law against its notes: one call is the law, the state-dependent bound and its betas,
the constant inertia estimate's condition, and the bound check's round-off; split from test_controllers.py."""

from __future__ import annotations

import numpy as np
import pytest
from _controllers import DT, _sample_state

import baselines
import robot_envs  # noqa: F401  (registers the env)
from baselines import gains as G
from robot_envs.core.control import JointReference, JointState


# -- robust: the notes' state-dependent bound and constant B̂ ---------------------------------------------
def _robust_law(ctrl, model, state, ref, rho, b_hat=None):
    """The law written out: τ = B̂(q̄̈ + K_D q̃̇ + K_P q̃ + w) + n(q, q̇), w = ρ z/max(‖z‖, ε), ε = ρ₀ q22 dt/layer_gain_dt
    (ρ₀ = ρ(0))."""
    n = model.nq
    e, ed = ref.q - state.q, ref.qd - state.qd
    z = ctrl.DtQ @ np.concatenate([e, ed])
    rho0 = ctrl.rho if ctrl.betas is None else ctrl.betas[0]
    eps = rho0 * ctrl.DtQ[0, n] * DT / ctrl.gains.layer_gain_dt
    w = rho * z / max(np.linalg.norm(z), eps)
    y = ref.qdd + 144.0 * e + 24.0 * ed + w  # the Panda's spec: ω_n = 12, ζ = 1
    b = model.inertia_matrix(state.q) if b_hat is None else b_hat * np.eye(n)
    return b @ y + model.nonlinear_effects(state.q, state.qd), np.linalg.norm(z) < eps


@pytest.mark.parametrize("inertia_estimate", ["model", "constant"])
@pytest.mark.parametrize("bound", ["constant", "state_dependent"])
def test_robust_options_one_call_is_the_law(plant, bound, inertia_estimate):
    model = plant.model
    ctrl = baselines.make("robust", model, DT, bound=bound, inertia_estimate=inertia_estimate)
    q, qd, qdd = _sample_state(model, 6)
    seen = set()
    direction = np.linspace(-1.0, 1.0, model.nq)
    z_unit = np.linalg.norm(ctrl.DtQ @ np.r_[direction, -2 * direction])
    for size in (1e-3 * ctrl.eps / z_unit, 3.0 * ctrl.eps / z_unit):  # inside and outside the boundary layer
        e = size * direction
        state, ref = JointState(q - e, qd + 2 * e, 0.0), JointReference(q, qd, qdd)
        xi = np.linalg.norm(np.r_[e, -2 * e])
        rho = ctrl.rho if bound == "constant" else ctrl.betas[0] + ctrl.betas[1] * xi + ctrl.betas[2] * xi**2
        b_hat = None if inertia_estimate == "model" else 2.0 / sum(ctrl.inverse_inertia_bounds)
        expected, inside = _robust_law(ctrl, model, state, ref, rho, b_hat)
        seen.add(inside)
        np.testing.assert_allclose(ctrl(state, ref), expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert seen == {True, False}


#: Relative tolerance of a computed bound against the same quantity computed another way (≈ 4500 ulps at 1).
BOUND_RTOL = 1e-12


def _at_most(value: float, bound: float) -> bool:
    """value ≤ bound up to BOUND_RTOL: the verdict of an inequality between two floats computed two ways."""
    return value <= bound * (1.0 + BOUND_RTOL) + BOUND_RTOL


def test_bound_check_holds_under_a_few_ulps_either_way():
    """The α ≤ bound check keeps its verdict when either side moves a few ulps (another CPU's BLAS, FMA or not),
    and still fails a real excess (α 1e-9 above the bound)."""
    bound = 0.9984887741036835
    for ulps in range(-8, 9):
        alpha = bound
        step = np.inf if ulps > 0 else -np.inf
        for _ in range(abs(ulps)):
            alpha = np.nextafter(alpha, step)
        assert _at_most(alpha, bound) and _at_most(bound, alpha), ulps
    assert _at_most(0.9984887741036836, 0.9984887741036835)  # the one-ulp case another machine measured
    assert not _at_most(bound + 1e-9, bound)


@pytest.fixture(scope="module")
def constant_estimate(plant):
    """The robust law with B̂ = 2/(B_M + B_m) I, and B⁻¹ of the Panda loaded with 0, 1.5 and 3 kg (the payloads the
    bounds cover) at postures of the evaluation references (not sized on)."""
    from robot_envs.core.seeds import EVALUATION_SEEDS

    model = plant.model
    ctrl = baselines.make("robust", model, DT, inertia_estimate="constant")
    postures = G.reference_postures(model, seeds=EVALUATION_SEEDS, samples=21)
    inverses = []
    for payload in (0.0, 1.5, 3.0):
        loaded = model.perturbed(payload_mass=payload)
        for q in postures:
            b_inv = np.linalg.inv(loaded.inertia_matrix(q))
            eig = np.linalg.eigvalsh(b_inv)
            inverses.append((payload, b_inv, eig.min(), eig.max()))
    return ctrl, inverses


def _check_notes_condition(alpha, bound, b_hat, low, high, inverses):
    """α ≤ (B_M − B_m)/(B_M + B_m) < 1, and ‖I − B⁻¹B̂‖ ≤ that bound wherever B_m ≤ eig B⁻¹ ≤ B_M (the bounds were
    taken on other postures: they may miss by 5 %)."""
    # α is computed by another expression than `bound`: equal in exact arithmetic, a few ulps apart on some CPUs
    assert _at_most(alpha, bound) and bound < 1.0, (alpha, bound)
    n = inverses[0][1].shape[0]
    for payload, b_inv, eig_min, eig_max in inverses:
        assert low * 0.95 <= eig_min and eig_max <= high * 1.05, (payload, eig_min, eig_max, low, high)
        if low <= eig_min and eig_max <= high:
            assert np.linalg.norm(np.eye(n) - b_inv * b_hat, 2) <= bound + 1e-12, (payload, b_hat, bound)


def test_robust_constant_inertia_estimate_meets_the_notes_condition(constant_estimate):
    """B̂ = 2/(B_M + B_m) I gives ‖I − B⁻¹B̂‖ ≤ (B_M − B_m)/(B_M + B_m) < 1 wherever B_m ≤ eig B⁻¹ ≤ B_M: checked
    for the payloads 0, 1.5 and 3 kg the bounds cover, at postures of the evaluation references (not sized on)."""
    ctrl, inverses = constant_estimate
    low, high = ctrl.inverse_inertia_bounds
    assert 0 < low < high
    assert ctrl.b_hat == pytest.approx(2.0 / (low + high), rel=1e-15)
    bound = (high - low) / (high + low)
    assert sum(low <= lo and hi <= high for *_, lo, hi in inverses) > len(inverses) // 2  # the norm check runs
    _check_notes_condition(ctrl.alpha, bound, ctrl.b_hat, low, high, inverses)


def _moved(x: float, ulps: int) -> float:
    """x moved by `ulps` units in the last place (np.nextafter, one ulp at a time; negative: down)."""
    for _ in range(abs(ulps)):
        x = float(np.nextafter(x, np.inf if ulps > 0 else -np.inf))
    return x


def test_the_notes_condition_check_keeps_its_verdict_with_its_computed_values_moved_a_few_ulps(constant_estimate):
    """The check above with α, its bound and B̂ each moved by up to ±4 ulps, in every combination of directions
    (α up and the bound down is the one another machine's rounding can give): the same verdict, pass; and it
    still fails α a real 1e-9 above its bound."""
    ctrl, inverses = constant_estimate
    low, high = ctrl.inverse_inertia_bounds
    bound = (high - low) / (high + low)
    for d_alpha in (-4, 0, 4):
        for d_bound in (-4, 0, 4):
            for d_b_hat in (-4, 0, 4):
                _check_notes_condition(_moved(ctrl.alpha, d_alpha), _moved(bound, d_bound), _moved(ctrl.b_hat, d_b_hat),
                                       low, high, inverses)
    with pytest.raises(AssertionError):
        _check_notes_condition(bound + 1e-9, bound, ctrl.b_hat, low, high, inverses)


@pytest.mark.parametrize("robot,inertia_estimate", [("panda", "model"), ("panda", "constant"), ("panda_pybullet_data", "model")])
def test_robust_state_dependent_betas_are_the_notes(robot, inertia_estimate):
    """β₀ = (αQ_M + B_M α₀)/(1−α), β₁ = (α‖K‖ + B_M α₁)/(1−α), β₂ = B_M α₂/(1−α), with α, Q_M, B_M recomputed here
    on the tuning references; where α ≥ 1 (model B̂, 3 kg on the Panda: α ≈ 4.9) 1 replaces 1 − α and the
    bound is flagged as not guaranteed."""
    from robot_envs.core.seeds import TUNING_SEEDS
    from robot_envs.model import RobotModel

    model = RobotModel.from_urdf(robot)
    ctrl = baselines.make("robust", model, DT, bound="state_dependent", inertia_estimate=inertia_estimate)
    loaded = model.perturbed(payload_mass=3.0)
    q_ref, qd_ref, qdd_ref = G.reference_states(model, seeds=TUNING_SEEDS, samples=41)
    b_hat = (lambda q: model.inertia_matrix(q)) if inertia_estimate == "model" else (lambda q: ctrl.b_hat * np.eye(model.nq))
    alpha = max(np.linalg.norm(np.eye(model.nq) - np.linalg.solve(loaded.inertia_matrix(q), b_hat(q)), 2) for q in q_ref)
    b_max = max(np.linalg.eigvalsh(np.linalg.inv(model.inertia_matrix(q))).max() for q in q_ref)
    q_max = np.linalg.norm(qdd_ref, axis=1).max()
    v_max = np.linalg.norm(qd_ref, axis=1).max()
    assert ctrl.alpha == pytest.approx(alpha, rel=1e-9)
    a0, a1, a2 = ctrl.phi
    assert a1 == pytest.approx(2 * a2 * v_max, rel=1e-9) and a0 >= a2 * v_max**2
    # Φ bounds the load's n at the reference states: g_M ≥ its gravity, c_M ≥ its velocity part.
    for q, qd in zip(q_ref[::7], qd_ref[::7]):
        n_load = loaded.nonlinear_effects(q, qd) - model.nonlinear_effects(q, qd)
        assert np.linalg.norm(n_load) <= a0 * 1.001
    k_norm = np.hypot(ctrl.kp[0], ctrl.kd[0])
    scale = 1.0 / (1.0 - alpha) if alpha < 1 else 1.0
    assert ctrl.guaranteed == (alpha < 1)
    expected = scale * np.array([alpha * q_max + b_max * a0, alpha * k_norm + b_max * a1, b_max * a2])
    np.testing.assert_allclose(ctrl.betas, expected, rtol=1e-9)
    assert ctrl.guaranteed == {"panda": inertia_estimate == "constant", "panda_pybullet_data": True}[robot]


def test_robust_state_dependent_bound_dominates_eta_off_the_reference():
    """Where the notes' condition holds (panda_pybullet_data, α ≈ 0.85), ρ(‖ξ‖) > ‖η‖ at states off the evaluation
    references with the 3 kg load, η from the loaded plant's forward dynamics: η = q̄̈ − q̈ + Kξ + w (q̃̈ = −Kξ − w + η),
    and outside the layer zᵀ(η − w) < 0 (the Lyapunov argument)."""
    from robot_envs.core.seeds import EVALUATION_SEEDS
    from robot_envs.model import RobotModel

    model = RobotModel.from_urdf("panda_pybullet_data")
    ctrl = baselines.make("robust", model, DT, bound="state_dependent")
    assert ctrl.guaranteed
    loaded = model.perturbed(payload_mass=3.0)
    rng = np.random.default_rng(0)
    q_ref, qd_ref, qdd_ref = G.reference_states(model, seeds=EVALUATION_SEEDS, samples=21)
    n = model.nq
    worst = 0.0
    for q_bar, qd_bar, qdd_bar in zip(q_ref, qd_ref, qdd_ref):
        e, ed = rng.normal(0.0, 0.05, n), rng.normal(0.0, 0.3, n)
        state, ref = JointState(q_bar - e, qd_bar - ed, 0.0), JointReference(q_bar, qd_bar, qdd_bar)
        y = ctrl.outer_loop(state, ref)
        w = y - qdd_bar - ctrl.kd * ed - ctrl.kp * e
        qdd = loaded.forward_dynamics(state.q, state.qd, ctrl(state, ref))
        eta = qdd_bar - qdd + ctrl.kp * e + ctrl.kd * ed + w
        xi = np.linalg.norm(np.r_[e, ed])
        rho = ctrl.betas @ [1.0, xi, xi**2]
        worst = max(worst, np.linalg.norm(eta) / rho)
        z = ctrl.DtQ @ np.r_[e, ed]
        if np.linalg.norm(z) >= ctrl.eps:
            assert z @ (eta - w) < 0
    assert worst < 1.0
