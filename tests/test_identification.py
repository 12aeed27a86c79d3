"""Dynamic parameter identification (issue 22, notes 2.1.7.1): the regressor, the base parameters, the excitation, the
estimators, the filters, the model file and the CLI front — against independent oracles: Pinocchio's RNEA, the
simulated plant's own parameters and torques (real PyBullet), numpy's SVD rank, analytic derivatives, physics."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from robot_envs.envs.identification_data import ExperimentConfig, IdentificationPlant, ProcessingConfig, identification_samples
from robot_envs.model import RobotModel
from robot_envs.model import identification as ident
from robot_envs.model.excitation import (ExcitationConfig, FourierTrajectory, check_limits, excitation_condition_number,
                                         limits_for, optimize_excitation, random_excitation)

N = 7


@pytest.fixture(scope="module")
def panda():
    return RobotModel.from_urdf("panda")


@pytest.fixture(scope="module")
def base(panda):
    return ident.base_parameters(panda, rng=np.random.default_rng(11))


# -- the regressor and the base parameters ------------------------------------------------------------------
def test_regressor_times_parameters_is_rnea_torque(panda):
    """Y(q, q̇, q̈) π = RNEA(q, q̇, q̈) at random states, for the nominal model and one carrying a 2 kg load."""
    rng = np.random.default_rng(0)
    for model in (panda, panda.perturbed(payload_mass=2.0, payload_offset=(0.01, -0.02, 0.05))):
        pi = model.parameters()
        for q, qd, qdd in zip(*ident.random_states(model, 20, rng, speed=1.5, acceleration=3.0)):
            tau = pin.rnea(model.pin_model, model.pin_model.createData(), q, qd, qdd)
            assert np.allclose(model.regressor(q, qd, qdd) @ pi, tau, rtol=0, atol=1e-9)


def test_stacked_regressor_with_friction_columns(panda):
    """Ȳ's rows are the samples' Y one after the other; the friction columns add F_v q̇ + F_s sgn q̇."""
    rng = np.random.default_rng(1)
    q, qd, qdd = ident.random_states(panda, 5, rng)
    fv, fs = rng.uniform(0.1, 1, N), rng.uniform(0.1, 1, N)
    w = ident.stacked_regressor(panda, q, qd, qdd, friction=True)
    tau = ident.stacked_regressor(panda, q, qd, qdd, friction=True) @ ident.full_parameters(panda, fv, fs)
    expected = np.concatenate([panda.inverse_dynamics(*s) + fv * s[1] + fs * np.sign(s[1]) for s in zip(q, qd, qdd)])
    assert w.shape == (5 * N, 12 * N)
    assert np.allclose(tau, expected, atol=1e-9)


def test_base_parameters_rank_is_the_regressor_rank_and_reproduce_every_torque(panda, base):
    """r = rank Ȳ (numpy's SVD on other states); Ȳ_b Kπ = Ȳπ for any π, and moving π along the unidentifiable
    directions changes no torque."""
    rng = np.random.default_rng(2)
    w = ident.stacked_regressor(panda, *ident.random_states(panda, 150, rng))
    assert base.rank == np.linalg.matrix_rank(w) == 43
    assert np.linalg.matrix_rank(base.reduce(w)) == base.rank
    for _ in range(3):
        pi = rng.standard_normal(base.count)
        assert np.allclose(base.reduce(w) @ base.of(pi), w @ pi, atol=1e-9 * np.abs(w @ pi).max())
    z = base.nullspace_projector() @ rng.standard_normal(base.count)
    assert np.linalg.norm(z) > 0.1
    assert np.allclose(w @ z, 0.0, atol=1e-9)


def test_unidentifiable_parameters_are_the_physically_silent_ones(base):
    """Joint 1's axis is vertical and fixed: of link 1 only I_zz acts (mass and first moments meet no gravity torque,
    the other inertias no motion); link 2 (axis through joint 1's) leaves m_2 and its moment along its axis silent."""
    silent = {base.names[i] for i in base.unidentifiable}
    link1 = {f"panda_joint1.{p}" for p in ident.BODY_PARAMETERS if p != "Izz"}
    assert silent == link1 | {"panda_joint2.m", "panda_joint2.mcz"}
    assert "panda_joint7.Izz" in base.identifiable_alone()
    assert any("panda_joint1.Izz" in label.split(" ")[0] for label in base.labels())


def test_masses_regroup_onto_proximal_first_moments_at_the_link_lengths(base):
    """Khalil's regrouping: a distal mass acts on a proximal link's first moment through the offset between their
    joints — the Panda URDF's 0.316 m (joint 3 above joint 2), 0.0825 m (joint 4's offset), 0.384 m, 0.088 m."""
    labels = {label.split(" ")[0]: label for label in base.labels()}
    assert all(f"0.316 panda_joint{j}.m" in labels["panda_joint3.mcz"] for j in range(3, 8))
    assert all(f"0.0825 panda_joint{j}.m" in labels["panda_joint3.mcx"] for j in range(4, 8))
    assert all(f"0.384 panda_joint{j}.m" in labels["panda_joint5.mcz"] for j in range(5, 8))
    assert labels["panda_joint6.mcx"] == "panda_joint6.mcx + 0.088 panda_joint7.m"


# -- excitation ---------------------------------------------------------------------------------------------
def test_fourier_derivatives_are_the_time_derivatives():
    rng = np.random.default_rng(3)
    traj = FourierTrajectory(rng.standard_normal(N), rng.standard_normal((N, 4)), rng.standard_normal((N, 4)), 2 * np.pi * 0.2)
    t = np.linspace(0, 5, 50001)
    q, qd, qdd = traj.sample(t)
    dt = t[1] - t[0]
    assert np.allclose(np.gradient(q, dt, axis=0)[1:-1], qd[1:-1], atol=1e-6)
    assert np.allclose(np.gradient(qd, dt, axis=0)[1:-1], qdd[1:-1], atol=1e-5)
    assert np.allclose(traj.sample([0.0])[0], traj.sample([traj.period])[0], atol=1e-12)  # periodic


@pytest.fixture(scope="module")
def excitation(panda, base):
    config = ExcitationConfig(max_iterations=8, acceleration_limit=(8.0, 4.0, 5.0, 6.0, 8.0, 10.0, 10.0), base_frequency=0.2)
    return optimize_excitation(panda, config, base=base), config


@pytest.mark.bars
def test_optimised_excitation_is_better_conditioned_and_inside_the_limits(panda, base, excitation):
    exc, config = excitation
    limits = limits_for(panda, config)
    # A grid 5× denser than the one the coefficients were shrunk on, and off its points.
    check_limits(exc.trajectory, limits, np.linspace(0.0013, exc.trajectory.period, 10 * config.check_samples))
    cond = excitation_condition_number(panda, exc.trajectory, base, 250)
    assert cond < exc.random_condition_number / 5
    assert abs(cond - exc.condition_number) < 0.5 * exc.condition_number


def test_random_excitation_touches_its_tightest_limit(panda):
    config = ExcitationConfig()
    limits = limits_for(panda, config)
    traj = random_excitation(limits, config, np.random.default_rng(4))
    t = np.linspace(0, traj.period, 4000)
    check_limits(traj, limits, t)
    q, qd, qdd = traj.sample(t)
    closeness = max(np.max(np.abs(qd) / limits.velocity), np.max(np.abs(qdd) / limits.acceleration),
                    np.max((q - limits.lower) / (limits.upper - limits.lower)))
    assert closeness > 0.98


def test_a_trajectory_beyond_the_limits_is_refused_with_the_joint_and_the_range(panda):
    config = ExcitationConfig()
    limits = limits_for(panda, config)
    traj = random_excitation(limits, config, np.random.default_rng(5))
    wide = FourierTrajectory(traj.q0, 1.5 * traj.a, 1.5 * traj.b, traj.omega)
    with pytest.raises(ValueError, match=r"violates the (position|velocity|acceleration) limit of joint \d.*valid range is \["):
        check_limits(wide, limits, np.linspace(0, traj.period, 2000))
    shifted = FourierTrajectory(traj.q0 + np.r_[0, 0, 0, 5.0, 0, 0, 0], traj.a, traj.b, traj.omega)
    with pytest.raises(ValueError, match=r"position limit of joint 3.*valid range is \[-2.9916, -0.15\] rad"):
        check_limits(shifted, limits, np.linspace(0, traj.period, 2000))
    with IdentificationPlant("panda") as plant, pytest.raises(ValueError, match=r"position limit of joint 3.*valid range is \[-3.1416, 0\] rad"):
        plant.run(shifted, 0.1)


# -- identification in the PyBullet plant ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def noise_free(panda, base, excitation):
    """A 2 kg load unknown to the controller: four periods of the excitation and 2 s of a random validation one."""
    exc, config = excitation
    with IdentificationPlant("panda", ExperimentConfig(payload_mass=2.0, duration=4 * exc.trajectory.period)) as plant:
        rec = plant.run(exc.trajectory)
        val = random_excitation(limits_for(panda, config), config, np.random.default_rng(1000))
        rec_v = plant.run(val, 2.0)
        truth = plant.plant_model.parameters()
        plant_model = plant.plant_model
    return rec, rec_v, truth, plant_model


def _fit(base, panda, rec, processing=ProcessingConfig(), friction=False):
    q, qd, qdd, tau = identification_samples(rec, processing)
    w = ident.stacked_regressor(panda, q, qd, qdd, friction=friction)
    return w, ident.stack_torques(tau)


def assert_recovers(estimator, panda, base, noise_free, tolerance=1e-6):
    """The bar: β̂ within `tolerance` (relative, every base parameter) of the plant's Kπ, and the validation torques
    within `tolerance` N·m of those PyBullet recorded."""
    rec, rec_v, truth, _ = noise_free
    w, tau = _fit(base, panda, rec)
    beta = estimator(base.reduce(w), tau)
    beta_true = base.of(truth)
    relative = np.abs(beta - beta_true) / np.abs(beta_true)
    assert relative.max() <= tolerance, f"base parameter error {relative.max():.3g} (worst {base.labels()[relative.argmax()]})"
    wv, tau_v = _fit(base, panda, rec_v)
    error = np.abs(base.reduce(wv) @ beta - tau_v).max()
    assert error <= tolerance, f"validation torque error {error:.3g} N·m"


@pytest.mark.bars
def test_noise_free_ols_recovers_the_base_parameters_and_predicts_torques(panda, base, noise_free):
    assert_recovers(lambda w, t: ident.ols(w, t, N).values, panda, base, noise_free)


@pytest.mark.bars
def test_noise_free_wls_with_given_weights_recovers_them_too(panda, base, noise_free):
    assert_recovers(lambda w, t: ident.wls(w, t, N, sigma=np.r_[1, 1, 1, 1, 0.2, 0.2, 0.2]).values, panda, base, noise_free)


@pytest.mark.parametrize("broken", ["sign", "missing_column", "unweighted_rows_shuffled"])
@pytest.mark.bars
def test_a_broken_estimator_fails_the_recovery_check(panda, base, noise_free, broken):
    """The check above can fail: a wrong sign, a dropped column, regressor rows misaligned with the torques."""
    def estimator(w, t):
        if broken == "sign":
            return -ident.ols(w, t, N).values
        if broken == "missing_column":
            beta = np.zeros(w.shape[1])
            beta[1:] = ident.ols(w[:, 1:], t, N).values
            return beta
        return ident.ols(w, np.roll(t, N), N).values

    with pytest.raises(AssertionError):
        assert_recovers(estimator, panda, base, noise_free)


@pytest.mark.bars
def test_noise_free_physically_consistent_estimate(panda, base, noise_free):
    """The LMI estimate fits as well, and every body's pseudo-inertia is positive definite."""
    rec, _, truth, _ = noise_free
    w, tau = _fit(base, panda, rec)
    est = ident.physically_consistent(w, tau, N, panda.parameters(), base)
    assert np.all(ident.consistency_margin(est.values, N) > 0)
    assert np.max(np.abs(base.of(est.values) - base.of(truth)) / np.abs(base.of(truth))) <= 1e-6
    assert_recovers(lambda w_b, t: base.of(est.values), panda, base, noise_free)


@pytest.mark.bars
def test_noise_free_payload_on_the_known_arm(panda, noise_free):
    """τ̄ − Ȳπ_arm = Ȳ_L π_L recovers the 2 kg load: its mass, its centre where
    the plant put it (the end-effector frame, 0.212 m along link 7's z), and its 10 parameters."""
    rec, _, truth, _ = noise_free
    w, tau = _fit(None, panda, rec)
    load = ident.payload(w, tau, N, panda.parameters(), body=6)
    assert load.values[0] == pytest.approx(2.0, rel=1e-6)
    assert np.allclose(load.values[1:4] / load.values[0], [0.0, 0.0, 0.212], atol=1e-6)
    assert np.allclose(load.values, truth[60:70] - panda.parameters()[60:70], atol=1e-6)


@pytest.mark.bars
def test_the_simulator_acceleration_is_exact(noise_free):
    """PyBullet's q̈ = (q̇_{k+1} − q̇_k)/dt satisfies the plant's inverse dynamics with the recorded τ (RNEA oracle)."""
    rec, _, _, plant_model = noise_free
    for k in range(0, len(rec.t), 997):
        assert np.allclose(plant_model.inverse_dynamics(rec.q[k], rec.qd[k], rec.qdd[k]), rec.tau[k], atol=1e-8)


@pytest.mark.bars
def test_filtered_derivatives_need_the_integrator_offset(panda, base, noise_free):
    """Noise-free q through the filter and central differences: with q̇ moved back half a step (PyBullet's q_{k+1} =
    q_k + dt·q̇_{k+1}) the validation torques match the plant's within 5e-4 N·m RMS, 5× closer than without the
    offset or with Savitzky–Golay's in-window bias."""
    rec, rec_v, _, plant_model = noise_free
    qe, qde, qdde, _ = identification_samples(rec_v, ProcessingConfig())
    true = np.array([plant_model.inverse_dynamics(*s) for s in zip(qe, qde, qdde)])
    wv = base.reduce(ident.stacked_regressor(panda, qe, qde, qdde))
    errors = {}
    for name, config in (("offset", ProcessingConfig(derivatives="filtered")),
                         ("no offset", ProcessingConfig(derivatives="filtered", integrator_offset=False)),
                         ("savgol", ProcessingConfig(derivatives="filtered", differentiation="savgol"))):
        w, tau = _fit(base, panda, rec, config)
        beta = ident.ols(base.reduce(w), tau, N).values
        errors[name] = float(np.sqrt(np.mean(((wv @ beta).reshape(-1, N) - true) ** 2)))
    assert errors["offset"] < 5e-4 and 5 * errors["offset"] < min(errors["no offset"], errors["savgol"]), errors


@pytest.fixture(scope="module")
def noisy(panda, excitation):
    """Encoder noise 1e-4 rad and torque noise 0.05 N·m, 2 kg unknown load, 15 s of excitation, 5 s of validation."""
    exc, config = excitation
    cfg = ExperimentConfig(payload_mass=2.0, duration=15.0, encoder_noise_std=1e-4, torque_noise_std=0.05, seed=7)
    with IdentificationPlant("panda", cfg) as plant:
        rec = plant.run(exc.trajectory)
        val = random_excitation(limits_for(panda, config), config, np.random.default_rng(1000))
        rec_v = plant.run(val, 5.0)
        return rec, rec_v, plant.plant_model


@pytest.mark.bars
def test_noisy_wls_predicts_validation_torques_and_the_payload(panda, base, noisy):
    """With noisy encoders and torques, filtered derivatives: validation RMS error ≤ 5 % of the measured torque's RMS
    on joints 1–6, and the load's mass within 5 % (the issue's bars), on a short run. Joint 7's torque (RMS ≈ 0.02
    N·m: 0.007 kg·m² at ≤ 10 rad/s²) is below the filtered noise's, so its bar is against the noise-free torque the
    plant needed (RNEA of the plant's model on the simulator's states), where it holds at 5 % too."""
    rec, rec_v, plant_model = noisy
    processing = ProcessingConfig(derivatives="filtered")
    w, tau = _fit(base, panda, rec, processing)
    est = ident.wls(base.reduce(w), tau, N)
    wv, tau_v = _fit(base, panda, rec_v, processing)
    predicted = (base.reduce(wv) @ est.values).reshape(-1, N)
    measured = tau_v.reshape(-1, N)
    rms = np.sqrt(np.mean(measured**2, axis=0))
    error = np.sqrt(np.mean((predicted - measured) ** 2, axis=0))
    assert np.all(error[:6] <= 0.05 * rms[:6]), f"relative RMS errors {error / rms}"
    assert error[6] > 0.05 * rms[6]  # the noise floor the docstring names: if this fails, the test's premise moved
    qe, qde, qdde, _ = identification_samples(rec_v, ProcessingConfig(derivatives="exact"))
    true_tau = np.array([plant_model.inverse_dynamics(*s) for s in zip(qe, qde, qdde)])
    predicted_exact = (base.reduce(ident.stacked_regressor(panda, qe, qde, qdde)) @ est.values).reshape(-1, N)
    error_true = np.sqrt(np.mean((predicted_exact - true_tau) ** 2, axis=0))
    assert np.all(error_true <= 0.05 * np.sqrt(np.mean(true_tau**2, axis=0))), f"vs true: {error_true}"
    load = ident.payload(w, tau, N, panda.parameters(), body=6, sigma=est.residual_std)
    assert load.values[0] == pytest.approx(2.0, rel=0.05)
    # The filtered derivatives of the noisy q against the simulator's own, in the filter's band (the true q̈ also
    # carries the loop's kHz response to the noise, which no filter of q should keep).
    _, qd, qdd, _ = identification_samples(rec, processing)
    edge = int(round(processing.trim / rec.dt))
    sl = slice(edge, len(rec.t) - edge, processing.decimate)
    for estimate, exact in ((qd, rec.qd), (qdd, rec.qdd)):
        band = ident.lowpass(exact, rec.dt, processing.cutoff)[sl]
        relative = np.sqrt(np.mean((estimate - band) ** 2, axis=0) / np.mean(band**2, axis=0))
        assert relative.max() < 0.05, relative


def test_ols_covariance_matches_the_scatter_of_the_estimates():
    """σ̂²(ȲᵀȲ)⁻¹ against the empirical covariance of β̂ over 300 noise draws on a fixed Ȳ (white noise)."""
    rng = np.random.default_rng(8)
    w = rng.standard_normal((600, 4)) * [1, 2, 0.5, 3]
    beta = np.array([1.0, -2.0, 0.5, 3.0])
    draws = [ident.ols(w, w @ beta + 0.1 * rng.standard_normal(600), 3) for _ in range(300)]
    scatter = np.var([d.values for d in draws], axis=0)
    predicted = np.mean([np.diag(d.covariance) for d in draws], axis=0)
    assert np.allclose(scatter, predicted, rtol=0.25)


# -- estimators' input checks ---------------------------------------------------------------------------------
def test_too_few_samples_name_the_count_needed(panda, base):
    rng = np.random.default_rng(9)
    q, qd, qdd = ident.random_states(panda, 6, rng)
    w = base.reduce(ident.stacked_regressor(panda, q, qd, qdd))
    with pytest.raises(ValueError, match=r"too few samples: 6 samples × 7 joints = 42 equations for 43 parameters.*at least 7 samples"):
        ident.ols(w, w @ np.ones(43), N)
    with pytest.raises(ValueError, match="too few samples"):
        ident.wls(w, w @ np.ones(43), N, sigma=1.0)


def test_a_poor_excitation_is_named_rank_deficient(panda, base):
    """Samples all at one posture cannot separate the gravity parameters."""
    q = np.tile(panda.home, (40, 1))
    rng = np.random.default_rng(10)
    w = base.reduce(ident.stacked_regressor(panda, q, rng.standard_normal((40, N)), rng.standard_normal((40, N))))
    with pytest.raises(ValueError, match="rank deficient.*richer"):
        ident.ols(w, np.ones(len(w)), N)


def test_wls_and_consistent_argument_errors(panda, base):
    w = np.random.default_rng(0).standard_normal((70, 3))
    with pytest.raises(ValueError, match=r"σ_j must be > 0"):
        ident.wls(w, np.ones(70), N, sigma=0.0)
    with pytest.raises(ValueError, match="unknown solver 'GUROBI'; choose one of: CLARABEL, SCS"):
        ident.physically_consistent(np.ones((700, 70)), np.ones(700), N, np.ones(70), base, solver="GUROBI")
    with pytest.raises(ValueError, match=r"must be in \(0, 500\) Hz"):
        ident.lowpass(np.zeros((100, 2)), 1e-3, 600.0)


# -- physical consistency ------------------------------------------------------------------------------------
def test_pseudo_inertia_positive_for_real_bodies_and_not_for_impossible_ones(panda):
    for pi in panda.parameters().reshape(-1, 10):
        assert np.linalg.eigvalsh(ident.pseudo_inertia(pi))[0] > 0
    # A box of 1 kg, sides 0.1, 0.2, 0.3 m, centred at (0.1, 0, 0.2): physical.
    m, a, b, c = 1.0, 0.1, 0.2, 0.3
    box = pin.Inertia(m, np.array([0.1, 0.0, 0.2]), np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12)
    assert np.linalg.eigvalsh(ident.pseudo_inertia(box.toDynamicParameters()))[0] > 0
    # I_xx > I_yy + I_zz about the centre of mass breaks the triangle inequality; a negative mass breaks m > 0.
    bad = pin.Inertia(m, np.zeros(3), np.diag([0.5, 0.2, 0.2]))
    assert np.linalg.eigvalsh(ident.pseudo_inertia(bad.toDynamicParameters()))[0] < 0
    assert np.linalg.eigvalsh(ident.pseudo_inertia(np.r_[-1.0, 0, 0, 0, 0.1, 0, 0.1, 0, 0, 0.1]))[0] < 0


@pytest.mark.bars
def test_consistent_estimate_stays_physical_where_ols_does_not(panda, base):
    """Heavy torque noise on few samples: the completed OLS π has some body with an indefinite pseudo-inertia; the
    LMI estimate none, and it fits the data about as well."""
    rng = np.random.default_rng(12)
    q, qd, qdd = ident.random_states(panda, 60, rng, speed=0.5, acceleration=0.5)
    w = ident.stacked_regressor(panda, q, qd, qdd)
    tau = w @ panda.parameters() + 2.0 * rng.standard_normal(len(w))
    beta = ident.ols(base.reduce(w), tau, N).values
    completed = ident.complete(base, beta, panda.parameters())
    assert np.allclose(base.of(completed), beta, atol=1e-8)
    assert np.min(ident.consistency_margin(completed, N)) < 0
    est = ident.physically_consistent(w, tau, N, panda.parameters(), base)
    assert np.min(ident.consistency_margin(est.values, N)) > 0
    fit_ols, fit_lmi = np.linalg.norm(tau - w @ completed), np.linalg.norm(tau - w @ est.values)
    # OLS is the minimum in exact arithmetic; two residual norms computed apart: the bound with 1e-12 relative room
    assert fit_ols <= fit_lmi * (1 + 1e-12) and fit_lmi <= 1.1 * fit_ols


# -- filtering ----------------------------------------------------------------------------------------------------
def test_differentiate_recovers_analytic_derivatives_of_a_noisy_signal():
    dt, rng = 1e-3, np.random.default_rng(13)
    t = np.arange(0, 10, dt)
    w = 2 * np.pi * np.array([0.3, 0.7])
    q = np.sin(np.outer(t, w))
    qf, qd, qdd = ident.differentiate(q + 1e-4 * rng.standard_normal(q.shape), dt)
    inner = slice(500, -500)
    assert np.abs(qd - w * np.cos(np.outer(t, w)))[inner].max() < 0.02 * w.max()
    assert np.abs(qdd + w**2 * np.sin(np.outer(t, w)))[inner].max() < 0.05 * (w**2).max()
    # Zero phase: the filtered q has no lag (a causal 4th-order 10 Hz Butterworth would lag by ~ 0.05 rad here).
    assert np.abs(qf - q)[inner].max() < 2e-4
    with pytest.raises(ValueError, match="too few to differentiate"):
        ident.differentiate(q[:100], dt)


# -- the model file, the controller's model and the CLI -------------------------------------------------------------
@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from robot_envs.tools import identify

    out = tmp_path_factory.mktemp("identify") / "model.json"
    code = identify.main(["--robot", "panda", "--payload-mass", "2", "--duration", "5", "--validation-duration", "2",
                          "--iterations", "4", "--out", str(out), "--progress", "lines"])
    assert code == 0
    return out


@pytest.mark.bars
def test_cli_writes_the_model_the_plot_and_reports(model_file, capsys):
    data = json.loads(model_file.read_text())
    assert data["format"] == "robot_envs.identified/1" and data["robot"] == "panda"
    assert len(data["base"]["labels"]) == 43 and len(data["parameters"]["values"]) == 70
    assert data["parameters"]["physically_consistent"]
    assert data["excitation"]["condition_number"] < data["excitation"]["random_condition_number"]
    assert data["payload"]["mass"] == pytest.approx(2.0, rel=1e-6)
    for k in ("ols", "wls", "consistent"):
        assert data["truth"]["base_max_relative_error"][k] <= 1e-6
        assert max(data["validation"][k]["max_abs_error"]) <= 1e-6
    png = model_file.with_suffix(".png")
    assert png.exists() and png.stat().st_size > 20_000


@pytest.mark.bars
def test_cli_progress_is_one_line_per_item_off_a_terminal(tmp_path):
    out = tmp_path / "m.json"
    proc = subprocess.run([sys.executable, "-m", "robot_envs.tools.identify", "--duration", "2", "--validation-duration", "1",
                           "--iterations", "2", "--harmonics", "2", "--base-frequency", "0.5", "--no-plot", "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert any(line.startswith("identify: excitation [1/2 iter") and "cond(W_b)" in line for line in lines)
    assert any("excitation run [2/2 s" in line for line in lines)
    assert any("payload: m =" in line for line in lines)
    assert "cond(W_b) optimised" in proc.stdout and out.exists()


def test_cli_bad_input_exits_with_the_message(capsys):
    from robot_envs.tools import identify

    with pytest.raises(SystemExit) as exc:
        identify.main(["--payload-mass", "-1", "--out", "unused.json"])
    assert exc.value.code == 2
    assert "--payload-mass must be >= 0, got -1.0" in capsys.readouterr().err


@pytest.mark.bars
def test_identified_model_reproduces_the_plant_and_feeds_the_controllers(model_file, noise_free):
    """from_identified's B, n equal the loaded plant's (noise-free), make_plant accepts it, and computed torque on it
    tracks under the load as computed torque on the plant's own model does."""
    from robot_envs.envs.plant import make_plant
    from robot_envs.sim import World, WorldConfig

    _, _, _, plant_model = noise_free
    model = RobotModel.from_identified(str(model_file))
    rng = np.random.default_rng(14)
    for q, qd, qdd in zip(*ident.random_states(model, 10, rng)):
        assert np.allclose(model.inverse_dynamics(q, qd, qdd), plant_model.inverse_dynamics(q, qd, qdd), atol=1e-6)
    world = World(WorldConfig(dt=1e-3))
    try:
        plant = make_plant(world, "panda", payload_mass=2.0, controller_model=f"identified:{model_file}")
        assert np.allclose(plant.model.inverse_dynamics(q, qd, qdd), plant_model.inverse_dynamics(q, qd, qdd), atol=1e-6)
        assert np.allclose(plant.model.home, plant.plant_model.home)
    finally:
        world.close()
    with pytest.raises(ValueError, match="controller_model must be 'nominal' or 'identified:<path"):
        from robot_envs.model.identified import controller_model

        controller_model("identified", model)


@pytest.mark.bars
def test_computed_torque_on_the_identified_model_tracks_like_the_true_model(model_file):
    """JointTracking-v0, 2 kg unknown load, seed 100: the identified model's computed torque within 2× of the error
    with the plant's own model, and well under the nominal model's."""
    import gymnasium as gym

    from baselines.joint import ComputedTorque

    errors = {}
    for name in ("nominal", "identified", "true"):
        env = gym.make("robot_envs/JointTracking-v0", payload_mass=2.0, episode_seconds=2.0,
                       controller=None if name != "nominal" else "computed_torque").unwrapped
        if name != "nominal":
            model = RobotModel.from_identified(str(model_file)) if name == "identified" else env.plant_model
            env.controller = ComputedTorque(model, env.physics_dt)
        env.reset(seed=100)
        squares = []
        for _ in range(env.episode_steps):
            _, _, _, truncated, info = env.step(np.zeros(N))
            squares.append(np.mean(info["tracking_error"] ** 2))
        env.close()
        errors[name] = float(np.sqrt(np.mean(squares)))
    assert errors["identified"] <= 2 * errors["true"]
    assert errors["nominal"] > 5 * errors["identified"]


def test_identified_file_errors(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": "something/else"}))
    with pytest.raises(ValueError, match="is not an identified model.*robot_envs.identified/1"):
        RobotModel.from_identified(str(path))


def test_tools_identify_imports_no_baselines_or_solver_until_run():
    code = ("import sys, robot_envs.tools.identify; "
            "print(any(m.split('.')[0] in ('baselines', 'agents', 'cvxpy', 'torch') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def test_add_parser_mounts_identify_on_a_cli():
    """The front main's CLI mounts: `identify` with its options, dispatching to run."""
    import argparse

    from robot_envs.tools import identify

    parser = argparse.ArgumentParser(prog="robot-envs")
    identify.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["identify", "--robot", "panda", "--payload-mass", "2", "--out", "m.json"])
    assert args.func is identify.run and args.payload_mass == 2.0 and args.out == "m.json" and args.estimator == "consistent"


@pytest.mark.bars
def test_friction_columns_recover_viscous_and_coulomb_friction(panda, excitation):
    """A plant with F_v = 0.5 N·m·s/rad and F_c = 0.3 N·m on every joint, noise-free: with the friction columns (and the
    equations of joints slower than 0.05 rad/s left out: the plant's Coulomb friction is a motor that sticks near
    q̇ = 0) the estimates are within 3 % of the simulated values; without the columns the fit is visibly worse."""
    exc, config = excitation
    cfg = ExperimentConfig(duration=2 * exc.trajectory.period, viscous_friction=0.5, coulomb_friction=0.3)
    with IdentificationPlant("panda", cfg) as plant:
        rec = plant.run(exc.trajectory)
    base_f = ident.base_parameters(panda, friction=True, rng=np.random.default_rng(11))
    assert base_f.rank == 43 + 2 * N
    q, qd, qdd, tau = identification_samples(rec, ProcessingConfig())
    w, t = ident.stacked_regressor(panda, q, qd, qdd, friction=True), ident.stack_torques(tau).copy()
    slow = np.abs(qd).reshape(-1) < 0.05
    w[slow], t[slow] = 0.0, 0.0
    est = ident.ols(base_f.reduce(w), t, N)
    friction = est.values[-2 * N:]  # the friction columns are base parameters by themselves, last in π's order
    assert [base_f.names[i] for i in base_f.independent[-2 * N:]] == [f"panda_joint{j}.{p}" for p in ("Fv", "Fs") for j in range(1, 8)]
    assert np.allclose(friction[:N], 0.5, rtol=0.03) and np.allclose(friction[N:], 0.3, rtol=0.03), friction
    rigid = ident.ols(base_f.reduce(w)[:, :-2 * N], t, N)
    assert rigid.residual_std.min() > 10 * est.residual_std.max()
