"""The drive train (robot_envs.sim.drive, issue 21) on real PyBullet links: the current loop against its closed form,
the energy balance, the elastic coupling's stability limit, the designed loops' measured crossovers, and the env's
drive= keyword (direct unchanged, a zero residual = the plain loop, the observation block, bad input)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from baselines.drive_control import DriveCascade, DriveFeedforward
from robot_envs.core.control import JointReference, JointState
from robot_envs.envs.drive_setup import make_drive
from robot_envs.envs.joint_tracking import JointTrackingEnv
from robot_envs.envs.plant import make_plant
from robot_envs.model import RobotModel
from robot_envs.sim import Robot, World, WorldConfig
from robot_envs.sim.drive import DriveTrain, _current_step_matrix, elastic_stability_number
from robot_envs.sim.drive_params import GEARS, MOTORS, JointDrive, drives_for

DT = 1e-3


def one_link_urdf(tmp_path, izz: float, effort: float = 500.0) -> str:
    """One revolute link about the vertical axis through its centre of mass (gravity does no work on it)."""
    text = ('<?xml version="1.0"?><robot name="one"><link name="base"><inertial><mass value="1"/><origin xyz="0 0 0"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
            f'<link name="arm"><inertial><mass value="1"/><origin xyz="0 0 0"/><inertia ixx="{izz}" iyy="{izz}" izz="{izz}" '
            'ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="j" type="revolute"><parent link="base"/>'
            f'<child link="arm"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-1000" upper="1000" effort="{effort}" '
            'velocity="1000"/></joint></robot>')
    path = tmp_path / "one.urdf"
    path.write_text(text)
    return str(path)


def one_link(tmp_path, izz, kind, drive: JointDrive, dt=DT, check=True):
    world = World(WorldConfig(dt=dt))
    path = one_link_urdf(tmp_path, izz)
    robot = Robot(world, path)
    model = RobotModel.from_urdf(path, inertials=robot.inertials(), ee_frame="arm")
    armature = np.array([drive.n**2 * drive.J_m])
    if kind == "rigid":
        from robot_envs.envs.drive_setup import armature_dynamics
        dyn = armature_dynamics(model, armature)
    else:
        dyn = None
    robot.drive = DriveTrain(kind, [drive], dt, armature_dynamics=dyn, link_inertia=[izz] if check else None)
    robot.set_state(np.zeros(1), np.zeros(1))
    return world, robot


# -- the current loop ------------------------------------------------------------------------------------
def test_current_loop_is_first_order_at_its_bandwidth():
    """Locked rotor, no saturation: the PI with its zero on R/L makes i(t) = i_ref (1 − e^{−ω_ci t}) (closed form)."""
    drive = JointDrive(MOTORS["medium"], GEARS["medium"], current_bandwidth=3000.0)
    train = DriveTrain("elastic", [drive], 1e-4)
    i_ref = 2.0
    t = np.arange(1, 31) * 1e-4
    got = []
    for _ in t:
        train.current_step(np.array([i_ref * drive.n * drive.K]), np.zeros(1))
        got.append(train.current[0])
    want = i_ref * (1 - np.exp(-3000.0 * t))
    assert np.max(np.abs(np.array(got) - want)) < 1e-9 * i_ref
    # a wrong integral gain (k_ii ×0.1: the zero off the electrical pole) breaks the first-order shape by far more
    m = drive.motor
    wrong = _current_step_matrix(m.inductance, m.resistance, train.k_pi[0], 0.1 * train.k_ii[0], 1e-4)
    x, worst = np.zeros(2), 0.0
    for w in want:
        x = wrong[:2] @ np.array([x[0], x[1], i_ref, 0.0])
        worst = max(worst, abs(x[0] - w))
    assert worst > 1e-3 * i_ref


def test_current_loop_rejects_a_constant_back_emf_and_saturates_at_the_torque_speed_line():
    drive = JointDrive(MOTORS["medium"], GEARS["medium"], current_bandwidth=3000.0)
    train = DriveTrain("elastic", [drive], 1e-3)
    m = drive.motor
    speed = 200.0  # rad/s at the motor: E = 15.3 V, inside V_max = 48 V
    for _ in range(100):
        train.current_step(np.array([5.0 * drive.n * drive.K]), np.array([speed]))
    assert train.current[0] == pytest.approx(5.0, rel=1e-9)  # the integral took the back-EMF
    # near the no-load speed the voltage saturates: i ≤ (V_max − K q̇_m)/R, far below the 11 A asked for
    fast = 0.98 * m.supply_voltage / m.torque_constant
    train.reset(np.zeros(1), np.zeros(1))
    for _ in range(100):
        train.current_step(np.array([11.0 * drive.n * drive.K]), np.array([fast]))
    line = (m.supply_voltage - m.torque_constant * fast) / m.resistance
    assert train.current[0] == pytest.approx(line, rel=1e-6)
    assert line < 11.0 / 2


def test_ideal_current_is_clipped_to_the_limit_and_the_torque_speed_line():
    drive = JointDrive(MOTORS["small"], GEARS["small"], current_bandwidth=None, current_limit=2.0)
    train = DriveTrain("elastic", [drive], 1e-3)
    assert train.current_step(np.array([1e3]), np.zeros(1))[0] == pytest.approx(2.0 * drive.K, rel=1e-12)
    m = drive.motor
    fast = 0.99 * m.supply_voltage / m.torque_constant
    assert train.current_step(np.array([1e3]), np.array([fast]))[0] == pytest.approx(
        drive.K * (m.supply_voltage - m.torque_constant * fast) / m.resistance, rel=1e-12)


# -- energy balance ----------------------------------------------------------------------------------------
class DroppedArmature(DriveTrain):
    """A broken rigid coupling: the rotors' inertia term −n²J_m q̈ dropped (PyBullet gets τ_d)."""

    def link_torque(self, tau_c, q, qd, disturbance=None, external=None):
        super().link_torque(tau_c, q, qd, disturbance, external)
        return self.ratio * self.tau_m - self.reflected_friction * qd


