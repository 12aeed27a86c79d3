"""Build an env's drive train (issue 21): the drive parameters per joint and, for a rigid transmission, the plant's
articulated-body dynamics with the rotors' armature n²J_m (Pinocchio), which PyBullet does not have."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robot_envs.sim.drive import DriveTrain
from robot_envs.sim.drive_params import check_kind, drives_for


def armature_dynamics(plant_model, armature: np.ndarray):
    """q̈ = (B(q) + diag(armature))⁻¹ (τ − n(q, q̇)) of the plant model, by Pinocchio's ABA with model.armature."""
    model = pin.Model(plant_model.pin_model)
    model.armature = np.asarray(armature, float).copy()
    data = model.createData()
    aba = pin.aba

    def qdd(q, qd, tau):
        return aba(model, data, q, qd, tau)

    return qdd


def unmodelled_torque(plant_model, dt: float):
    """τ_u = B(q)q̈ + n(q, q̇) − τ of a physics step from (q, q̇) with q̈ = (q̇⁺ − q̇)/dt, τ the torque sent: what
    PyBullet added inside the step (contacts, Coulomb friction, joint limits, the passive joints' reaction) — exact
    for its semi-implicit Euler step on the plant model's links."""
    rnea, model, data = pin.rnea, plant_model.pin_model, plant_model.pin_model.createData()

    def tau_u(q, qd, qd_next, tau):
        return rnea(model, data, q, qd, (qd_next - qd) / dt) - tau

    return tau_u


def make_drive(kind: str, drive_params, robot, plant_model, dt: float) -> DriveTrain | None:
    """None for "direct"; else the DriveTrain of `robot`'s joints (sized by their effort limits, then drive_params),
    attached to the robot (its apply_torque then goes through the drive). The elastic stability number is checked at
    J_l = diag B(q₀) of the plant."""
    check_kind(kind)
    if kind == "direct":
        if drive_params is not None:
            raise ValueError("drive_params given with drive='direct'; choose drive='rigid' or 'elastic'")
        return None
    drives = drives_for(robot.limits.effort, drive_params)
    if len(drives) != robot.dof:
        raise ValueError(f"drive_params has {len(drives)} joints, the robot {robot.dof}")
    link_inertia = np.diag(plant_model.inertia_matrix(plant_model.home))
    armature = np.array([d.n**2 * d.J_m for d in drives])
    dynamics = armature_dynamics(plant_model, armature) if kind == "rigid" else None
    drive = DriveTrain(kind, drives, dt, armature_dynamics=dynamics, link_inertia=link_inertia,
                       command_limit=robot.limits.effort)  # apply_torque clips to it first
    robot.drive = drive
    return drive


#: With a drive on, the decentralized controllers named here are built from the drive's design (notes 4.3, 5.1.1).
DRIVE_CONTROLLERS = {
    "pid": "baselines.drive_control:DrivePID",
    "pi_cascade": "baselines.drive_control:DriveCascade",
    "feedforward": "baselines.drive_control:DriveFeedforward",
}


def drive_controller(drive: DriveTrain | None, controller, controller_kwargs):
    """(controller, kwargs) an env builds: with a drive on, `pid`, `pi_cascade` and `feedforward` by name become their
    drive-designed versions (baselines.drive_control) given the drive; anything else unchanged."""
    if drive is None or not isinstance(controller, str) or controller not in DRIVE_CONTROLLERS:
        return controller, controller_kwargs
    from robot_envs.core.control import load_entry_point

    return load_entry_point(DRIVE_CONTROLLERS[controller]), {"drive": drive, **(controller_kwargs or {})}
