"""Periodic excitation data (issue 22; Swevers et al. 1997): period averaging, zero-phase band-limiting of τ and of the
regressor alike, the model-free noise estimate and the covariance of the estimate — against analytic signals, white
noise of known variance, and repeated experiments in the real PyBullet plant (the scatter of β̂ over noise seeds)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robot_envs.envs.identification_data import (ExperimentConfig, IdentificationPlant, ProcessingConfig, identification_samples,
                                                 periodic_regression)
from robot_envs.model import RobotModel
from robot_envs.model import identification as ident
from robot_envs.model import periodic
from robot_envs.model.excitation import ExcitationConfig, optimize_excitation

N = 7
PERIODIC = ProcessingConfig(derivatives="periodic", harmonics=10)


def test_band_limit_keeps_the_band_exactly_and_without_phase():
    """A period of 1000 samples with harmonics 1–4 and 40: band-limited to H = 10 the first four come back to 1e-12 at
    any sample times (no lag, no gain), the 40th is gone; the derivatives are the analytic ones."""
    t = np.arange(1000) / 1000
    low = 1.0 + np.sin(2 * np.pi * t) + 0.5 * np.cos(2 * np.pi * 4 * t + 0.3)
    x = low + 0.2 * np.sin(2 * np.pi * 40 * t)
    points = 21
    tp = np.arange(points) / points
    expected = 1.0 + np.sin(2 * np.pi * tp) + 0.5 * np.cos(2 * np.pi * 4 * tp + 0.3)
    assert np.allclose(periodic.band_limit(x, 10, points), expected, atol=1e-12)
    coefficients = np.fft.rfft(x) / len(x)
    rate = periodic.synthesize(coefficients, 10, tp, 1.0, derivative=1)
    assert np.allclose(rate, 2 * np.pi * np.cos(2 * np.pi * tp) - 4 * np.pi * np.sin(2 * np.pi * 4 * tp + 0.3), atol=1e-10)


def test_band_limited_white_noise_at_2h_plus_1_points_is_white_with_the_scatter_std():
    """P = 8 periods of N = 500 samples of white noise σ = 0.05: the period average band-limited to H = 10 and sampled at
    2H + 1 points has std σ√((2H+1)/(PN)) and uncorrelated samples; averaged_noise_std estimates that std from the
    periods' scatter (600 draws, 10 %)."""
    rng = np.random.default_rng(3)
    sigma, periods, samples, h = 0.05, 8, 500, 10
    draws, estimates = [], []
    for _ in range(600):
        x = sigma * rng.standard_normal(periods * samples)
        spectra = periodic.period_spectra(x, samples)
        draws.append(periodic.synthesize(spectra.mean(axis=0), h, np.arange(2 * h + 1) / (2 * h + 1) * samples, samples))
        estimates.append(periodic.averaged_noise_std(spectra, h))
    draws = np.array(draws)
    theory = sigma * np.sqrt((2 * h + 1) / (periods * samples))
    cov = np.cov(draws.T)
    assert np.allclose(np.sqrt(np.diag(cov)), theory, rtol=0.1)
    off = cov[~np.eye(len(cov), dtype=bool)] / theory**2
    assert np.abs(off).max() < 0.2  # ±0.2: 600 draws give a correlation's std ~0.04
    assert np.mean(estimates) == pytest.approx(theory, rel=0.05)
    with pytest.raises(ValueError, match="averaging needs at least 2 periods"):
        periodic.period_spectra(np.zeros(samples + 10), samples)
    with pytest.raises(ValueError, match="not a whole number"):
        periodic.samples_per_period(0.3333, 1e-3)


def test_wls_weights_by_the_given_noise_and_its_covariance_matches_its_scatter():
    """Two joints with noise std 1 and 0.01: WLS's β̂ scatter equals (ȲᵀΣ⁻¹Ȳ)⁻¹ and is far below OLS's (an estimator that
    ignored the weights would scatter as OLS does)."""
    rng = np.random.default_rng(5)
    w = rng.standard_normal((400, 3))
    beta = np.array([1.0, -2.0, 0.5])
    sigma = np.array([1.0, 0.01])
    draws = {"ols": [], "wls": []}
    for _ in range(300):
        tau = w @ beta + np.tile(sigma, 200) * rng.standard_normal(400)
        draws["ols"].append(ident.ols(w, tau, 2).values)
        est = ident.wls(w, tau, 2, sigma)
        draws["wls"].append(est.values)
    scatter = {k: np.std(v, axis=0) for k, v in draws.items()}
    assert np.allclose(scatter["wls"], est.std, rtol=0.15)
    assert np.all(scatter["ols"] > 5 * scatter["wls"])


@pytest.fixture(scope="module")
def setup():
    panda = RobotModel.from_urdf("panda")
    base = ident.base_parameters(panda, rng=np.random.default_rng(11))
    config = ExcitationConfig(max_iterations=8, acceleration_limit=(8.0, 4.0, 5.0, 6.0, 8.0, 10.0, 10.0), base_frequency=0.2)
    return panda, base, optimize_excitation(panda, config, base=base).trajectory


@pytest.fixture(scope="module")
def repeated(setup):
    """Twelve noise seeds of the same 2-period (10 s) experiment: encoder noise 1e-4 rad, torque noise 0.05 N·m."""
    _, _, trajectory = setup
    recordings = []
    for seed in range(12):
        cfg = ExperimentConfig(duration=2 * trajectory.period, encoder_noise_std=1e-4, torque_noise_std=0.05, seed=seed)
        with IdentificationPlant("panda", cfg) as plant:
            recordings.append(plant.run(trajectory))
            truth = plant.plant_model
    return recordings, truth