def energy_residual(kind, broken=False):
    """Air-gap work ∫ K ī q̇_m dt (trapezoid on the motor speed) minus the change of link kinetic + potential, rotor
    kinetic and spring energy (Pinocchio, from PyBullet's state) and the energy D_m and d_el dissipated; relative to
    the work. 2 s of the Panda under gravity compensation plus sines, motion well inside the joint limits."""
    world = World(WorldConfig(dt=DT))
    try:
        plant = make_plant(world, "panda")
        robot, m = plant.robot, plant.plant_model
        d = make_drive(kind, None, robot, m, DT)
        if broken:
            robot.drive = d = DroppedArmature(kind, d.drives, DT, armature_dynamics=d._armature_dynamics)
        robot.set_state(m.home, np.zeros(7))

        def motor(q, qd):
            return (d.ratio * q, d.ratio * qd) if kind == "rigid" else (d.q_m.copy(), d.qd_m.copy())

        def energy(q, qd):
            qm, qdm = motor(q, qd)
            spring = 0.5 * np.sum(d.k_el * (qm - d.ratio * q) ** 2) if kind == "elastic" else 0.0
            return (0.5 * qd @ m.inertia_matrix(q) @ qd + pin.computePotentialEnergy(m.pin_model, m.data, q)
                    + 0.5 * np.sum(d.J_m * qdm**2) + spring)

        amplitude = np.array([4, 4, 3, 3, 0.6, 0.6, 0.6])
        freq = np.array([0.7, 0.9, 1.1, 1.3, 1.7, 1.9, 2.3])
        e0, work, lost = energy(*robot.state()), 0.0, 0.0
        for k in range(2000):
            q, qd = robot.state()
            before = motor(q, qd)
            robot.apply_torque(m.gravity(q) + amplitude * np.sin(2 * np.pi * freq * k * DT))
            world.step()
            q1, qd1 = robot.state()
            after = motor(q1, qd1)
            speed = 0.5 * (before[1] + after[1])
            work += np.sum(d.tau_m * speed) * DT
            lost += np.sum(d.D_m * speed**2) * DT
            if kind == "elastic":
                twist = 0.5 * ((before[1] - d.ratio * qd) + (after[1] - d.ratio * qd1))
                lost += np.sum(d.d_el * twist**2) * DT
        q, qd = robot.state()
        lim = robot.limits
        assert np.all(q > lim.lower + 0.05) and np.all(q < lim.upper - 0.05)  # no joint-limit constraint did work
        return (work - (energy(q, qd) - e0) - lost) / abs(work)
    finally:
        world.close()


