"""Assemble what an arm environment simulates and what its controller believes.

The plant is the URDF (plus an optional payload link, unknown to the controller) loaded in a World; the
controller-side model is built from the inertial parameters PyBullet reports for the nominal links, so
the model describes the plant exactly unless an uncertainty is asked for.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from robot_envs import urdf
from robot_envs.model import RobotModel
from robot_envs.robots import RobotSpec, robot_spec
from robot_envs.sim import Robot, World

PAYLOAD_LINK = "robot_envs_payload"


@dataclass
class Plant:
    spec: RobotSpec
    robot: Robot
    #: Model of what PyBullet simulates (payload included).
    plant_model: RobotModel
    #: The controller's model: nominal links, link masses scaled by (1 + model_mass_error).
    model: RobotModel


def make_plant(world: World, robot: str, payload_mass: float = 0.0, model_mass_error: float = 0.0) -> Plant:
    if not payload_mass >= 0:
        raise ValueError(f"payload_mass must be >= 0 kg, got {payload_mass}")
    if not model_mass_error > -1:
        raise ValueError(f"model_mass_error must be > -1 (a relative error of the link masses), got {model_mass_error}")
    spec = robot_spec(robot)
    path = spec.urdf_path
    if payload_mass > 0:
        tree = urdf.parse(path)
        urdf.absolutize_meshes(tree, os.path.dirname(path))
        urdf.add_payload(tree, spec.ee_frame, payload_mass)
        path = urdf.write_cached(tree, f"{spec.name}-payload")
    sim_robot = Robot(world, path)
    inertials = sim_robot.inertials()
    plant_model = RobotModel.from_urdf(path, inertials=inertials, ee_frame=spec.ee_frame,
                                       home=spec.home_posture(sim_robot.limits.lower, sim_robot.limits.upper), name=spec.name)
    nominal = {name: value for name, value in inertials.items() if name != PAYLOAD_LINK}
    model = RobotModel.from_urdf(spec.urdf_path, inertials=nominal, ee_frame=spec.ee_frame, home=plant_model.home, name=spec.name)
    if model_mass_error:
        model = model.perturbed(mass_scale=1.0 + model_mass_error)
    return Plant(spec, sim_robot, plant_model, model)
