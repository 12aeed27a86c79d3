"""The peg-in-hole plant: the peg (and its RCC) added to the URDF, Pinocchio against PyBullet on it, passive
spring-damper joints, the hole block's exact clearance, contact penetration and the flange wrench sensor."""

from __future__ import annotations

import numpy as np
import pytest

from robot_envs.core import urdf
from robot_envs.core.robots import robot_spec
from robot_envs.model import RobotModel
from robot_envs.model.kinematics import pose_error
from robot_envs.sim import PEG_WORLD, HoleBlock, Robot, World, WorldConfig

GRASP = ((0.003, -0.002, -0.015), (0.0, 0.0, 0.4))  # off-centre and yawed, so a frame mix-up shows


def peg_urdf(rcc: urdf.RCCSpec | None = None, peg: urdf.PegSpec = urdf.PegSpec(), grasp=GRASP) -> str:
    spec = robot_spec("panda")
    tree = urdf.parse(spec.urdf_path)
    urdf.add_peg(tree, spec.ee_frame, peg, rcc, grasp)
    return urdf.write_cached(tree, "panda-peg-test")


@pytest.fixture
def world():
    w = World()
    yield w
    w.close()


@pytest.fixture
def rigid(world):
    """(world, robot, model of what PyBullet simulates, ee frame = peg tip) for the Panda holding a rigid peg."""
    path = peg_urdf()
    robot = Robot(world, path)
    robot.enable_wrench_sensor(urdf.FT_JOINT)
    model = RobotModel.from_urdf(path, inertials=robot.inertials(), ee_frame=urdf.PEG_TIP, home=robot_spec("panda").home)
    return world, robot, model


# -- the peg in the URDF ---------------------------------------------------------------------------
def test_peg_tip_frame_and_inertia_agree_between_pinocchio_and_pybullet(rigid):
    """FK of the peg tip (Pinocchio, from the URDF file alone) equals PyBullet's link pose; the tip is the
    grasp frame moved by L along its z; PyBullet simulates the box inertia of the aluminium peg."""
    world, robot, model = rigid
    file_model = RobotModel.from_urdf(robot.urdf_path, ee_frame=urdf.PEG_TIP)
    peg = urdf.PegSpec()
    assert peg.total_mass == pytest.approx(2700 * 0.02 * 0.02 * 0.06)
    sim = robot.inertials()[urdf.PEG_LINK]
    assert sim.mass == pytest.approx(peg.total_mass, rel=1e-12)
    np.testing.assert_allclose(sim.com, (0, 0, 0.03), atol=1e-12)
    np.testing.assert_allclose(sim.inertia, np.diag([2.16e-5, 2.16e-5, 4.32e-6]), rtol=1e-9, atol=1e-15)
    rng = np.random.default_rng(5)
    lim = robot.limits
    for _ in range(5):
        q = rng.uniform(lim.lower + 0.1, lim.upper - 0.1)
        robot.set_state(q, np.zeros(7))
        p_pb, r_pb = robot.link_pose(urdf.PEG_TIP)
        p, r = file_model.forward_kinematics(q)
        np.testing.assert_allclose(p, p_pb, atol=1e-9)
        np.testing.assert_allclose(r, r_pb, atol=1e-9)
        p_ft, r_ft = robot.link_pose(urdf.FT_LINK)
        np.testing.assert_allclose(p, p_ft + 0.06 * r_ft[:, 2], atol=1e-9)
        np.testing.assert_allclose(r, r_ft, atol=1e-9)
        p_g, r_g = robot.link_pose("panda_grasptarget")
        np.testing.assert_allclose(p_ft, p_g + r_g @ GRASP[0], atol=1e-9)
        np.testing.assert_allclose(r_g.T @ r_ft[:, 0], (np.cos(0.4), np.sin(0.4), 0.0), atol=1e-9)
    # PyBullet diagonalises the inertias it reads (round-off ~1e-8 on the Panda links)
    np.testing.assert_allclose(model.parameters(), file_model.parameters(), atol=2e-8)


