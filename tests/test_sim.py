"""The simulated plant against the model: PyBullet's own dynamics, one integration step, kinematics,
inertials read back, payload, client isolation, torque clipping and bad URDFs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _urdfs import joint, write_urdf

from robot_envs.core import urdf
from robot_envs.core.assets.panda_inertial import PANDA_INERTIAL
from robot_envs.core.robots import ROBOT_NAMES, robot_spec
from robot_envs.envs.plant import PAYLOAD_LINK, make_plant
from robot_envs.model import RobotModel
from robot_envs.sim import Box, Robot, World
from robot_envs.sim.world import WorldConfig

N_SAMPLES = 5


@pytest.fixture
def world():
    w = World()
    yield w
    w.close()


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def sim(request):
    """(name, world, robot, model of what PyBullet simulates); one World per robot for the module."""
    name = request.param
    w = World()
    robot = Robot(w, robot_spec(name).urdf_path)
    model = RobotModel.from_urdf(name, inertials=robot.inertials())
    yield name, w, robot, model
    w.close()


def _rng(name: str, salt: int) -> np.random.Generator:
    return np.random.default_rng([salt, ROBOT_NAMES.index(name) if name in ROBOT_NAMES else 99])


def _sample_state(rng, robot: Robot):
    lim = robot.limits
    margin = 0.02 * (lim.upper - lim.lower)
    q = rng.uniform(lim.lower + margin, lim.upper - margin)
    qd = rng.uniform(-1.0, 1.0, robot.dof) * np.minimum(lim.velocity, 2.0)
    qdd = rng.uniform(-5.0, 5.0, robot.dof)
    return q, qd, qdd


# -- model vs PyBullet -----------------------------------------------------------------------------
def test_model_matches_pybullet_inverse_dynamics_and_mass_matrix(sim):
    name, _, robot, model = sim
    rng = _rng(name, 1)
    for _ in range(N_SAMPLES):
        q, qd, qdd = _sample_state(rng, robot)
        tau_pb = robot.inverse_dynamics(q, qd, qdd)
        tau = model.inverse_dynamics(q, qd, qdd)
        assert np.abs(tau - tau_pb).max() <= 1e-6, np.abs(tau - tau_pb).max()
        b_pb = robot.mass_matrix(q)
        assert np.abs(model.inertia_matrix(q) - b_pb).max() <= 1e-6, np.abs(model.inertia_matrix(q) - b_pb).max()
        # gravity alone (PyBullet ID at rest)
        zeros = np.zeros(robot.dof)
        assert np.abs(model.gravity(q) - robot.inverse_dynamics(q, zeros, zeros)).max() <= 1e-6


def test_one_step_is_semi_implicit_euler_of_forward_dynamics(sim):
    name, world, robot, model = sim
    rng = _rng(name, 2)
    worst = 0.0
    for _ in range(N_SAMPLES):
        q, qd, _ = _sample_state(rng, robot)
        tau = rng.uniform(-1.0, 1.0, robot.dof) * robot.limits.effort
        robot.set_state(q, qd)
        applied = robot.apply_torque(tau)
        np.testing.assert_array_equal(applied, tau)
        world.step()
        q_new, qd_new = robot.state()
        qd_expected = qd + world.dt * model.forward_dynamics(q, qd, tau)
        assert np.abs(q_new - (q + world.dt * qd_new)).max() <= 1e-12
        err = np.abs(qd_new - qd_expected).max()
        if err > worst:
            worst, detail = err, f"sim q̇_new {np.round(qd_new, 3)}, model {np.round(qd_expected, 3)}"
    assert worst <= 1e-6, f"{name}: worst |q̇_new − (q̇ + dt·FD(q, q̇, τ))| = {worst:.3g} rad/s; {detail}"


def test_forward_kinematics_matches_pybullet_end_effector_pose(sim):
    name, _, robot, model = sim
    spec = robot_spec(name)
    rng = _rng(name, 3)
    ep = er = 0.0
    for _ in range(N_SAMPLES):
        q, _, _ = _sample_state(rng, robot)
        robot.set_state(q, np.zeros(robot.dof))
        p_pb, r_pb = robot.link_pose(spec.ee_frame)
        p, r = model.forward_kinematics(q)
        ep, er = max(ep, np.abs(p - p_pb).max()), max(er, np.abs(r - r_pb).max())
    assert ep <= 1e-9 and er <= 1e-9, f"{name}: worst position error {ep:.3g} m, rotation-matrix error {er:.3g}"


def test_link_pose_of_the_base_link_is_its_urdf_frame(sim):
    """The base is fixed at the origin: its URDF link frame is the identity (not its centre of mass)."""
    name, _, robot, model = sim
    base = next(link for link, index in robot.link_index.items() if index == -1)
    p, r = robot.link_pose(base)
    pin.framesForwardKinematics(model.pin_model, model.data, np.zeros(model.nq))
    frame = model.data.oMf[model.pin_model.getFrameId(base)]
    assert np.abs(p - frame.translation).max() <= 1e-9, f"{name}: base '{base}' reported at {p}, URDF frame at {frame.translation}"
    assert np.abs(r - frame.rotation).max() <= 1e-9


# -- inertials PyBullet keeps -----------------------------------------------------------------------
def test_panda_model_from_urdf_equals_model_from_sim_inertials():
    w = World()
    try:
        robot = Robot(w, robot_spec("panda").urdf_path)
        from_sim = RobotModel.from_urdf("panda", inertials=robot.inertials())
    finally:
        w.close()
    from_urdf = RobotModel.from_urdf("panda")
    np.testing.assert_allclose(from_sim.parameters(), from_urdf.parameters(), rtol=0, atol=1e-8)
    rng = np.random.default_rng(4)
    for _ in range(N_SAMPLES):
        q = rng.uniform(from_urdf.lower, from_urdf.upper)
        qd, qdd = rng.uniform(-2, 2, 7), rng.uniform(-5, 5, 7)
        a, b = from_sim.inverse_dynamics(q, qd, qdd), from_urdf.inverse_dynamics(q, qd, qdd)
        assert np.abs(a - b).max() <= 1e-8, np.abs(a - b).max()
        assert np.abs(from_sim.inertia_matrix(q) - from_urdf.inertia_matrix(q)).max() <= 1e-8


def test_panda_inertials_in_pybullet_are_gaz_et_al(world):
    robot = Robot(world, robot_spec("panda").urdf_path)
    inertials = robot.inertials()
    arm = [f"panda_link{i}" for i in range(1, 8)]
    total = sum(inertials[link].mass for link in arm)
    table_total = sum(PANDA_INERTIAL[link][0] for link in arm)
    assert table_total == pytest.approx(16.062132, abs=1e-9)
    assert total == pytest.approx(table_total, abs=1e-9)
    for link in arm:
        mass, com, moments = PANDA_INERTIAL[link]
        expected = urdf.inertial_from_table(mass, com, moments)
        got = inertials[link]
        assert got.mass == pytest.approx(mass, abs=1e-12)
        np.testing.assert_allclose(got.com, com, rtol=0, atol=1e-12)
        # PyBullet stores principal moments + axes (its Jacobi diagonalisation leaves ~6e-9 kg·m²)
        np.testing.assert_allclose(np.array(got.inertia), np.array(expected.inertia), rtol=0, atol=1e-8)


# -- payload ----------------------------------------------------------------------------------------
def test_payload_plant_model_matches_pybullet_and_perturbed_model(world):
    plant = make_plant(world, "panda", payload_mass=2.0)
    assert PAYLOAD_LINK in plant.robot.link_index
    assert plant.robot.inertials()[PAYLOAD_LINK].mass == pytest.approx(2.0, abs=1e-12)
    loaded = plant.model.perturbed(payload_mass=2.0)
    rng = np.random.default_rng(5)
    for _ in range(N_SAMPLES):
        q, qd, qdd = _sample_state(rng, plant.robot)
        tau_plant = plant.plant_model.inverse_dynamics(q, qd, qdd)
        tau_pb = plant.robot.inverse_dynamics(q, qd, qdd)
        assert np.abs(tau_plant - tau_pb).max() <= 1e-6, np.abs(tau_plant - tau_pb).max()
        assert np.abs(plant.plant_model.inertia_matrix(q) - plant.robot.mass_matrix(q)).max() <= 1e-6
        tau_loaded = loaded.inverse_dynamics(q, qd, qdd)
        assert np.abs(tau_loaded - tau_plant).max() <= 1e-8, np.abs(tau_loaded - tau_plant).max()
        # the payload is not negligible: the nominal model is off by its weight
        assert np.abs(plant.model.inverse_dynamics(q, qd, qdd) - tau_plant).max() > 0.1
    np.testing.assert_allclose(loaded.parameters(), plant.plant_model.parameters(), rtol=0, atol=1e-8)


# -- worlds are independent -------------------------------------------------------------------------
def test_two_worlds_do_not_disturb_each_other():
    name, steps = "panda", 300
    rng = np.random.default_rng(6)
    spec = robot_spec(name)
    a, b = World(), World()
    try:
        robot_a = Robot(a, spec.urdf_path)
        q0, qd0, _ = _sample_state(rng, robot_a)
        taus_a = rng.uniform(-0.3, 0.3, (steps, 7)) * robot_a.limits.effort
        taus_b = rng.uniform(-1.0, 1.0, (steps, 7)) * robot_a.limits.effort

        robot_a.set_state(q0, qd0)
        alone = []
        for tau in taus_a:
            robot_a.apply_torque(tau)
            a.step()
            alone.append(np.concatenate(robot_a.state()))

        robot_b = Robot(b, spec.urdf_path)  # same body id in its own client
        assert robot_b.body == robot_a.body
        robot_a.set_state(q0, qd0)
        robot_b.set_state(-0.5 * q0, -qd0)
        together = []
        for tau_a, tau_b in zip(taus_a, taus_b):
            robot_b.apply_torque(tau_b)
            robot_a.apply_torque(tau_a)
            b.step()
            a.step()
            b.step()
            together.append(np.concatenate(robot_a.state()))
        np.testing.assert_array_equal(np.array(together), np.array(alone))
        # and A really moved, B really did something else
        assert np.abs(alone[-1][:7] - q0).max() > 1e-3
        assert np.abs(np.concatenate(robot_b.state()) - together[-1]).max() > 1e-3
    finally:
        a.close()
        b.close()


# -- torque clipping ------------------------------------------------------------------------------
@pytest.fixture(params=ROBOT_NAMES)
def fresh(request, world):
    """A robot in a World of its own for this test (torques sent but not stepped do not leak)."""
    return request.param, world, Robot(world, robot_spec(request.param).urdf_path)


def _alternating(n, value):
    return np.where(np.arange(n) % 2 == 0, value, -value) * 1.0


def test_apply_torque_returns_the_clipped_torque(fresh):
    _, world, robot = fresh
    effort = robot.limits.effort
    assert np.all(effort > 0)
    np.testing.assert_array_equal(robot.apply_torque(np.full(robot.dof, 1e9)), effort)
    np.testing.assert_array_equal(robot.apply_torque(np.full(robot.dof, -1e9)), -effort)
    huge = _alternating(robot.dof, 1e6)
    np.testing.assert_array_equal(robot.apply_torque(huge), np.sign(huge) * effort)
    inside = 0.5 * effort * _alternating(robot.dof, 1.0)
    np.testing.assert_array_equal(robot.apply_torque(inside), inside)


def _step_from(world, robot, q, qd, torques):
    robot.set_state(q, qd)
    for tau in torques:
        robot.apply_torque(tau)
    world.step()
    return np.concatenate(robot.state())


def test_plant_feels_the_clipped_torque(fresh):
    name, world, robot = fresh
    q, qd, _ = _sample_state(_rng(name, 7), robot)
    huge = _alternating(robot.dof, 1e6)
    clipped = np.sign(huge) * robot.limits.effort
    np.testing.assert_array_equal(_step_from(world, robot, q, qd, [huge]), _step_from(world, robot, q, qd, [clipped]))


def test_repeated_apply_torque_before_a_step_stays_within_effort_limits(fresh):
    """Calling apply_torque twice before one step (say, a controller re-sending its command) must not make
    the plant feel more than the effort limits, nor anything but the torque apply_torque last returned."""
    name, world, robot = fresh
    q, qd, _ = _sample_state(_rng(name, 8), robot)
    huge = _alternating(robot.dof, 1e6)
    clipped = np.sign(huge) * robot.limits.effort
    once = _step_from(world, robot, q, qd, [clipped])
    twice = _step_from(world, robot, q, qd, [huge, huge])
    err = np.abs(twice - once).max()
    assert err == 0, f"{name}: sending the clipped torque twice before a step changes the next state by {err:.3g}"
    last = _step_from(world, robot, q, qd, [-clipped, clipped])
    assert np.abs(last - once).max() == 0, f"{name}: the plant did not feel the last torque sent"


# -- bad URDFs at the sim layer --------------------------------------------------------------------
def test_robot_loads_a_valid_urdf_by_path(world, tmp_path):
    path = write_urdf(tmp_path / "arm.urdf", ["base", "l1", "l2"],
                       [joint("j1", "revolute", "base", "l1"), joint("j2", "revolute", "l1", "l2")])
    robot = Robot(world, path)
    assert robot.dof == 2
    model = RobotModel.from_urdf(path, inertials=robot.inertials())
    q, qd, qdd = np.array([0.3, -0.4]), np.array([0.5, 0.2]), np.array([1.0, -2.0])
    assert np.abs(model.inverse_dynamics(q, qd, qdd) - robot.inverse_dynamics(q, qd, qdd)).max() <= 1e-6


@pytest.mark.parametrize("case", ["floating", "no_movable", "branching"])
def test_robot_rejects_non_serial_urdfs(world, tmp_path, case):
    if case == "floating":
        path = write_urdf(tmp_path / "f.urdf", ["world", "base", "l1"],
                           [joint("float", "floating", "world", "base"), joint("j1", "revolute", "base", "l1")])
    elif case == "no_movable":
        path = write_urdf(tmp_path / "n.urdf", ["base", "l1"], [joint("weld", "fixed", "base", "l1")])
    else:
        path = write_urdf(tmp_path / "b.urdf", ["base", "a", "b"],
                           [joint("ja", "revolute", "base", "a"), joint("jb", "revolute", "base", "b")])
    with pytest.raises(urdf.URDFError):
        Robot(world, path)


# -- wrist force/torque sensing --------------------------------------------------------------------
def test_wrench_sensor_holds_up_the_hand_at_rest(world):
    """At rest under gravity compensation, the wrench across panda_hand_joint is the static load of the
    hand and fingers: f = −m g (up), moment about the hand frame origin = (c − o) × f."""
    robot = Robot(world, robot_spec("panda").urdf_path)
    inertials = robot.inertials()
    model = RobotModel.from_urdf("panda", inertials=inertials)
    robot.enable_wrench_sensor("panda_hand_joint")
    subtree = ["panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget"]
    for q in (model.home, np.zeros(robot.dof), np.array([0.3, 0.2, -0.4, -1.5, 0.6, 1.8, -0.7])):
        robot.set_state(q, np.zeros(robot.dof))
        robot.apply_torque(model.gravity(q))
        world.step()
        force, moment = robot.wrench("panda_hand_joint")
        mass, first_moment = 0.0, np.zeros(3)
        for link in subtree:
            p, rot = robot.link_pose(link)
            mass += inertials[link].mass
            first_moment += inertials[link].mass * (p + rot @ np.array(inertials[link].com))
        origin, _ = robot.link_pose("panda_hand")
        expected_f = np.array([0.0, 0.0, 9.81 * mass])
        np.testing.assert_allclose(force, expected_f, atol=1e-3)
        np.testing.assert_allclose(moment, np.cross(first_moment / mass - origin, expected_f), atol=1e-4)
    assert mass == pytest.approx(0.76)


def test_wrench_sensor_bad_names(world):
    robot = Robot(world, robot_spec("panda").urdf_path)
    with pytest.raises(ValueError, match="panda_hand_joint"):
        robot.enable_wrench_sensor("panda_hand_jont")
    with pytest.raises(ValueError, match="enable_wrench_sensor"):
        robot.wrench("panda_hand_joint")
    model, zeros = RobotModel.from_urdf("panda"), np.zeros(7)
    with pytest.raises(ValueError, match="fixed joints: .*panda_hand_joint"):
        model.subtree_load(zeros, zeros, zeros, "panda_joint7")


HAND_JOINT = "panda_hand_joint"
HAND_LINKS = ["panda_hand", "panda_leftfinger", "panda_rightfinger"]


@pytest.fixture
def panda(world):
    robot = Robot(world, robot_spec("panda").urdf_path)
    robot.enable_wrench_sensor(HAND_JOINT)
    return world, robot, RobotModel.from_urdf("panda", inertials=robot.inertials())


def test_wrench_sensor_in_motion_is_the_newton_euler_load_of_this_steps_solve(panda):
    """Accelerating the arm from rest (no contact), the wrench after a step is the hand's inertial and gravity
    load f = m(a_c − g), μ = I_c ω̇ + ω × I_c ω + (c − o) × f at the accelerations that step integrated; after a
    second step with another torque it is that step's, not the previous one's (measured: 5e-4 N, 1e-5 N·m)."""
    world, robot, model = panda
    rng = np.random.default_rng(11)
    lim, zeros = robot.limits, np.zeros(robot.dof)
    moved = 0.0
    for _ in range(N_SAMPLES):
        q = rng.uniform(lim.lower + 0.2, lim.upper - 0.2)
        robot.set_state(q, zeros)
        loads = []
        for _ in range(2):
            q_k, qd_k = robot.state()
            tau = model.gravity(q_k) + rng.uniform(-0.05, 0.05, robot.dof) * lim.effort
            robot.apply_torque(tau)
            loads.append(model.subtree_load(q_k, qd_k, model.forward_dynamics(q_k, qd_k, tau), HAND_JOINT))
            world.step()
            force, moment = robot.wrench(HAND_JOINT)
            np.testing.assert_allclose(force, loads[-1][0], rtol=0, atol=2e-3)
            np.testing.assert_allclose(moment, loads[-1][1], rtol=0, atol=2e-4)
        static_f, _ = model.subtree_load(q, zeros, zeros, HAND_JOINT)
        moved = max(moved, np.abs(loads[-1][0] - static_f).max())
        # the two steps' loads differ well beyond the tolerance: a one-step lag would fail
        assert np.abs(loads[1][0] - loads[0][0]).max() > 0.05
    assert moved > 0.5, f"the inertial part of the load is only {moved:.3g} N: the motion does not test it"


def test_wrench_sensor_in_contact_is_the_load_plus_the_notes_gamma(panda):
    """Pressing the hand down on a static box (joint PD towards a posture 5 mm below first contact, gravity
    compensated), wrench − subtree_load is γ: the wrench the hand exerts on the box, from PyBullet's contact
    normal and friction forces (measured: 0.015 N, 0.005 N·m); the box is pushed down, so f_z drops."""
    world, robot, model = panda
    q0, zeros = model.home.copy(), np.zeros(robot.dof)
    robot.set_state(q0, zeros)
    p_ee, _ = model.forward_kinematics(q0)
    box = Box(world, (p_ee[0], p_ee[1], 0.0), (0.1, 0.1, 0.1))
    box.move((p_ee[0], p_ee[1], box.clearance(robot) + 0.005))  # its top 5 mm above the fingertips
    b = np.diag(model.inertia_matrix(q0))
    kp, kd = 400.0 * b, 40.0 * b
    for _ in range(3000):
        q, qd = robot.state()
        robot.apply_torque(model.gravity(q) + kp * (q0 - q) - kd * qd)
        world.step()
    q, qd = robot.state()
    assert np.abs(qd).max() < 1e-3
    force, moment = robot.wrench(HAND_JOINT)
    origin, _ = robot.link_pose("panda_hand")
    gamma_f, gamma_mu = box.contact_wrench(robot, origin, HAND_LINKS)
    all_f, _ = box.contact_wrench(robot, origin)
    np.testing.assert_allclose(gamma_f, all_f, atol=1e-12)  # only the hand touches the box
    load_f, load_mu = model.subtree_load(q, qd, zeros, HAND_JOINT)
    assert gamma_f[2] < -3.0, f"the hand does not press on the box: γ_f = {gamma_f}"
    np.testing.assert_allclose(force - load_f, gamma_f, rtol=0, atol=0.03)
    np.testing.assert_allclose(moment - load_mu, gamma_mu, rtol=0, atol=0.01)


def test_set_contact_parameters_reaches_the_engine_and_names_the_valid_fields():
    from robot_envs.sim.bullet import pb

    world = World(WorldConfig())
    try:
        before = pb.getPhysicsEngineParameters(physicsClientId=world.client)["numSolverIterations"]
        world.set_contact_parameters(solver_iterations=before + 7)
        assert pb.getPhysicsEngineParameters(physicsClientId=world.client)["numSolverIterations"] == before + 7
        assert world.config.solver_iterations == before + 7
        with pytest.raises(ValueError, match="solver_iterations, contact_erp"):
            world.set_contact_parameters(iterations=3)
    finally:
        world.close()