@pytest.mark.parametrize("kind", ["rigid", "elastic"])
def test_energy_balance(kind):
    """Measured residual 2.0e-4 (rigid) and 2.3e-4 (elastic) of the work, PyBullet's integration error; bound 1e-3."""
    assert abs(energy_residual(kind)) < 1e-3


def test_energy_balance_fails_a_dropped_armature():
    assert abs(energy_residual("rigid", broken=True)) > 1e-2


# -- the elastic coupling's stability limit -------------------------------------------------------------
@pytest.mark.parametrize("number,stable", [(3.6, True), (4.4, False)])
def test_elastic_stability_limit(tmp_path, number, stable):
    """(k_el c) dt² + 2 d_el c dt < 4 with PyBullet's link: a twist of 1e-3 rad decays below 4, grows above."""
    J_l, base = 0.05, JointDrive(MOTORS["small"], GEARS["small"], current_bandwidth=None)
    unit = float(elastic_stability_number(DT, base.k_el, base.d_el, base.J_m, J_l, base.n))
    gear = dataclasses.replace(base.gear, stiffness=base.gear.stiffness * number / unit, damping=base.gear.damping * number / unit)
    world, robot = one_link(tmp_path, J_l, "elastic", dataclasses.replace(base, gear=gear), check=False)
    try:
        robot.drive.q_m = robot.drive.q_m + 1e-3
        for _ in range(2000):
            robot.apply_torque(np.zeros(1))
            world.step()
        q, _ = robot.state()
        twist = abs(robot.drive.q_m[0] - base.n * q[0])
        assert (twist < 1e-3) if stable else (twist > 1.0 or not np.isfinite(twist))
    finally:
        world.close()


def test_elastic_construction_refuses_an_unstable_step(tmp_path):
    with pytest.raises(ValueError, match="use a smaller physics_dt or a softer 'stiffness'"):
        JointTrackingEnv(drive="elastic", physics_dt=4e-3, control_dt=0.02)


# -- the designed loops' crossovers on a rigid drive ------------------------------------------------------
def _fit(signal, t, w):
    """Complex amplitude of the e^{jωt} component of signal (least squares on sin, cos, offset)."""
    a = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    s, c, _ = np.linalg.lstsq(a, signal, rcond=None)[0]
    return c - 1j * s  # signal ≈ Re(X e^{jωt}) with X = c − j s


def closed_loop_response(tmp_path, loop: str, w: float, design_w: tuple[float, float]):
    """F(jω) of the speed loop (ω̄_m → ω_m) or the position loop (q̄_m → q_m) of DriveCascade's law, motor side,
    on a 1-DoF PyBullet link (J_l = 0.5 kg·m²) behind a medium rigid drive with its current loop."""
    drive = JointDrive(MOTORS["medium"], GEARS["medium"])
    world, robot = one_link(tmp_path, 0.5, "rigid", drive)
    try:
        n = drive.n
        model = RobotModel.from_urdf(robot.urdf_path, inertials=robot.inertials(), ee_frame="arm")
        ctrl = DriveCascade(model, DT, drive=robot.drive, omega_cv=design_w[0], omega_cp=design_w[1])
        periods = 8 + int(w / 10)
        steps = int(np.ceil(periods * 2 * np.pi / w / DT))
        t = np.arange(steps) * DT
        out = np.zeros(steps)
        amp = 0.01  # rad/s (speed loop) or rad (position loop), joint side
        for k in range(steps):
            q, qd = robot.state()
            if loop == "speed":  # v̄ fed forward, K_P = 0: the PI speed loop alone
                ref = JointReference(np.zeros(1), np.array([amp * np.sin(w * t[k])]), np.zeros(1))
                ctrl.kp = np.zeros(1)
                out[k] = qd[0]
            else:  # the position loop (q̄̇ = 0 here: no speed feed-forward)
                ref = JointReference(np.array([amp * np.sin(w * t[k])]), np.zeros(1), np.zeros(1))
                out[k] = q[0]
            tau = ctrl(JointState(q, qd, t[k]), ref)
            robot.apply_torque(tau)
            world.step()
        keep = t >= t[-1] - 4 * 2 * np.pi / w  # the last 4 periods
        return _fit(out[keep], t[keep], w) / _fit(amp * np.sin(w * t[keep]), t[keep], w)
    finally:
        world.close()