def test_rcc_tilts_about_the_compliance_centre_and_leaves_the_tip_where_the_rigid_peg_has_it(world):
    """With the RCC joints at 0 the tip is the rigid peg's; tilting them moves the peg about the compliance
    centre (the point `centre_from_tip` above the tip stays put); the lateral joints translate along the
    flange's x and y."""
    rcc = urdf.RCCSpec(centre_from_tip=0.012)
    robot = Robot(world, peg_urdf(rcc), passive_joints=rcc.passive_joints())
    rigid = RobotModel.from_urdf(peg_urdf(), ee_frame=urdf.PEG_TIP)
    assert robot.dof == 7 and robot.passive_names == list(urdf.RCC_JOINTS)
    q = rigid.home
    robot.set_state(q, np.zeros(7))
    p0, r0 = rigid.forward_kinematics(q)
    p, r = robot.link_pose(urdf.PEG_TIP)
    np.testing.assert_allclose(p, p0, atol=1e-9)
    np.testing.assert_allclose(r, r0, atol=1e-9)
    centre = p0 - 0.012 * r0[:, 2]
    robot.set_passive_state([0.0, 0.0, 0.015, -0.01], np.zeros(4))
    p, r = robot.link_pose(urdf.PEG_TIP)
    np.testing.assert_allclose(p - 0.012 * r[:, 2], centre, atol=1e-9)
    assert np.linalg.norm(p - p0) > 1e-4  # the tip itself swings
    robot.set_passive_state([0.001, -0.002, 0.0, 0.0], np.zeros(4))
    p, r = robot.link_pose(urdf.PEG_TIP)
    np.testing.assert_allclose(p, p0 + r0 @ [0.001, -0.002, 0.0], atol=1e-9)


def test_add_peg_bad_inputs():
    with pytest.raises(ValueError, match="valid: 'square'"):
        urdf.PegSpec(shape="round")
    tree = urdf.parse(robot_spec("panda").urdf_path)
    with pytest.raises(urdf.URDFError, match="no such link"):
        urdf.add_peg(tree, "panda_grasp")
    urdf.add_peg(tree, "panda_grasptarget")
    with pytest.raises(urdf.URDFError, match="twice"):
        urdf.add_peg(tree, "panda_grasptarget")


# -- passive joints --------------------------------------------------------------------------------
def test_passive_joints_feel_their_spring_damper_torque_and_the_arm_its_command(world):
    """One step from a deflected, moving RCC: the accelerations PyBullet integrated, put through the full
    (arm + RCC) Pinocchio model's inverse dynamics, give back the arm torque sent and τ_p = −k q − d q̇ on the
    passive joints (semi-implicit Euler: q̇_{k+1} = q̇_k + dt q̈)."""
    rcc = urdf.RCCSpec(centre_from_tip=0.01)
    path = peg_urdf(rcc)
    robot = Robot(world, path, passive_joints=rcc.passive_joints())
    full = RobotModel.from_urdf(path, inertials=robot.inertials(), ee_frame=urdf.PEG_TIP)
    assert full.nq == 11
    k = np.array([2000.0, 2000.0, 20.0, 20.0])
    d = np.array([10.0, 10.0, 0.02, 0.02])
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = full.home[:7] + rng.uniform(-0.3, 0.3, 7)
        qd = rng.uniform(-0.5, 0.5, 7)
        qp, qdp = rng.uniform(-1, 1, 4) * [2e-3, 2e-3, 0.015, 0.015], rng.uniform(-1, 1, 4) * [0.02, 0.02, 0.3, 0.3]
        robot.set_state(q, qd)
        robot.set_passive_state(qp, qdp)
        tau = rng.uniform(-5, 5, 7)
        robot.apply_torque(tau)
        robot.apply_torque(tau)  # a repeat replaces, it does not add (passive torques included)
        world.step()
        (q1, qd1), (qp1, qdp1) = robot.state(), robot.passive_state()
        qdd = (np.r_[qd1, qdp1] - np.r_[qd, qdp]) / world.dt
        tau_all = full.inverse_dynamics(np.r_[q, qp], np.r_[qd, qdp], qdd)
        np.testing.assert_allclose(tau_all[:7], tau, atol=1e-5)
        np.testing.assert_allclose(tau_all[7:], -k * qp - d * qdp, rtol=1e-5, atol=1e-7)


