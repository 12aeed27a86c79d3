"""Model layer: the controllers' Pinocchio model of the robot, with no simulator."""

from robot_envs.model.robot_model import RobotModel

__all__ = ["RobotModel"]