@pytest.mark.bars
def test_periodic_residuals_match_the_model_free_noise_and_a_lag_breaks_them(setup, repeated):
    """The residual std of the periodic fit equals the scatter between the periods (the model explains all but the
    noise: the ratio pooled over the joints within 20 %, each from ~20 degrees of freedom at 2 periods); τ lagging q by
    5 ms, as a causal filter of τ alone would make it, leaves residuals over twice the noise on the proximal joints."""
    panda, base, trajectory = setup
    rec = repeated[0][0]
    data = periodic_regression(rec, trajectory.period, panda, PERIODIC)
    est = ident.wls(base.reduce(data.w), data.tau, N, data.noise_std)
    pooled = np.sqrt(np.mean(est.residual_std**2) / np.mean(data.noise_std**2))
    assert 0.8 <= pooled <= 1.2, (est.residual_std, data.noise_std)
    lagged = dataclasses.replace(rec, tau=np.roll(rec.tau, 5, axis=0))
    bad = periodic_regression(lagged, trajectory.period, panda, PERIODIC)
    est_bad = ident.wls(base.reduce(bad.w), bad.tau, N, bad.noise_std)
    assert np.all(est_bad.residual_std[:4] > 2 * bad.noise_std[:4]), est_bad.residual_std / bad.noise_std


@pytest.mark.bars
def test_predicted_std_matches_the_scatter_over_noise_seeds(setup, repeated):
    """Over 12 noise seeds, the std of each base parameter's estimate against the std WLS predicts from one experiment:
    median ratio within [0.7, 1.4] for the periodic processing at 2H + 1 points per period (white rows: the textbook
    covariance holds). The same data sampled at 4(2H + 1) points has correlated rows, and the white formula is
    optimistic by about 2 (asserted above 1.6). The 10 Hz filtered processing's ratio is printed (`-s`), not asserted."""
    panda, base, trajectory = setup
    recordings, _ = repeated
    ratios = {}
    for name in ("periodic", "oversampled", "filtered"):
        values, stds = [], []
        for rec in recordings:
            if name == "filtered":
                q, qd, qdd, tau = identification_samples(rec, ProcessingConfig(derivatives="filtered"))
                est = ident.wls(base.reduce(ident.stacked_regressor(panda, q, qd, qdd)), ident.stack_torques(tau), N)
            else:
                points = 2 * PERIODIC.harmonics + 1
                data = periodic_regression(rec, trajectory.period, panda, PERIODIC, points=points * (1 if name == "periodic" else 4))
                est = ident.wls(base.reduce(data.w), data.tau, N, data.noise_std)
            values.append(est.values)
            stds.append(est.std)
        ratios[name] = float(np.median(np.std(values, axis=0, ddof=1) / np.mean(stds, axis=0)))
    print(f"empirical / predicted std of the base parameters over 12 noise seeds (median): {ratios}")
    assert 0.7 <= ratios["periodic"] <= 1.4, ratios
    assert ratios["oversampled"] > 1.6, ratios


@pytest.mark.bars
def test_periodic_regression_errors(setup, repeated):
    panda, _, trajectory = setup
    rec = repeated[0][0]
    with pytest.raises(ValueError, match=r"harmonics must satisfy 0 < harmonics \(60\) <= position_harmonics \(50\)"):
        periodic_regression(rec, trajectory.period, panda, dataclasses.replace(PERIODIC, harmonics=60))
    with pytest.raises(ValueError, match="averaging needs at least 2 periods"):
        periodic_regression(rec, 2 * trajectory.period, panda, PERIODIC)
    with pytest.raises(ValueError, match="periodic derivatives band-limit the regressor too"):
        identification_samples(rec, PERIODIC)


@pytest.mark.slow
def test_the_noisy_bar_at_the_documented_command(tmp_path):
    """docs/identification.md's noisy run on evaluation seed 100 (encoder noise 1e-4 rad, torque noise 0.05 N·m, an
    unknown 2 kg payload; 80 s of excitation, 160 s of validation on another trajectory): the validation RMS error
    ≤ 5 % of the measured torque's RMS on every joint, and the payload's mass within 5 %."""
    import json

    from robot_envs.tools import identify

    out = tmp_path / "noisy.json"
    assert identify.main(["--robot", "panda", "--payload-mass", "2", "--encoder-noise", "1e-4", "--torque-noise", "0.05",
                          "--seed", "100", "--no-plot", "--progress", "off", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    relative = np.array(data["validation"]["wls"]["relative_rms_error"])
    assert np.all(relative <= 0.05), relative
    assert data["payload"]["mass"] == pytest.approx(2.0, rel=0.05)
    assert data["excitation"]["optimizer"].endswith("Optimization terminated successfully")


@pytest.mark.bars
def test_the_default_excitation_design_converges():
    """The CLI's excitation on the Panda (5 harmonics of 0.2 Hz, seed 100): SLSQP ends on its tolerance, not its
    iteration limit, and cond(W_b) is over 20× below its random feasible start's."""
    from robot_envs.tools.identify import DEFAULT_ACCELERATION_7

    panda = RobotModel.from_urdf("panda")
    config = ExcitationConfig(harmonics=5, base_frequency=0.2, acceleration_limit=DEFAULT_ACCELERATION_7, seed=100)
    exc = optimize_excitation(panda, config)
    assert exc.success and exc.iterations < config.max_iterations, exc.message
    assert exc.condition_number < exc.random_condition_number / 20