def test_rcc_deflects_by_weight_over_stiffness(world):
    """The arm held still with the hand horizontal (peg along world x): the peg's weight m g, acting along the
    flange's lateral axis, deflects the lateral joint by m g / k_x at rest, and its moment about the compliance
    centre (at the tip, c = L/2 above it) tilts the peg by m g c / k_θ; the default damping is stable."""
    rcc = urdf.RCCSpec()
    path = peg_urdf(rcc, grasp=((0, 0, 0), (0, 0, 0)))
    robot = Robot(world, path, passive_joints=rcc.passive_joints())
    full = RobotModel.from_urdf(path, inertials=robot.inertials(), ee_frame=urdf.PEG_TIP)
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0 - np.pi / 2, 0.785])
    robot.set_state(q0, np.zeros(7))
    b = np.diag(full.inertia_matrix(np.r_[q0, np.zeros(4)]))[:7]
    for _ in range(400):
        q, qd = robot.state()
        qp, _ = robot.passive_state()
        robot.apply_torque(full.gravity(np.r_[q, qp])[:7] + 400.0 * b * (q0 - q) - 40.0 * b * qd)
        world.step()
    qp, qdp = robot.passive_state()
    _, r = robot.link_pose(urdf.FT_LINK)
    weight = urdf.PegSpec().total_mass * 9.81
    lateral = r[:, :2].T @ [0.0, 0.0, -weight]  # the weight along the flange's x and y
    assert np.abs(lateral).max() > 0.5 * weight
    np.testing.assert_allclose(qp[:2], lateral / 2000.0, rtol=1e-3, atol=1e-8)
    # the weight at the centre of mass, 0.03 m above the tip along −z_flange: moment about the tilt axes
    moment = r[:, :2].T @ np.cross(-0.03 * r[:, 2], [0.0, 0.0, -weight])
    np.testing.assert_allclose(qp[2:], moment / 20.0, rtol=2e-2, atol=1e-8)
    assert np.abs(qdp).max() < 1e-4


# -- the flange F/T sensor, no contact -------------------------------------------------------------
def test_flange_wrench_is_the_pegs_newton_euler_load_at_rest_and_in_motion(rigid):
    """Across robot_envs_ft_joint PyBullet's reaction is RobotModel.subtree_load of the peg (the model built
    over the same URDF): at rest f = −m g, in motion the load at the accelerations that step integrated."""
    world, robot, model = rigid
    weight = urdf.PegSpec().total_mass * 9.81
    rng = np.random.default_rng(8)
    lim, zeros = robot.limits, np.zeros(7)
    inertial = 0.0
    for _ in range(4):
        q = rng.uniform(lim.lower + 0.2, lim.upper - 0.2)
        robot.set_state(q, zeros)
        robot.apply_torque(model.gravity(q))
        world.step()
        force, moment = robot.wrench(urdf.FT_JOINT)
        np.testing.assert_allclose(force, (0.0, 0.0, weight), atol=1e-4)
        np.testing.assert_allclose((force, moment), model.subtree_load(q, zeros, zeros, urdf.FT_JOINT), atol=1e-5)
        for _ in range(3):
            q_k, qd_k = robot.state()
            tau = model.gravity(q_k) + rng.uniform(-0.05, 0.05, 7) * lim.effort
            robot.apply_torque(tau)
            load = model.subtree_load(q_k, qd_k, model.forward_dynamics(q_k, qd_k, tau), urdf.FT_JOINT)
            world.step()
            force, moment = robot.wrench(urdf.FT_JOINT)
            np.testing.assert_allclose(force, load[0], atol=1e-3)
            np.testing.assert_allclose(moment, load[1], atol=1e-4)
            inertial = max(inertial, np.abs(load[0] - (0.0, 0.0, weight)).max())
    assert inertial > 0.05, f"the inertial part of the load is only {inertial:.3g} N: the motion does not test it"


# -- the hole block --------------------------------------------------------------------------------
def _aligned_hole(world, robot, model, clearance, depth_below_tip=0.0, offset=(0.0, 0.0)):
    """The arm near home with the peg pointing straight down (by IK), and a hole block whose walls are parallel
    to the peg's faces, its mouth `depth_below_tip` below the tip, centred `offset` (m, hole x/y) off it.
    Returns (hole, tip position, tip rotation)."""
    p, r = model.forward_kinematics(model.home)
    yaw = float(np.arctan2(r[1, 0], r[0, 0]))
    c, s = np.cos(yaw), np.sin(yaw)
    down = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # x along yaw, z down
    q, converged = model.inverse_kinematics(p, down, model.home)
    assert converged
    robot.set_state(q, np.zeros(7))
    centre = p - np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], depth_below_tip])
    return HoleBlock(world, centre, yaw, 0.02 + clearance, 0.04, 0.08), p, down