def crossover(tmp_path, loop, design_w, centre):
    """The measured |L(jω)| = 1 frequency, L = F/(1 − F), log-interpolated between sine tests around `centre`."""
    ws = centre * np.array([0.6, 0.8, 1.0, 1.25, 1.6])
    mags = []
    for w in ws:
        F = closed_loop_response(tmp_path, loop, w, design_w)
        mags.append(abs(F / (1 - F)))
    mags = np.array(mags)
    k = int(np.flatnonzero(mags < 1.0)[0])
    assert 0 < k  # bracketed
    return float(np.exp(np.interp(0.0, [np.log(mags[k]), np.log(mags[k - 1])], [np.log(ws[k]), np.log(ws[k - 1])])))


def test_rigid_speed_loop_crosses_over_at_the_designed_omega_cv(tmp_path):
    """Designed ω_cv = 200 rad/s; measured within 15 % (measured 1.0× — see docs/drive_train.md for the number)."""
    w = crossover(tmp_path, "speed", (200.0, 20.0), 200.0)
    assert w == pytest.approx(200.0, rel=0.15)


@pytest.mark.bars
def test_rigid_position_loop_crosses_over_at_the_designed_omega_cp(tmp_path):
    w = crossover(tmp_path, "position", (200.0, 20.0), 20.0)
    assert w == pytest.approx(20.0, rel=0.15)


# -- the env -------------------------------------------------------------------------------------------------
def rollout(env, steps, seed=5):
    env.reset(seed=seed)
    for _ in range(steps):
        env.step(np.zeros(env.action_space.shape))


@pytest.mark.parametrize("drive", ["direct", "rigid"])
def test_zero_residual_is_the_plain_loop(drive):
    """drive="direct" is today's env bit for bit (a plain loop of Robot + controller); "rigid" is the plain loop with
    the DriveTrain on the Robot and the drive-designed cascade (exact equality: the same operations in the same order)."""
    steps = 50
    env = JointTrackingEnv(controller="pi_cascade", drive=drive)
    rollout(env, steps)
    q_env, qd_env = env.robot.state()
    world = World()
    try:
        plant = make_plant(world, "panda")
        train = make_drive(drive, None, plant.robot, plant.plant_model, DT)
        if drive == "direct":
            from baselines.joint import PICascade
            ctrl = PICascade(plant.model, DT)
        else:
            ctrl = DriveCascade(plant.model, DT, drive=train)
        n_phys = steps * env.frame_skip
        ref_q, ref_qd, ref_qdd = env.trajectory.sample(np.arange(n_phys + 1) * DT)
        plant.robot.set_state(ref_q[0], ref_qd[0])
        ctrl.reset()
        for k in range(n_phys):
            q, qd = plant.robot.state()
            plant.robot.apply_torque(ctrl(JointState(q, qd, k * DT), JointReference(ref_q[k], ref_qd[k], ref_qdd[k])))
            world.step()
        q_alone, qd_alone = plant.robot.state()
    finally:
        world.close()
        env.close()
    assert np.abs(q_env - ref_q[-1]).max() < 0.1
    assert np.array_equal(q_env, q_alone) and np.array_equal(qd_env, qd_alone)


@pytest.mark.parametrize("drive", ["rigid", "elastic"])
def test_observation_has_the_motor_block(drive):
    env = JointTrackingEnv(controller="pi_cascade", drive=drive)
    try:
        obs, _ = env.reset(seed=3)
        assert obs.shape == (63,) and env.observation_space.shape == (63,)
        obs, *_ = env.step(np.zeros(7))
        q, qd = env.robot.state()
        d = env.drive_train
        q_m, qd_m, i = obs[42:49], obs[49:56], obs[56:63]
        if drive == "rigid":
            assert np.allclose(q_m, d.ratio * q, rtol=1e-6)  # float32 observation
        else:
            assert np.allclose(q_m, d.q_m, rtol=1e-6) and not np.allclose(d.q_m, d.ratio * q, rtol=1e-9, atol=0)
            assert np.allclose(obs[:7], d.q_m / d.ratio, rtol=1e-6)  # blocks 0-1: the motor encoders
        assert np.allclose(i, d.current, rtol=1e-6) and np.any(np.abs(i) > 0.01)
    finally:
        env.close()


