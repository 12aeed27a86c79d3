"""The joint-space baselines: gain formulas (pure functions), the robust and adaptive laws' algebra, gain
validation and reset, and closed-loop behaviour in the real PyBullet env with numeric bounds.

Closed-loop bars (the project's headline results) run on the evaluation seeds (robot_envs.core.seeds: no gain was
chosen on them), full 10 s episodes included (about 10 s in all).
The gain design's pure functions: test_controllers_gains.py; the robust law's notes: test_controllers_robust.py."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from _controllers import DT, _sample_state

import baselines
import robot_envs  # noqa: F401  (registers the env)
from baselines import gains as G
from baselines.joint import PID, AdaptiveInverseDynamics, PICascade, RobustInverseDynamics
from robot_envs.core.control import JOINT_CONTROLLERS, JointReference, JointState, load_entry_point
from robot_envs.core.robots import ROBOT_NAMES
from robot_envs.core.seeds import EVALUATION_SEEDS

ENV_ID = "robot_envs/JointTracking-v0"


# -- controllers on the model (no closed loop) ----------------------------------------------------------
def test_controllers_use_robot_spec(plant):
    model = plant.model
    spec = G.ROBOT_SPECS["panda"]
    b = np.diag(model.inertia_matrix(model.home))
    pid = baselines.make("pid", model, DT)
    for got, want in zip((pid.kp, pid.ki, pid.kd), G.pid(spec, b)):
        np.testing.assert_allclose(got, want, rtol=1e-12)
    ct = baselines.make("computed_torque", model, DT, omega_n=30.0)
    np.testing.assert_allclose(ct.kp, 900.0)
    np.testing.assert_allclose(ct.kd, 60.0)
    pdg = baselines.make("pd_gravity", model, DT, kp=5.0)
    np.testing.assert_allclose(pdg.kp, 5.0)
    np.testing.assert_allclose(pdg.kd, 2 * spec.zeta * spec.omega_n * b)


def test_robust_lyapunov_and_boundary_layer(plant):
    model, n = plant.model, plant.model.nq
    for kwargs in ({}, {"layer_gain_dt": 0.5, "sliding_slope": 8.0}, {"rho": 3.0, "omega_n": 20.0}):
        ctrl = baselines.make("robust", model, DT, **kwargs)
        assert isinstance(ctrl, RobustInverseDynamics)
        h = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(ctrl.kp), -np.diag(ctrl.kd)]])
        residual = h.T @ ctrl.Q + ctrl.Q @ h + ctrl.P
        assert np.abs(residual).max() <= 1e-10 * np.abs(ctrl.P).max()
        assert np.linalg.eigvalsh(ctrl.P).min() > 0
        assert np.linalg.eigvalsh(0.5 * (ctrl.Q + ctrl.Q.T)).min() > 0
        np.testing.assert_allclose(ctrl.DtQ, ctrl.Q[n:, :])
        # z ∝ q̃̇ + λ q̃: q12 / q22 = λ.
        lam = kwargs.get("sliding_slope", ctrl.spec.omega_n)
        np.testing.assert_allclose(np.diag(ctrl.DtQ[:, :n]) / np.diag(ctrl.DtQ[:, n:]), lam, rtol=1e-9)
        assert ctrl.rho > 0 and ctrl.eps > 0
        # Inside the boundary layer the extra term is linear: its gain on q̃̇ times dt is layer_gain_dt.
        q, qd, qdd = _sample_state(model)
        delta = 1e-3 * ctrl.eps / np.abs(ctrl.DtQ).max()
        for j in (0, n - 1):
            ed = np.zeros(n)
            ed[j] = delta
            state = JointState(q, qd - ed, 0.0)
            y = ctrl.outer_loop(state, JointReference(q, qd, qdd))
            w = y - qdd - ctrl.kd * ed
            z = ctrl.DtQ @ np.concatenate([np.zeros(n), ed])
            assert np.linalg.norm(z) < ctrl.eps
            gain = w[j] / delta
            assert gain * DT == pytest.approx(kwargs.get("layer_gain_dt", 0.2), rel=1e-9)
            np.testing.assert_allclose(np.delete(w, j), 0.0, atol=1e-15)
        # Outside the layer ‖w‖ = ρ.
        e = np.full(n, 0.1)
        w = ctrl.outer_loop(JointState(q - e, qd, 0.0), JointReference(q, qd, qdd)) - qdd - ctrl.kp * e
        assert np.linalg.norm(w) == pytest.approx(ctrl.rho, rel=1e-12)


def test_robust_rejects_bad_layer(plant):
    for kwargs in ({"layer_gain_dt": 0.0}, {"layer_gain_dt": 2.0}, {"sliding_slope": 0.0}, {"sliding_slope": 1e3}):
        with pytest.raises(ValueError):
            baselines.make("robust", plant.model, DT, **kwargs)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_adaptive_true_parameters_zero_error_is_inverse_dynamics(plant, payload_plant, seed):
    for p in (plant, payload_plant):
        ctrl = baselines.make("adaptive", plant.model, DT)
        assert isinstance(ctrl, AdaptiveInverseDynamics)
        true = p.plant_model.parameters()
        assert true.shape == ctrl.pi_hat.shape
        ctrl.pi_hat = true.copy()
        q, qd, qdd = _sample_state(p.plant_model, seed)
        tau = ctrl(JointState(q, qd, 0.0), JointReference(q, qd, qdd))
        np.testing.assert_allclose(tau, p.plant_model.inverse_dynamics(q, qd, qdd), rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(ctrl.pi_hat, true)  # σ = 0: no adaptation


def test_adaptive_nominal_estimate_is_model(plant):
    ctrl = baselines.make("adaptive", plant.model, DT)
    np.testing.assert_array_equal(ctrl.pi_hat, plant.model.parameters())
    q, qd, qdd = _sample_state(plant.model, 3)
    ct = baselines.make("computed_torque", plant.model, DT)
    np.testing.assert_allclose(ctrl(JointState(q, qd, 0.0), JointReference(q, qd, qdd)),
                               ct(JointState(q, qd, 0.0), JointReference(q, qd, qdd)), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", list(JOINT_CONTROLLERS))
def test_unknown_gain_key_names_valid_keys(plant, name):
    cls = load_entry_point(JOINT_CONTROLLERS[name])
    with pytest.raises(ValueError) as exc:
        baselines.make(name, plant.model, DT, not_a_gain=1.0)
    message = str(exc.value)
    assert "not_a_gain" in message
    for field in dataclasses.fields(cls.Gains):
        assert field.name in message


@pytest.mark.parametrize("name", list(JOINT_CONTROLLERS))
def test_every_controller_builds_and_is_finite(plant, name):
    ctrl = baselines.make(name, plant.model, DT)
    q, qd, qdd = _sample_state(plant.model, 4)
    tau = ctrl(JointState(q - 0.01, qd, 0.0), JointReference(q, qd, qdd))
    assert tau.shape == (plant.model.nq,) and np.all(np.isfinite(tau))
    residual = np.arange(plant.model.nq, dtype=float)
    ctrl.reset()
    np.testing.assert_allclose(ctrl(JointState(q - 0.01, qd, 0.0), JointReference(q, qd, qdd), residual), tau + residual, rtol=1e-12, atol=1e-12)


def test_bad_gains(plant):
    with pytest.raises(ValueError):
        baselines.make("pid", plant.model, DT, kp=[np.nan] * 7)
    with pytest.raises(ValueError):
        baselines.make("pid", plant.model, 0.0)
    with pytest.raises(ValueError):
        baselines.make("adaptive", plant.model, DT, zeta=0.5)


@pytest.mark.parametrize("name", ["pid", "pi_cascade", "adaptive"])
def test_reset_clears_internal_state(plant, name):
    model = plant.model
    ctrl = baselines.make(name, model, DT)
    fresh = baselines.make(name, model, DT)
    q, qd, qdd = _sample_state(model, 5)
    state, ref = JointState(q - 0.05, qd + 0.1, 0.0), JointReference(q, qd, qdd)
    first = ctrl(state, ref)
    for _ in range(50):
        ctrl(state, ref)
    assert not np.allclose(ctrl(state, ref), first)
    if isinstance(ctrl, (PID, PICascade)):
        assert np.abs(ctrl.integral).max() > 0
    ctrl.reset()
    if isinstance(ctrl, (PID, PICascade)):
        np.testing.assert_array_equal(ctrl.integral, 0.0)
    else:
        np.testing.assert_array_equal(ctrl.pi_hat, ctrl.pi0)
    np.testing.assert_array_equal(ctrl(state, ref), fresh(state, ref))


# -- closed loop in PyBullet ----------------------------------------------------------------------------
def episode_errors(controller, robot="panda", seed=0, steps=None, **kwargs):
    """(tracking errors (steps × n), times, unstable) of a zero-action episode."""
    env = gym.make(ENV_ID, robot=robot, controller=controller, **kwargs)
    try:
        env.reset(seed=seed)
        errors, times, unstable = [], [], False
        n = env.action_space.shape[0]
        for _ in range(steps or env.unwrapped.episode_steps):
            _, _, _, truncated, info = env.step(np.zeros(n))
            errors.append(info["tracking_error"])
            times.append(info["time"])
            unstable = unstable or info["unstable"]
            if truncated:
                break
        return np.array(errors), np.array(times), unstable
    finally:
        env.close()


def rms(errors):
    return float(np.sqrt(np.mean(np.square(errors))))


#: RMS error bound (rad) over the first second on the Panda, per controller: the model-free loops lag the
#: reference (PID 0.052 rad, PD + gravity 0.012 on seed 100), the model-based ones track to ≤ 6.3e-5.
SMOKE_RMS = {"pid": 0.06, "pi_cascade": 0.06, "pd_gravity": 0.02, "feedforward": 1e-4, "computed_torque": 1e-4,
             "robust": 1e-4, "adaptive": 1e-4}


@pytest.mark.bars
def test_closed_loop_smoke_every_controller_tracks():
    """Short and unmarked: 1 s of every baseline on the Panda stays stable and tracks."""
    seed = EVALUATION_SEEDS[0]
    assert set(SMOKE_RMS) == set(JOINT_CONTROLLERS)
    for name in JOINT_CONTROLLERS:
        errors, _, unstable = episode_errors(name, seed=seed, steps=50)
        assert not unstable and np.all(np.isfinite(errors))
        assert rms(errors) <= SMOKE_RMS[name], (name, rms(errors))
    ct, _, _ = episode_errors("computed_torque", seed=seed, steps=50)
    pdg, _, _ = episode_errors("pd_gravity", seed=seed, steps=50)
    assert rms(ct) <= 1e-4 and rms(pdg) >= 50 * rms(ct), (rms(ct), rms(pdg))


@pytest.mark.parametrize("seed", EVALUATION_SEEDS)
@pytest.mark.bars
def test_nominal_computed_torque_vs_pd_gravity(seed):
    ct, _, ct_unstable = episode_errors("computed_torque", seed=seed)
    pdg, _, pdg_unstable = episode_errors("pd_gravity", seed=seed)
    assert len(ct) == 500 and len(pdg) == 500 and not ct_unstable and not pdg_unstable
    assert rms(ct) <= 1e-4, f"computed_torque RMS {rms(ct):.3g} rad"
    assert rms(pdg) >= 50 * rms(ct), f"pd_gravity RMS {rms(pdg):.3g} vs computed_torque {rms(ct):.3g} (ratio {rms(pdg) / rms(ct):.1f})"


@pytest.mark.parametrize("seed", EVALUATION_SEEDS)
@pytest.mark.bars
def test_payload_adaptive_and_robust_beat_computed_torque(seed):
    window = 250  # the last 5 s of 10 s at 50 Hz
    results = {}
    for name in ("computed_torque", "adaptive", "robust"):
        errors, _, unstable = episode_errors(name, seed=seed, payload_mass=2.0)
        assert len(errors) == 500 and not unstable, name
        results[name] = rms(errors[-window:])
    ct = results["computed_torque"]
    assert results["adaptive"] <= ct / 5, f"adaptive {results['adaptive']:.3g} vs computed_torque {ct:.3g}"
    assert results["robust"] <= ct / 3, f"robust {results['robust']:.3g} vs computed_torque {ct:.3g}"


@pytest.mark.bars
def test_pid_and_cascade_place_the_same_poles_in_closed_loop():
    pid, _, _ = episode_errors("pid", seed=EVALUATION_SEEDS[0])
    cascade, _, _ = episode_errors("pi_cascade", seed=EVALUATION_SEEDS[0])
    assert rms(cascade) == pytest.approx(rms(pid), rel=0.05)


@pytest.mark.parametrize("seed", EVALUATION_SEEDS)
@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_pd_gravity_regulation(robot, seed):
    offset = 0.2
    env = gym.make(ENV_ID, robot=robot, controller="pd_gravity", trajectory_kwargs={"amplitude": 0.0}, episode_seconds=4.0)
    try:
        u = env.unwrapped
        env.reset(seed=seed)  # the seed draws the set-point
        # amplitude 0: a constant reference (the set-point).
        np.testing.assert_array_equal(u._ref_q, np.broadcast_to(u._ref_q[0], u._ref_q.shape))
        np.testing.assert_array_equal(u._ref_qd, 0.0)
        np.testing.assert_array_equal(u._ref_qdd, 0.0)
        q0 = u._ref_q[0] - offset
        lim = u.robot.limits
        assert np.all(q0 > lim.lower) and np.all(q0 < lim.upper)
        u.robot.set_state(q0, np.zeros(u.n))
        max_error, times = [], []
        for _ in range(u.episode_steps):
            _, _, _, truncated, info = env.step(np.zeros(u.n))
            assert not info["unstable"]
            max_error.append(np.abs(info["tracking_error"]).max())
            times.append(info["time"])
            if truncated:
                break
    finally:
        env.close()
    max_error, times = np.array(max_error), np.array(times)
    assert max_error[0] > 0.1  # it did start away from the set-point
    late = times >= 3.0 - 1e-9
    assert late.any() and max_error[late].max() <= 1e-3, f"{robot}, seed {seed}: max |error| after 3 s = {max_error[late].max():.3g} rad"


def test_computed_torque_error_is_first_order_in_dt():
    """With an exact model the only error left is the zero-order hold of τ over a physics step: halving
    dt halves it. A model that did not describe the plant would leave an error that does not shrink."""
    import importlib.util
    import os

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts", "dt_sweep.py")
    spec = importlib.util.spec_from_file_location("dt_sweep", path)
    sweep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sweep)
    coarse, fine = sweep.rms_error(1e-3, seconds=2.0), sweep.rms_error(5e-4, seconds=2.0)
    assert 1.8 < coarse / fine < 2.2, (coarse, fine)


@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_default_spec_keeps_decentralized_loops_discrete_stable(robot):
    """The documented reason for each robot's ω_n: dt·eig(B(q)⁻¹K_D) ≤ 1.5 along the tuning seeds' references
    (the seeds ω_n was chosen on)."""
    from baselines.gains import closed_loop_spec, decentralized_damping_number, reference_postures
    from robot_envs.core.seeds import TUNING_SEEDS
    from robot_envs.model import RobotModel

    model = RobotModel.from_urdf(robot)
    postures = reference_postures(model, seeds=TUNING_SEEDS)
    assert decentralized_damping_number(model, 1e-3, closed_loop_spec(model.name), postures) <= 1.5
    if robot == "panda":
        # ...and the reason it is not 20: there the number passes 2, the discrete stability limit.
        assert decentralized_damping_number(model, 1e-3, closed_loop_spec("panda", omega_n=20.0), postures) > 2.0


@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_adaptive_recovers_from_a_step_error_without_winding_up(robot):
    """A 0.2 rad step error saturates some arms' motors; adapting to torques the plant never received
    once drove the UR5's error to 0.78 rad. The coupled Slotine–Li loop overshoots a little even with
    exact parameters and no adaptation (0.26 rad on the Panda), so the bound is 1.5× the step; and the
    error must settle."""
    env = gym.make(ENV_ID, robot=robot, controller="adaptive", trajectory_kwargs={"amplitude": 0.0}, episode_seconds=3.0)
    try:
        env.reset(seed=0, options={"initial_error": 0.2})
        worst, last = 0.0, None
        while True:
            _, _, _, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            assert not info["unstable"]
            last = np.abs(info["tracking_error"]).max()
            worst = max(worst, last)
            if truncated:
                break
    finally:
        env.close()
    assert worst <= 0.3, f"{robot}: the error grew to {worst:.3f} rad after a 0.2 rad step"
    assert last <= 1e-2, f"{robot}: still {last:.3g} rad off after 3 s"


def test_adaptive_freeze_looks_at_the_torque_commanded_with_the_residual(plant):
    """In residual RL the torque sent is law + residual: a residual that saturates it must freeze the update."""
    import baselines
    from robot_envs.core.control import JointReference, JointState

    model = plant.model
    ctrl = baselines.make("adaptive", model, 1e-3)
    q = model.home
    state = JointState(q - 0.01, np.zeros(model.nq), 0.0)  # σ ≠ 0: the law wants to adapt
    ref = JointReference(q, np.zeros(model.nq), np.zeros(model.nq))
    ctrl(state, ref)
    assert not np.array_equal(ctrl.pi_hat, ctrl.pi0)
    ctrl.reset()
    ctrl(state, ref, residual=10.0 * model.effort_limit)
    np.testing.assert_array_equal(ctrl.pi_hat, ctrl.pi0)


# -- adaptive: the notes' constant gain (reference), the normalized gain, friction columns -------------------
@pytest.mark.parametrize("friction", [False, True])
@pytest.mark.parametrize("normalization", [None, 10.0])
def test_adaptive_one_call_is_the_law(plant, normalization, friction):
    """τ = Yπ̂ + K_D σ with the π̂ before the call, then π̂ ← π̂ + dt·Γ Yᵀσ, Γ = blockdiag(γI, γ_f I) (÷ 1 + ‖Y‖²_F/ν²)."""
    model = plant.model
    gamma, gamma_f = 7.0, 70.0
    ctrl = baselines.make("adaptive", model, DT, adaptation_rate=gamma, normalization=normalization, friction=friction,
                          friction_adaptation_rate=gamma_f)
    q, qd, qdd = _sample_state(model, 7)
    e, ed = np.full(model.nq, 0.02), np.linspace(-0.1, 0.1, model.nq)
    state, ref = JointState(q - e, qd - ed, 0.0), JointReference(q, qd, qdd)
    lam, kd = 12.0, 12.0 * np.diag(model.inertia_matrix(model.home))  # Λ = ω_n, K_D = (2ζ−1)ω_n b at the Panda's spec
    sigma = ed + lam * e
    y = model.slotine_li_regressor(state.q, state.qd, qd + lam * e, qdd + lam * ed)
    pi = model.parameters()
    if friction:
        y = np.hstack([y, np.diag(state.qd), np.diag(np.sign(state.qd))])
        pi = np.concatenate([pi, np.zeros(2 * model.nq)])
    ctrl.pi_hat = pi + 0.01  # away from the model: the torque must use the current estimate
    tau = ctrl(state, ref)
    np.testing.assert_allclose(tau, y @ (pi + 0.01) + kd * sigma, rtol=1e-10, atol=1e-10)
    rates = np.where(np.arange(len(pi)) < 10 * model.nq, gamma, gamma_f)
    scale = 1.0 if normalization is None else 1.0 / (1.0 + np.sum(y * y) / normalization**2)
    np.testing.assert_allclose(ctrl.pi_hat - (pi + 0.01), DT * scale * rates * (y.T @ sigma), rtol=1e-10, atol=1e-16)


def _exact_adaptive_run(plant_model, ctrl, seconds, dt):
    """A closed loop integrated by Pinocchio (semi-implicit Euler at the controller's dt, no PyBullet): regulation
    at q̄ = q₀ from a 0.1 rad error. Returns the Lyapunov function V(t) of the notes and ∫(q̃̇ᵀK_Dq̃̇ + q̃ᵀΛK_DΛq̃)dt."""
    n = plant_model.nq
    q_bar, zero = ctrl.model.home, np.zeros(n)
    q, qd = q_bar - 0.1, zero.copy()
    pi_true = plant_model.parameters()
    ref = JointReference(q_bar, zero, zero)
    values, dissipated, total = [], [], 0.0
    for _ in range(int(round(seconds / dt))):
        e, ed = q_bar - q, -qd
        sigma = ed + ctrl.lam * e
        pi_err = ctrl.pi_hat - pi_true
        values.append(0.5 * sigma @ plant_model.inertia_matrix(q) @ sigma + ctrl.lam * e @ (ctrl.kd * e)
                      + 0.5 * pi_err @ pi_err / ctrl.gamma)
        dissipated.append(total)
        tau = ctrl(JointState(q, qd, 0.0), ref)
        total += dt * (ed @ (ctrl.kd * ed) + ctrl.lam**2 * e @ (ctrl.kd * e))
        qd = qd + dt * plant_model.forward_dynamics(q, qd, tau)
        q = q + dt * qd
    return np.array(values), np.array(dissipated)


def test_adaptive_constant_gain_law_is_the_notes_lyapunov_function(plant, payload_plant):
    """The notes' constant-gain law on the 2 kg payload, integrated exactly at 0.1 ms for 0.5 s: V = ½σᵀBσ + q̃ᵀΛK_Dq̃
    + π̃ᵀπ̃/(2γ) never grows, and falls by the dissipation ∫q̃̇ᵀK_Dq̃̇ + q̃ᵀΛK_DΛq̃ (V̇ of the notes) to within 2 %."""
    dt = 1e-4
    ctrl = baselines.make("adaptive", plant.model, dt, normalization=None, adaptation_rate=10.0, freeze_on_saturation=False)
    v, dissipated = _exact_adaptive_run(payload_plant.plant_model, ctrl, 0.5, dt)
    assert np.diff(v).max() <= 1e-6 * v[0], np.diff(v).max() / v[0]
    drop = v[0] - v[-1]
    assert drop > 0.5 * v[0]
    assert drop == pytest.approx(dissipated[-1], rel=0.02), (drop, dissipated[-1])
    # Bounded estimates, not convergence (the notes: only Y(π̂ − π) → 0): π̃'s share of V stays below V(0).
    pi_err = ctrl.pi_hat - payload_plant.plant_model.parameters()
    assert 0.5 * pi_err @ pi_err / ctrl.gamma <= v[0]


def test_adaptive_learns_the_simulated_friction():
    """PyBullet with viscous and Coulomb friction unknown to the model, 3 s on an evaluation seed: with the friction
    columns the estimates F̂_v, F̂_s (from 0) move toward the simulated values and the error falls below the law's
    without them."""
    from robot_envs.core.seeds import EVALUATION_SEEDS

    f_v = np.array([1.0, 1.0, 1.0, 1.0, 0.2, 0.2, 0.2])
    f_s = 0.5 * f_v
    results = {}
    for friction in (False, True):
        env = gym.make(ENV_ID, robot="panda", controller="adaptive", viscous_friction=f_v, coulomb_friction=f_s,
                       episode_seconds=3.0, controller_kwargs={"friction": friction, "friction_adaptation_rate": 300.0})
        try:
            env.reset(seed=EVALUATION_SEEDS[0])
            errors = []
            while True:
                _, _, _, truncated, info = env.step(np.zeros(7))
                assert not info["unstable"]
                errors.append(info["tracking_error"])
                if truncated:
                    break
            results[friction] = (rms(errors[-50:]), env.unwrapped.controller.pi_hat[70:].copy())
        finally:
            env.close()
    estimate = results[True][1]
    truth = np.concatenate([f_v, f_s])
    # Measured 0.755: q̇ and sgn q̇ are correlated along a multisine, so the F_v/F_s split is learnt slowly.
    assert np.linalg.norm(estimate - truth) <= 0.8 * np.linalg.norm(truth), estimate
    assert np.all(estimate[:4] > 0.0) and np.all(estimate[7:11] > 0.2), estimate
    assert results[True][0] <= 0.5 * results[False][0], (results[True][0], results[False][0])


def _load_dt_sweep():
    import importlib.util
    import os

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts", "dt_sweep.py")
    spec = importlib.util.spec_from_file_location("dt_sweep", path)
    sweep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sweep)
    return sweep


#: (measured c, bound on |c/c_dynamic − 1|) on the Panda, seed 100, dt = 1 ms, 3 s (last 2 s), exact model.
INTEGRATION_LAG = {
    "computed_torque": (-0.0760, 0.05),
    "feedforward": (-0.0754, 0.08),
    "robust": (-0.0427, 0.02),
    "adaptive_frozen": (-0.0636, 0.09),
}


@pytest.mark.parametrize("name", list(INTEGRATION_LAG))
def test_nominal_error_is_the_integration_lag_of_the_error_loop(name):
    """Semi-implicit Euler injects a velocity ½dt q̈: the nominal error is q̃ ≈ c·dt·q̄̈ with c set by the error loop's
    K_P⁻¹K_D (scripts/dt_sweep.py), not by the model — −0.076 for computed torque against −0.043 for robust's
    stiffer in-layer loop. The adaptive law with γ = 0 follows its loop's prediction; with adaptation π̂ absorbs a
    third of the lag (c ≈ −0.052: the estimate drifts off the true parameters to fit an integration error)."""
    sweep = _load_dt_sweep()
    controller, kwargs = ("adaptive", {"adaptation_rate": 0.0}) if name == "adaptive_frozen" else (name, None)
    got = sweep.error_coefficient(controller, seconds=3.0, controller_kwargs=kwargs)
    measured, tolerance = INTEGRATION_LAG[name]
    assert got["measured"] == pytest.approx(measured, rel=0.03), got
    assert abs(got["measured"] / got["dynamic"] - 1) <= tolerance, got


def test_adaptation_absorbs_part_of_the_integration_lag():
    sweep = _load_dt_sweep()
    got = sweep.error_coefficient("adaptive", seconds=3.0)
    assert 0.6 <= got["measured"] / got["dynamic"] <= 0.8, got