@pytest.mark.parametrize("clearance", [1e-4, 5e-4])
def test_hole_clearance_is_exact_box_geometry(rigid, clearance):
    """The peg's tip 20 mm down a hole of side 20 mm + c: centred, PyBullet's closest distance to the walls is
    c/2 (box–box, no margin in the gap); moved δ towards a wall (hole x, then hole y) it is c/2 − δ."""
    world, robot, model = rigid
    hole, p, r = _aligned_hole(world, robot, model, clearance, depth_below_tip=-0.02)
    assert hole.clearance(robot) == pytest.approx(clearance / 2, abs=1e-6)
    delta = 0.3 * clearance
    for axis in (0, 1):
        shift = np.zeros(3)
        shift[axis] = delta
        hole.move(hole.position + hole.rotation @ shift, hole.yaw)
        assert hole.clearance(robot) == pytest.approx(clearance / 2 - delta, abs=1e-6)
        hole.move(hole.position - hole.rotation @ shift, hole.yaw)
    assert not hole.in_contact(robot) and hole.penetration(robot) == 0.0


def test_hole_block_rejects_bad_sizes(world):
    for chamfer in (-1e-3, 0.05):
        with pytest.raises(ValueError, match="chamfer must be >= 0 m"):
            HoleBlock(world, (0.5, 0, 0.2), 0.0, 0.0201, 0.04, 0.08, chamfer=chamfer)
    with pytest.raises(ValueError, match="outer_size > hole_size"):
        HoleBlock(world, (0.5, 0, 0.2), 0.0, 0.09, 0.04, 0.08)


@pytest.mark.parametrize("clearance", [1e-4, 5e-4])
def test_chamfered_hole_is_exact(world, clearance):
    """The chamfered walls (convex hulls with zero margin): a centred 20 mm peg below the chamfer clears each wall
    by c/2; raised so its lower face is h inside the chamfer (h < chamfer), its lower edges clear the 45° slopes by
    (c/2 + chamfer − h)/√2 (the distance from the edge to the slope's plane); and off-centre by δ, c/2 − δ."""
    from robot_envs.sim.bullet import pb

    chamfer, mouth = 1e-3, np.array([0.5, 0.0, 0.2])
    hole = HoleBlock(world, mouth, 0.3, 0.02 + clearance, 0.04, 0.08, chamfer=chamfer)
    rot = hole.rotation

    def distance(centre_local, half_height=0.005):
        probe = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.01, 0.01, half_height],
                                                                physicsClientId=world.client),
                                   basePosition=(mouth + rot @ centre_local).tolist(),
                                   baseOrientation=[0, 0, np.sin(0.15), np.cos(0.15)], physicsClientId=world.client)
        # A sharp probe, to see the walls' own geometry: against a hull Bullet rounds a box's edges by its margin, and
        # only a multibody base's margin can be set (a URDF link's, the env's peg's, stays at PyBullet's 1 mm).
        pb.changeDynamics(probe, -1, collisionMargin=0.0, physicsClientId=world.client)
        points = [p for body in hole.bodies for p in pb.getClosestPoints(probe, body, 0.01, physicsClientId=world.client)]
        pb.removeBody(probe, physicsClientId=world.client)
        return min(p[8] for p in points)

    assert distance(np.array([0.0, 0.0, -0.02])) == pytest.approx(clearance / 2, abs=5e-6)
    assert distance(np.array([0.3 * clearance, 0.0, -0.02])) == pytest.approx(0.2 * clearance, abs=5e-6)
    for h in (0.2e-3, 0.6e-3):
        expected = (clearance / 2 + chamfer - h) / np.sqrt(2)
        assert distance(np.array([0.0, 0.0, -h + 0.005])) == pytest.approx(expected, abs=5e-6)


class _CartesianPD:
    """τ = g(q) + Jᵀ(K x̃ − D J q̇ + γ_ff) − d_N q̇ at the peg tip (the test's own law: a stiff, simple arm)."""

    def __init__(self, model):
        self.model = model

    def __call__(self, q, qd, p_d, r_d, wrench_ff):
        p, r, jac = self.model.ee_kinematics(q)
        e, v = pose_error(p_d, r_d, p, r), jac @ qd
        f = np.r_[3000.0 * e[:3] - 150.0 * v[:3], 60.0 * e[3:] - 3.0 * v[3:]] + wrench_ff
        return self.model.gravity(q) + jac.T @ f - 0.5 * qd