@pytest.mark.parametrize("kwargs,match", [
    (dict(drive="geared"), "unknown drive 'geared'; choose one of: 'direct', 'rigid', 'elastic'"),
    (dict(drive="rigid", drive_params={"gear_ratio": 50}), r"unknown drive_params key\(s\) \['gear_ratio'\]; valid: .*ratio"),
    (dict(drive="rigid", drive_params=[{}] * 3), "a sequence of 7 entries"),
    (dict(drive="rigid", drive_params={"size": "huge"}), "unknown drive size 'huge'; choose one of: small, medium, large"),
    (dict(drive="rigid", drive_params={"ratio": 0.5}), "ratio must be >= 1"),
    (dict(drive="direct", drive_params={"ratio": 50}), "drive_params given with drive='direct'"),
])
def test_bad_drive_arguments_name_the_choices(kwargs, match):
    with pytest.raises(ValueError, match=match):
        JointTrackingEnv(**kwargs)


def test_default_sizes_and_current_ceiling():
    drives = drives_for([87, 87, 87, 87, 12, 12, 12])
    assert [d.gear.name for d in drives] == ["CSG-20 class"] * 4 + ["CSG-14 class"] * 3
    # the current limit caps the joint torque at the effort limit
    assert drives[0].n * drives[0].K * drives[0].i_max == pytest.approx(87.0, rel=1e-12)
    assert drives_for([12], {"ratio": 160.0})[0].n == 160.0


# -- the hot path: one matrix product per step ------------------------------------------------------------
@pytest.mark.parametrize("kind", ["rigid", "elastic"])
@pytest.mark.parametrize("bandwidth", [3000.0, None])
def test_step_matrix_is_the_law_written_out(kind, bandwidth):
    """y = G x (G probed once) equals the law step by step (`_explicit`) on random unsaturated states, to 1e-12 of the
    outputs' scale; a saturating command makes link_torque take the saturated law, which G alone would not give."""
    drives = [JointDrive(MOTORS[s], GEARS[s], current_bandwidth=bandwidth) for s in ("small", "medium", "large")]
    dyn = (lambda q, qd, tau: tau / 2.0) if kind == "rigid" else None  # any q̈ map: the test is the motor side
    train = DriveTrain(kind, drives, DT, armature_dynamics=dyn)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.standard_normal(train._nx) * 0.1
        fused, written = train._G @ x, train._explicit(x, saturate=False)
        assert np.max(np.abs(written[train._v])) < 1.0  # unsaturated: the two must agree
        assert np.max(np.abs(fused - written)) < 1e-12 * max(1.0, np.max(np.abs(written)))
    # a command near the torque ceiling at a motor speed close to the no-load speed: the voltage saturates
    q, qd = np.zeros(3), 0.9 * train.V_max / train.K / train.ratio
    train.reset(q, qd)
    x = train._x.copy()
    x[train._xs["tau_c"]], x[train._xs["qd"]] = train._tau_max, qd
    if kind == "elastic":
        x[train._xs["q"]] = q
    linear, saturated = train._G @ x, train._explicit(x)
    assert np.max(linear[train._v]) > 1.0
    train.link_torque(train._tau_max, q, qd)
    assert np.allclose(train.mean_current, saturated[train._ys["i_mean"]], rtol=1e-12, atol=0)
    assert not np.allclose(train.mean_current, linear[train._ys["i_mean"]], rtol=1e-3)


# -- the feed-forward on a drive ---------------------------------------------------------------------------
def _panda_drive(kind):
    world = World(WorldConfig(dt=DT))
    plant = make_plant(world, "panda")
    return world, plant, make_drive(kind, None, plant.robot, plant.plant_model, DT)


def test_rigid_model_feedforward_is_the_inverse_dynamics_of_the_arm_with_its_rotors():
    """On the reference (q = q̄, the sensed speed q̄̇ − (dt/2)q̄̈, a fresh integral) the law's torque is
    (B(q̄) + n²J_m)q̄̈ + n(q̄, q̄̇) + n²D_m q̄̇ (Pinocchio's crba and nle: an independent oracle) to 1e-9 of it; the
    notes' d̂ alone misses the rotors' and the average inertia's n²J_m q̄̈ + B̄q̄̈ by far more."""
    world, plant, train = _panda_drive("rigid")
    try:
        m = plant.model
        rng = np.random.default_rng(1)
        q, qd, qdd = m.home + 0.2 * rng.standard_normal(7), rng.standard_normal(7), 3 * rng.standard_normal(7)
        B = pin.crba(m.pin_model, m.data, q)
        B = np.triu(B) + np.triu(B, 1).T
        want = (B + np.diag(train.armature)) @ qdd + pin.nonLinearEffects(m.pin_model, m.data, q, qd) + train.reflected_friction * qd
        ref, sensed = JointReference(q, qd, qdd), JointState(q, qd - 0.5 * DT * qdd, 0.0)
        model = DriveFeedforward(m, DT, drive=train)
        got = model(sensed, ref)
        assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))
        d_hat = DriveFeedforward(m, DT, drive=train, compensation="d_hat")(sensed, ref)
        assert np.max(np.abs(d_hat - want)) > 0.1 * np.max(np.abs(want))
    finally:
        world.close()


