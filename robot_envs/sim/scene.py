"""Static scene objects in a World, and contact/distance queries against a Robot."""

from __future__ import annotations

import numpy as np

from robot_envs.sim.bullet import pb
from robot_envs.sim.robot import Robot
from robot_envs.sim.world import World


def contact_wrench(world: World, robot: Robot, body: int, about, links=None) -> tuple[np.ndarray, np.ndarray]:
    """(f, μ): the total wrench the robot exerted on `body` through the contacts of the last physics step —
    normal forces and both friction directions — world axes, μ about the point `about`; only the robot
    links named in `links` when given. This is the notes' γ (the wrench the end effector exerts on the
    environment) when `links` are the end effector's."""
    indices = None if links is None else {robot.link_index[name] for name in links}
    force, moment, about = np.zeros(3), np.zeros(3), np.asarray(about, float)
    for c in pb.getContactPoints(robot.body, body, physicsClientId=world.client):
        if indices is not None and c[3] not in indices:
            continue
        # c[7] is the normal on B pointing towards A (the robot): the box pushes the robot along it.
        on_robot = c[9] * np.array(c[7]) + c[10] * np.array(c[11]) + c[12] * np.array(c[13])
        force -= on_robot
        moment -= np.cross(np.array(c[6]) - about, on_robot)
    return force, moment


class Box:
    """A static (mass 0) collision box, axis-aligned, of half extents h (m)."""

    def __init__(self, world: World, centre, half_extents, rgba=(0.6, 0.6, 0.6, 1.0)):
        half = np.asarray(half_extents, float)
        if half.shape != (3,) or not np.all(half > 0):
            raise ValueError(f"box half_extents must be 3 values > 0 m, got {half_extents}")
        cid = world.client
        self.world = world
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=cid)
        visual = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half.tolist(), rgbaColor=list(rgba), physicsClientId=cid)
        self.body = pb.createMultiBody(0.0, shape, visual, basePosition=list(map(float, centre)), physicsClientId=cid)
        self.centre, self.half_extents = np.asarray(centre, float).copy(), half

    def move(self, centre) -> None:
        self.centre = np.asarray(centre, float).copy()
        pb.resetBasePositionAndOrientation(self.body, list(map(float, centre)), (0, 0, 0, 1), physicsClientId=self.world.client)

    def clearance(self, robot: Robot, max_distance: float = 1.0) -> float:
        """The smallest signed distance between the robot's collision shapes and the box (m; < 0: penetration)."""
        points = pb.getClosestPoints(robot.body, self.body, max_distance, physicsClientId=self.world.client)
        return min((p[8] for p in points), default=float(max_distance))

    def contact_wrench(self, robot: Robot, about, links=None) -> tuple[np.ndarray, np.ndarray]:
        """The wrench the robot exerted on the box in the last step (see contact_wrench)."""
        return contact_wrench(self.world, robot, self.body, about, links)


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
