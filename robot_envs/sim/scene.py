"""Static scene objects in a World, and contact/distance queries against a Robot."""

from __future__ import annotations

import numpy as np

from robot_envs.sim.bullet import pb
from robot_envs.sim.robot import Robot
from robot_envs.sim.world import World


class Sphere:
    """A static (mass 0) collision sphere: links that reach it are stopped by contact forces."""

    def __init__(self, world: World, centre, radius: float, rgba=(0.9, 0.2, 0.2, 0.8)):
        if not radius > 0:
            raise ValueError(f"sphere radius must be > 0 m, got {radius}")
        cid = world.client
        self._cid = cid
        self.radius = float(radius)
        shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=self.radius, physicsClientId=cid)
        visual = pb.createVisualShape(pb.GEOM_SPHERE, radius=self.radius, rgbaColor=list(rgba), physicsClientId=cid)
        self.body = pb.createMultiBody(0.0, shape, visual, basePosition=list(map(float, centre)), physicsClientId=cid)
        self.centre = np.asarray(centre, float).copy()

    def move(self, centre) -> None:
        self.centre = np.asarray(centre, float).copy()
        pb.resetBasePositionAndOrientation(self.body, list(map(float, centre)), (0, 0, 0, 1), physicsClientId=self._cid)

    def in_contact(self, robot: Robot) -> bool:
        """Whether the last physics step produced a contact between the robot and the sphere."""
        return bool(pb.getContactPoints(robot.body, self.body, physicsClientId=self._cid))

    def clearance(self, robot: Robot, max_distance: float = 1.0) -> float:
        """The smallest signed distance between the robot's collision shapes and the sphere at the robot's
        current configuration (m; < 0: penetration; max_distance if nothing is closer)."""
        points = pb.getClosestPoints(robot.body, self.body, max_distance, physicsClientId=self._cid)
        return min((p[8] for p in points), default=float(max_distance))