def test_elastic_model_feedforward_twists_the_motor_reference_by_tau_over_k():
    """A constant reference (q̄̇ = q̄̈ = 0): once the rates have settled (four calls), at the motor angle
    θ = q̄ + g(q̄)/K (K = n²k_el, joint side) the law's torque is g(q̄) alone, to 1e-9 of it; at θ = q̄ the feedback
    adds K_V K_P g/K more."""
    world, plant, train = _panda_drive("elastic")
    try:
        m = plant.model
        q, zero = m.home + 0.1, np.zeros(7)
        g = m.gravity(q)
        K = train.ratio**2 * train.k_el
        ctrl = DriveFeedforward(m, DT, drive=train)
        ref, twisted = JointReference(q, zero, zero), JointState(q + g / K, zero, 0.0)
        for _ in range(4):
            got = ctrl(twisted, ref)
        assert np.max(np.abs(got - g)) < 1e-9 * np.max(np.abs(g))
        ctrl.reset()
        for _ in range(4):
            untwisted = ctrl(JointState(q, zero, 0.0), ref)
        assert np.max(np.abs(untwisted - g)) > 0.5 * np.max(np.abs(ctrl.kv * ctrl.kp * g / K))
    finally:
        world.close()


@pytest.mark.parametrize("drive", ["rigid", "elastic"])
@pytest.mark.bars
def test_feedforward_beats_the_cascade_threefold(drive):
    """The bar on evaluation seed 100, 4 s of the default trajectory: feedforward ≥ 3× better in RMS than pi_cascade
    (measured on the 10 s episodes of seeds 100–102: 62–85× rigid, 20–27× elastic; docs/drive_train.md); the notes'
    d̂ alone stays below 3× on the elastic drive."""
    def rms(**kwargs):
        env = JointTrackingEnv(drive=drive, episode_seconds=4.0, **kwargs)
        try:
            env.reset(seed=100)
            errors = []
            while True:
                _, _, _, truncated, info = env.step(np.zeros(7))
                errors.append(info["tracking_error"])
                if truncated:
                    break
            assert not info["unstable"]
            return float(np.sqrt(np.mean(np.square(errors))))
        finally:
            env.close()
    cascade = rms(controller="pi_cascade")
    assert cascade / rms(controller="feedforward") >= 3.0
    if drive == "elastic":
        assert cascade / rms(controller="feedforward", controller_kwargs={"compensation": "d_hat"}) < 3.0


@pytest.mark.parametrize("drive", ["rigid", "elastic"])
def test_cartesian_tracking_takes_a_drive(drive):
    """CartesianTracking(drive=...): the same plant layer — the robot's apply_torque goes through the env's drive train
    (the link torque differs from the command by the rotors' share), the motor block ends the observation (5n + 38)."""
    from robot_envs.envs.cartesian_tracking import CartesianTrackingEnv

    env = CartesianTrackingEnv(controller="osc_pd_gravity", drive=drive, cycles=1, frequency=1.0)
    try:
        obs, _ = env.reset(seed=3)
        assert obs.shape == (73,) and env.observation_space.shape == (73,)
        assert env.robot.drive is env.drive_train
        obs, _, _, _, info = env.step(np.zeros(7))
        assert not info["unstable"]
        d = env.drive_train
        q, _ = env.robot.state()
        q_m = d.ratio * q if drive == "rigid" else d.q_m
        assert np.allclose(obs[52:59], q_m, rtol=1e-6) and np.allclose(obs[66:73], d.current, rtol=1e-6)
        link = d.ratio * d.tau_lm
        assert np.max(np.abs(link - info["torque"])) > 1e-3 * np.max(np.abs(info["torque"]))
    finally:
        env.close()