def _insertion(config, clearance=1e-4):
    """Press 50 N on the top face 25 mm beside the hole, slide into it pressing 10 N, push 25 mm down (the peg
    wedges), then push 20 N sideways and 30 N down with 1 N·m about the edge. Returns per phase the deepest
    penetration, and the sensor check (γ from the flange sensor, γ from the contacts, both about the tip)."""
    world = World(config)
    path = peg_urdf()
    robot = Robot(world, path)
    robot.enable_wrench_sensor(urdf.FT_JOINT)
    model = RobotModel.from_urdf(path, inertials=robot.inertials(), ee_frame=urdf.PEG_TIP, home=robot_spec("panda").home)
    hole, p0, r0 = _aligned_hole(world, robot, model, clearance, depth_below_tip=0.002, offset=(-0.025, 0.0))
    law, mouth = _CartesianPD(model), hole.position
    side = hole.rotation[:, 1]
    phases = {
        "touch": (300, lambda k: (p0 - [0, 0, 0.002 * min(1.0, k / 200)], np.zeros(6))),
        "press": (400, lambda k: (p0 - [0, 0, 0.002], np.r_[0, 0, -50.0 * min(1.0, k / 300), 0, 0, 0])),
        "slide": (700, lambda k: (mouth + (p0 - [0, 0, 0.002] - mouth) * max(0.0, 1 - k / 500), np.r_[0, 0, -10.0, 0, 0, 0])),
        "insert": (400, lambda k: (mouth - [0, 0, 0.025 * min(1.0, k / 300)], np.zeros(6))),
        "jam": (400, lambda k: (mouth - [0, 0, 0.025], np.r_[20 * side - [0, 0, 30.0], np.cross([0, 0, 1.0], side)])),
    }
    worst, sensed = {}, {}
    for name, (steps, target) in phases.items():
        worst[name] = 0.0
        for k in range(steps):
            q, qd = robot.state()
            p_d, ff = target(k)
            robot.apply_torque(law(q, qd, p_d, r0, ff))
            world.step()
            worst[name] = max(worst[name], hole.penetration(robot))
        q1, qd1 = robot.state()
        force, moment = robot.wrench(urdf.FT_JOINT)
        load_f, load_mu = model.subtree_load(q, qd, (qd1 - qd) / world.dt, urdf.FT_JOINT)
        origin, _ = robot.link_pose(urdf.FT_LINK)
        tip, _ = robot.link_pose(urdf.PEG_TIP)
        gamma_f = force - load_f
        gamma_mu = moment - load_mu - np.cross(tip - origin, gamma_f)  # about the tip
        sensed[name] = (np.r_[gamma_f, gamma_mu], np.r_[hole.contact_wrench(robot, tip)])
    world.close()
    return worst, sensed


@pytest.fixture(scope="module")
def insertion():
    return _insertion(PEG_WORLD)


@pytest.mark.bars
def test_peg_world_keeps_penetration_within_a_fifth_of_a_tenth_mm_clearance(insertion):
    """With PEG_WORLD the peg sinks into the block by at most (measured): 1.0e-6 m at touch, 1.1e-6 m pressing
    50 N, 1.8e-6 m sliding into the hole, 2.9e-6 m wedged, 1.5e-6 m jammed — all under 2e-5 m, 20 % of 0.1 mm.
    PyBullet's default slop leaves 1.0–1.2e-5 m in every phase."""
    worst, _ = insertion
    assert worst["touch"] < 3e-6 and worst["press"] < 3e-6 and worst["slide"] < 4e-6, worst
    assert worst["insert"] < 6e-6 and worst["jam"] < 4e-6, worst
    assert max(worst.values()) < 2e-5
    default, _ = _insertion(WorldConfig())
    assert default["press"] > 5e-6, default  # the settings are what keeps it small


def test_flange_sensor_minus_peg_load_is_the_contact_wrench(insertion):
    """In contact (pressing 50 N, wedged, jammed) the flange sensor minus the model's peg load (at the step's
    measured q̈) is γ, the wrench the peg exerts on the block from PyBullet's contact forces, about the tip
    (measured: pressing 4e-5 N, 2e-6 N·m; wedged/jammed under 75–105 N: 2.5e-3 N, 0.01–0.014 N·m); pressing on
    the top face pushes the block down (f_z ≈ −50 N)."""
    _, sensed = insertion
    press_sensor, press_contacts = sensed["press"]
    assert press_contacts[2] == pytest.approx(-50.0, abs=2.0)
    for name in ("press", "insert", "jam"):
        sensor, contacts = sensed[name]
        np.testing.assert_allclose(sensor[:3], contacts[:3], atol=0.01, err_msg=name)
        np.testing.assert_allclose(sensor[3:], contacts[3:], atol=2e-4 if name == "press" else 0.02, err_msg=name)
    assert np.abs(sensed["jam"][1][:2]).max() > 10.0  # the jam loads a wall
