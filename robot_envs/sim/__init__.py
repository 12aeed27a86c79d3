"""Simulation layer: the only place PyBullet is called. Every call names its client; none uses the global one."""

from robot_envs.sim.robot import Robot, RobotLimits
from robot_envs.sim.scene import Box, Sphere, contact_wrench
from robot_envs.sim.world import World, WorldConfig

__all__ = ["World", "WorldConfig", "Robot", "RobotLimits", "Sphere", "Box", "contact_wrench"]