def test_feedforward_compensation_names_the_choices():
    with pytest.raises(ValueError, match="unknown compensation 'full'; choose one of: model, d_hat"):
        JointTrackingEnv(controller="feedforward", drive="rigid", controller_kwargs={"compensation": "full"})


# -- the feed-forward precomputed once per episode ----------------------------------------------------------
def _sine_reference(q0, steps, dt=DT):
    """q̄ = q₀ + A sin(ωt) per joint with its exact derivatives, sampled at t_k = k dt (arrays (steps, 7))."""
    t = np.arange(steps)[:, None] * dt
    a, w = np.array([0.3, 0.2, 0.3, 0.2, 0.4, 0.4, 0.5]), 2 * np.pi * np.array([0.5, 0.7, 0.6, 0.9, 1.1, 1.3, 1.5])
    return JointReference(q0 + a * np.sin(w * t), a * w * np.cos(w * t), -a * w**2 * np.sin(w * t))


class CountingRNEA:
    def __init__(self, rnea):
        self.rnea, self.calls = rnea, 0

    def __call__(self, *args):
        self.calls += 1
        return self.rnea(*args)


@pytest.mark.parametrize("kind", ["rigid", "elastic"])
@pytest.mark.parametrize("compensation", ["model", "d_hat"])
def test_precomputed_feedforward_is_the_per_call_law(kind, compensation):
    """precompute=True: plan_episode runs the RNEA once per sample, the calls run none, and the torque equals the
    per-call law's to 1e-12 of it at every call (states off the reference, the integral and the elastic rates live)."""
    world, plant, train = _panda_drive(kind)
    try:
        m, steps = plant.model, 300
        ref = _sine_reference(m.home, steps)
        per_call = DriveFeedforward(m, DT, drive=train, compensation=compensation)
        planned = DriveFeedforward(m, DT, drive=train, compensation=compensation, precompute=True)
        per_call._rnea, planned._rnea = CountingRNEA(per_call._rnea), CountingRNEA(planned._rnea)
        planned.plan_episode(ref)
        assert planned._rnea.calls == steps
        rng = np.random.default_rng(2)
        worst = 0.0
        for k in range(steps):
            sample = JointReference(ref.q[k], ref.qd[k], ref.qdd[k])
            state = JointState(ref.q[k] + 1e-3 * rng.standard_normal(7), ref.qd[k] + 1e-2 * rng.standard_normal(7), k * DT)
            want, got = per_call(state, sample), planned(state, sample)
            worst = max(worst, float(np.max(np.abs(got - want)) / np.max(np.abs(want))))
        assert worst <= 1e-12
        assert per_call._rnea.calls == steps and planned._rnea.calls == steps  # none in the planned controller's calls
    finally:
        world.close()


@pytest.mark.parametrize("kind", ["rigid", "elastic"])
def test_joint_tracking_hands_the_trajectory_to_a_precomputing_feedforward(kind):
    """In the env: the plan covers the episode, no RNEA runs in the steps, and the rollout is the per-call one's."""
    def rollout(precompute):
        env = JointTrackingEnv(controller="feedforward", drive=kind, episode_seconds=1.0, controller_kwargs={"precompute": precompute})
        try:
            env.reset(seed=4)
            env.controller._rnea = counter = CountingRNEA(env.controller._rnea)
            for _ in range(10):
                env.step(np.zeros(7))
            q, qd = env.robot.state()
            planned = env.controller._plan
            return q, qd, counter.calls, planned, len(env._ref_q)
        finally:
            env.close()

    q, qd, calls, plan, samples = rollout(False)
    q_pre, qd_pre, calls_pre, plan_pre, _ = rollout(True)
    assert plan is None and calls == 10 * 20
    assert calls_pre == 0 and len(plan_pre[2]) == samples
    assert np.allclose(q_pre, q, rtol=0, atol=1e-12) and np.allclose(qd_pre, qd, rtol=0, atol=1e-9)


def test_precompute_without_a_plan_says_what_to_do():
    world, plant, train = _panda_drive("rigid")
    try:
        ctrl = DriveFeedforward(plant.model, DT, drive=train, precompute=True)
        zero = np.zeros(7)
        with pytest.raises(ValueError, match=r"plan_episode\(reference\) after reset\(\).*or precompute=False"):
            ctrl(JointState(plant.model.home, zero, 0.0), JointReference(plant.model.home, zero, zero))
    finally:
        world.close()
