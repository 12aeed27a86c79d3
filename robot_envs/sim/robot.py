"""A torque-controlled fixed-base arm in a World.

At load: inertias from the URDF (URDF_USE_INERTIA_FROM_FILE), the default velocity motors disabled, link
linear/angular damping and joint damping set to zero, and PyBullet's default 100 rad/s joint-speed cap
lifted, so that what PyBullet integrates is exactly B(q)q̈ + C(q,q̇)q̇ + g(q) = τ. PyBullet does not clip
TORQUE_CONTROL and adds up every torque sent before a step: `apply_torque` clips to the effort limits,
returns what it applied, and a second call before the next step replaces the first.

Passive joints (e.g. a compliance device's) are not the arm's: state, dof, limits and apply_torque cover the
arm joints only, and each passive joint gets its spring-damper torque τ = −k q − d q̇ (from the state the step
starts from, explicit) with every apply_torque, in the same PyBullet call — so apply_torque must be called
every step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from robot_envs.core import urdf
from robot_envs.sim.bullet import pb
from robot_envs.sim.world import World

#: PyBullet caps joint speeds at 100 rad/s by default, which a light wrist under a 300 N·m limit reaches
#: in one millisecond; the cap is lifted far above any limit (divergence is the env's to detect).
MAX_JOINT_SPEED = 1e6
_TORQUE = pb.TORQUE_CONTROL


@dataclass(frozen=True)
class RobotLimits:
    """Joint limits read from the URDF: position (rad or m; ±inf for continuous joints), velocity (rad/s; inf
    where the URDF gives none), effort (N·m or N)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class Robot:
    """One fixed-base serial arm loaded in a World: state, torque, limits, link poses, wrench sensing."""

    def __init__(self, world: World, urdf_path: str, base_position=(0.0, 0.0, 0.0),
                 passive_joints: Mapping[str, tuple[float, float]] | None = None):
        self.world = world
        self.urdf_path = urdf_path
        cid = world.client
        self._cid = cid
        chain = urdf.serial_chain(urdf.parse(urdf_path), source=f"URDF '{urdf_path}'")
        passive = dict(passive_joints or {})
        unknown = sorted(set(passive) - set(chain))
        if unknown:
            raise ValueError(f"passive joints {unknown} are not movable joints of '{urdf_path}'; movable: {', '.join(chain)}")
        self.joint_names = [name for name in chain if name not in passive]
        #: The passive joints in chain order, and their stiffness k and damping d.
        self.passive_names = [name for name in chain if name in passive]
        self._k = np.array([passive[n][0] for n in self.passive_names], dtype=float)
        self._d = np.array([passive[n][1] for n in self.passive_names], dtype=float)
        try:
            self.body = pb.loadURDF(urdf_path, base_position, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        except pb.error as exc:
            raise urdf.URDFError(f"PyBullet could not load '{urdf_path}': {exc}") from exc
        n_links = pb.getNumJoints(self.body, physicsClientId=cid)
        infos = [pb.getJointInfo(self.body, j, physicsClientId=cid) for j in range(n_links)]
        self.link_index = {info[12].decode(): j for j, info in enumerate(infos)}
        self.link_index[pb.getBodyInfo(self.body, physicsClientId=cid)[0].decode()] = -1
        self.joint_index = {info[1].decode(): j for j, info in enumerate(infos)}
        self._sensors: set[int] = set()
        self._local_rotations: dict[int, np.ndarray] = {}
        by_name = {info[1].decode(): info for info in infos}
        self.joint_indices = [by_name[name][0] for name in self.joint_names]
        self.dof = len(self.joint_indices)
        movable = [info for info in infos if info[2] != pb.JOINT_FIXED]
        lower = np.array([by_name[n][8] for n in self.joint_names], dtype=float)
        upper = np.array([by_name[n][9] for n in self.joint_names], dtype=float)
        # PyBullet reports lower > upper for continuous joints (no limit).
        unlimited = lower > upper
        lower[unlimited], upper[unlimited] = -np.inf, np.inf
        velocity = np.array([by_name[n][11] for n in self.joint_names], dtype=float)
        # A URDF may leave the velocity limit out (PyBullet then reports 0): no limit, not a zero one.
        velocity[velocity <= 0] = np.inf
        self.limits = RobotLimits(
            lower=lower,
            upper=upper,
            velocity=velocity,
            effort=np.array([by_name[n][10] for n in self.joint_names], dtype=float),
        )
        if len(movable) != len(chain):
            raise urdf.URDFError(f"PyBullet found {len(movable)} movable joints in '{urdf_path}' but the URDF's chain has {len(chain)}")
        if np.any(self.limits.effort <= 0):
            bad = [n for n, e in zip(self.joint_names, self.limits.effort) if e <= 0]
            raise urdf.URDFError(f"joints {bad} of '{urdf_path}' have no positive effort limit; torque control needs one")
        for link in [-1] + list(range(n_links)):
            pb.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=cid)
            # In a separate call: combined with jointDamping in one call, PyBullet keeps the URDF damping.
            pb.changeDynamics(self.body, link, maxJointVelocity=MAX_JOINT_SPEED, physicsClientId=cid)
        self.set_coulomb_friction(np.zeros(self.dof))
        self.passive_indices = [by_name[name][0] for name in self.passive_names]
        if self.passive_indices:
            # PyBullet's default velocity motor would hold the passive joints still.
            pb.setJointMotorControlArray(self.body, self.passive_indices, pb.VELOCITY_CONTROL, targetVelocities=[0.0] * len(self._k),
                                         forces=[0.0] * len(self._k), physicsClientId=cid)
        self._driven = self.joint_indices + self.passive_indices
        self._get_states = pb.getJointStates
        self._set_motors = pb.setJointMotorControlArray
        self._lo, self._hi = -self.limits.effort, self.limits.effort
        self._applied_at, self._pending = -1, []
        self._base_inertial = pb.getDynamicsInfo(self.body, -1, physicsClientId=cid)[3:5]
        # -- drive train (issue 21) --
        #: A robot_envs.sim.drive.DriveTrain between the commanded torque and the links, or None (direct drive).
        self.drive = None
        self._last_state = (-1, None, None)
        # -- end drive train --

    def remove(self) -> None:
        """Take the arm out of its world (the env loads another, e.g. with the tool grasped elsewhere)."""
        pb.removeBody(self.body, physicsClientId=self._cid)

    # -- state -------------------------------------------------------------------------------------
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) over the movable joints, in URDF order."""
        q, qd, _, _ = zip(*self._get_states(self.body, self.joint_indices, physicsClientId=self._cid))
        q, qd = np.array(q), np.array(qd)
        if self.drive is not None:  # drive train (issue 21): the state the next step starts from
            self._last_state = (self.world.steps, q, qd)
        return q, qd

    def set_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        for j, qj, vj in zip(self.joint_indices, q, qd):
            pb.resetJointState(self.body, j, float(qj), float(vj), physicsClientId=self._cid)
        if self.drive is not None:  # drive train (issue 21): motors on the links
            self.drive.reset(np.asarray(q, float), np.asarray(qd, float))

    def passive_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) of the passive joints, in chain order (empty without passive joints)."""
        if not self.passive_indices:
            return np.zeros(0), np.zeros(0)
        q, qd, _, _ = zip(*self._get_states(self.body, self.passive_indices, physicsClientId=self._cid))
        return np.array(q), np.array(qd)

    def set_passive_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        for j, qj, vj in zip(self.passive_indices, q, qd):
            pb.resetJointState(self.body, j, float(qj), float(vj), physicsClientId=self._cid)

    def passive_torque(self) -> np.ndarray:
        """τ_p = −k q − d q̇ of the passive joints at their current state."""
        q, qd = self.passive_state()
        return -self._k * q - self._d * qd

    # -- actuation ---------------------------------------------------------------------------------
    def apply_torque(self, tau: np.ndarray, disturbance: np.ndarray | None = None, external: np.ndarray | None = None) -> np.ndarray:
        """Clip the motor torque τ to ±effort limits and send it (plus an unclipped plant-side disturbance
        such as friction or torque noise) for the next step; return the clipped motor torque. `external`: with a
        drive train, the estimate of what PyBullet adds in its step (DriveTrain.link_torque); never sent."""
        applied = np.minimum(np.maximum(tau, self._lo), self._hi)
        # drive train (issue 21): the links get the transmission's torque for the command, not the command itself
        link = applied if self.drive is None else self.drive.link_torque(applied, *self._step_state(), disturbance, external)
        sent = (link if disturbance is None else link + disturbance).tolist()  # a list crosses faster
        if self.passive_indices:
            sent += self.passive_torque().tolist()
        now = self.world.steps
        if self._applied_at == now:
            # PyBullet adds torques sent before one step; cancel the pending one exactly (x + (−x) = 0).
            self._set_motors(self.body, self._driven, _TORQUE, forces=[-f for f in self._pending], physicsClientId=self._cid)
        self._set_motors(self.body, self._driven, _TORQUE, forces=sent, physicsClientId=self._cid)
        self._applied_at, self._pending = now, sent
        return applied

    def torque_loop(self, law, ticks: range, log: list) -> None:
        """The arm's torque loop over the physics steps `ticks`: at each tick k read (q, q̇), τ = law(k, q, q̇), clip τ
        to ±effort, send it, step the world, and append the clipped τ to `log`. The same calls and arithmetic as
        state(), apply_torque(τ) and World.step() in turn, bound once, without the layers between them (the loop of
        every noise-free env step, most of its time). For the arm alone: a drive train or passive joints need
        apply_torque, which raises here."""
        if self.drive is not None or self.passive_indices:
            raise ValueError("torque_loop drives the arm alone; with a drive train or passive joints call state() and apply_torque()")
        world, body, joints, cid = self.world, self.body, self.joint_indices, self._cid
        get_states, set_motors, physics_step = self._get_states, self._set_motors, world._step
        lo, hi, maximum, minimum, array, append = self._lo, self._hi, np.maximum, np.minimum, np.array, log.append
        if self._applied_at == world.steps:  # a torque sent before this step: cancelled exactly, as apply_torque does
            set_motors(body, joints, _TORQUE, forces=[-f for f in self._pending], physicsClientId=cid)
        tau, sent, sent_at = None, self._pending, self._applied_at
        try:
            for k in ticks:
                q, qd, _, _ = zip(*get_states(body, joints, physicsClientId=cid))
                tau = law(k, array(q), array(qd))
                applied = minimum(maximum(tau, lo), hi)
                sent = applied.tolist()
                set_motors(body, joints, _TORQUE, forces=sent, physicsClientId=cid)
                sent_at = world.steps
                physics_step(physicsClientId=cid)
                world.steps += 1
                append(applied)
        except ValueError as exc:
            if tau is not None and np.shape(tau) != (self.dof,):
                raise ValueError(f"the controller returned a torque of shape {np.shape(tau)}; expected ({self.dof},)") from exc
            raise
        finally:
            self._applied_at, self._pending = sent_at, sent

    def _step_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) at the start of the coming step: the last state() read in it, else read now (drive train, issue 21)."""
        at, q, qd = self._last_state
        return (q, qd) if at == self.world.steps else self.state()

    def apply_external_force(self, link: str, force, position) -> None:
        """Apply the force (N, world axes) at the world point `position` (m) of `link` for the next physics step only
        (PyBullet clears external forces after each step): a push by the environment, −γ in the notes' terms."""
        if link not in self.link_index:
            raise ValueError(f"unknown link '{link}'; links: {', '.join(self.link_index)}")
        pb.applyExternalForce(self.body, self.link_index[link], list(map(float, force)), list(map(float, position)), pb.WORLD_FRAME,
                              physicsClientId=self._cid)

    def set_coulomb_friction(self, friction: np.ndarray) -> None:
        """Coulomb friction F_c per joint (N·m), as a zero-velocity motor of bounded force beside torque control."""
        friction = np.broadcast_to(np.asarray(friction, dtype=float), (self.dof,))
        pb.setJointMotorControlArray(
            self.body, self.joint_indices, pb.VELOCITY_CONTROL, targetVelocities=[0.0] * self.dof,
            forces=[float(f) for f in friction], physicsClientId=self._cid,
        )

    # -- what PyBullet simulates ------------------------------------------------------------------
    def inertials(self) -> dict[str, urdf.LinkInertial]:
        """The inertial parameters PyBullet actually uses for every link, read back after load.

        PyBullet diagonalises each inertia tensor (principal moments + inertial-frame rotation) and may
        replace values it finds invalid; a model built from these describes the plant that runs."""
        out = {}
        for name, link in self.link_index.items():
            info = pb.getDynamicsInfo(self.body, link, physicsClientId=self._cid)
            mass, moments, pos, orn = info[0], info[2], info[3], info[4]
            rot = np.array(pb.getMatrixFromQuaternion(orn), dtype=float).reshape(3, 3)
            out[name] = urdf.LinkInertial.from_principal(mass, pos, rot, moments)
        return out

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and rotation matrix of a URDF link frame.

        PyBullet returns the link frame in single precision but the centre-of-mass frame in double, so the
        link frame is rebuilt from the latter and the local inertial frame: R = R_c R_lᵀ, p = p_c − R p_l."""
        index = self.link_index[link]
        if index == -1:
            com_pos, com_orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=self._cid)
            local_pos, local_orn = self._base_inertial
        else:
            s = pb.getLinkState(self.body, index, computeForwardKinematics=True, physicsClientId=self._cid)
            com_pos, com_orn, local_pos, local_orn = s[0], s[1], s[2], s[3]
        rc = np.array(pb.getMatrixFromQuaternion(com_orn)).reshape(3, 3)
        rl = np.array(pb.getMatrixFromQuaternion(local_orn)).reshape(3, 3)
        rot = rc @ rl.T
        return np.array(com_pos) - rot @ np.array(local_pos), rot

    def set_link_colour(self, link: str, rgba) -> None:
        """Draw `link` in `rgba` (its visual shape only; the physics does not see colours)."""
        if link not in self.link_index:
            raise ValueError(f"unknown link '{link}'; links: {', '.join(self.link_index)}")
        pb.changeVisualShape(self.body, self.link_index[link], rgbaColor=list(map(float, rgba)), physicsClientId=self._cid)

    # -- force/torque sensing ----------------------------------------------------------------------
    def enable_wrench_sensor(self, joint: str) -> None:
        """Measure the wrench across a joint (typically the fixed wrist joint before a tool)."""
        if joint not in self.joint_index:
            raise ValueError(f"unknown joint '{joint}'; joints: {', '.join(self.joint_index)}")
        index = self.joint_index[joint]
        pb.enableJointForceTorqueSensor(self.body, index, True, physicsClientId=self._cid)
        self._sensors.add(index)

    def wrench(self, joint: str) -> tuple[np.ndarray, np.ndarray]:
        """(f, μ): the force (N) and moment (N·m) the parent side applies to the child side across `joint`,
        in world axes, the moment about the child link frame's origin o.

        Newton–Euler on the subtree beyond the joint (mass m, centre of mass c): f = m(a_c − g) + γ_f and
        μ = I_c ω̇ + ω × I_c ω + (c − o) × m(a_c − g) + γ_μ, where γ = [γ_f; γ_μ] is the notes' γ, the wrench the
        subtree exerts on the environment through contacts (moment about o). So at rest f = −m g (holding it
        up), and pressing the hand down on a surface lowers f_z by the normal force. RobotModel.subtree_load
        predicts the contact-free part; γ ≈ wrench − subtree_load.

        Timing: read after a step, it is the reaction of that step's solve, at the state and torque the step
        started from (q_k, q̇_k, τ_k), not of the previous step. PyBullet's joint feedback adds a velocity-
        dependent error to the true reaction (quadratic in q̇; from rest and in slow motion it agrees with
        Newton–Euler to 1e-3 N, at |q̇| ~ 1 rad/s it is off by ~0.03–0.2 N, at 3 rad/s by up to ~2 N).

        PyBullet reports the reaction in the child's inertial frame, moment about its centre of mass;
        here f = R_c f_c and μ = R_c μ_c + (p_c − p_o) × f (R_c, p_c of the pose after the step)."""
        index = self.joint_index.get(joint)
        if index not in self._sensors:
            raise ValueError(f"no wrench sensor on joint '{joint}'; call enable_wrench_sensor('{joint}') first")
        cid = self._cid
        reaction = np.array(pb.getJointState(self.body, index, physicsClientId=cid)[2], dtype=float)
        # One link-state query gives both the centre-of-mass pose and the link frame's (as link_pose rebuilds it).
        s = pb.getLinkState(self.body, index, computeForwardKinematics=True, physicsClientId=cid)
        rc = np.array(pb.getMatrixFromQuaternion(s[1])).reshape(3, 3)
        com = np.array(s[0])
        origin = com - (rc @ self._local_rotation_t(index, s[3])) @ np.array(s[2])
        force = rc @ reaction[:3]
        r = com - origin
        # r × f written out: np.cross costs ten times more on 3-vectors, and a sensor is read at every physics step.
        moment = rc @ reaction[3:] + np.array([r[1] * force[2] - r[2] * force[1], r[2] * force[0] - r[0] * force[2],
                                               r[0] * force[1] - r[1] * force[0]])
        return force, moment

    def _local_rotation_t(self, index: int, local_orn) -> np.ndarray:
        """R_lᵀ of a link's inertial frame in its link frame (fixed by the URDF; computed once per link)."""
        rlt = self._local_rotations.get(index)
        if rlt is None:
            rlt = self._local_rotations[index] = np.array(pb.getMatrixFromQuaternion(local_orn)).reshape(3, 3).T
        return rlt

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """PyBullet's own inverse dynamics (for cross-checks), over every movable joint (passive ones too)."""
        return np.array(pb.calculateInverseDynamics(self.body, list(map(float, q)), list(map(float, qd)), list(map(float, qdd)), physicsClientId=self._cid))

    def mass_matrix(self, q) -> np.ndarray:
        """PyBullet's own joint-space inertia matrix (for cross-checks), over every movable joint (passive ones too)."""
        return np.array(pb.calculateMassMatrix(self.body, list(map(float, q)), physicsClientId=self._cid))
