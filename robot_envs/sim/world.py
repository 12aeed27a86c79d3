"""A PyBullet world: one client of its own, the time step and gravity; a camera that frames what it is given."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, replace

import numpy as np

from robot_envs.sim.bullet import pb

RENDER_MODES = (None, "rgb_array", "human")
#: The frame size of render() (pixels); multiples of 8, as video encoders want.
FRAME_SIZE = (480, 360)


def display_available() -> bool:
    """Whether PyBullet's GUI can open: on Linux it needs an X display (DISPLAY)."""
    return not (sys.platform.startswith("linux") and not os.environ.get("DISPLAY"))


@dataclass(frozen=True)
class Camera:
    """A pinhole camera looking at `target` (m, world) from `distance` (m) along the direction of azimuth `azimuth`
    (rad, from world x towards y) and elevation `elevation` (rad, above the horizontal); vertical field of view
    `fov` (rad)."""

    target: tuple[float, float, float] = (0.0, 0.0, 0.4)
    distance: float = 1.6
    azimuth: float = np.radians(-35.0)
    elevation: float = np.radians(30.0)
    fov: float = np.radians(45.0)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(back, right, up): unit vectors from the target towards the eye, to the image's right, and up."""
        ce = np.cos(self.elevation)
        back = np.array([ce * np.cos(self.azimuth), ce * np.sin(self.azimuth), np.sin(self.elevation)])
        right = np.cross(-back, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        return back, right, np.cross(right, -back)

    def eye(self) -> np.ndarray:
        return np.asarray(self.target, float) + self.distance * self.axes()[0]


def fit_camera(points, aspect: float, margin: float = 1.05, camera: Camera = Camera()) -> Camera:
    """`camera`'s direction and field of view, moved so that every point (k × 3, m) is in the frame, centred, with
    the nearest point to a border `margin` − 1 (as a fraction of the half-frame) inside it.

    For a target, the distance is the smallest d at which each point's offset r = p − target satisfies
    |r·right| ≤ tan(fov_h/2)·(d − r·back) and |r·up| ≤ tan(fov/2)·(d − r·back), times the margin; the target then
    moves along the image's right and up axes by the imbalance of the projected extents, a few times over."""
    points = np.asarray(points, float).reshape(-1, 3)
    back, right, up = camera.axes()
    tan_v = np.tan(camera.fov / 2) / margin
    tan_h = aspect * tan_v

    def distance(target):
        rel = points - target
        return float(np.max(np.maximum(np.abs(rel @ right) / tan_h, np.abs(rel @ up) / tan_v) + rel @ back))

    target = points.mean(axis=0)
    for _ in range(12):
        d = distance(target)
        rel = points - target
        depth = d - rel @ back
        x, y = (rel @ right) / depth, (rel @ up) / depth  # tangents of the angles off the optical axis
        target = target + 0.5 * d * ((x.max() + x.min()) * right + (y.max() + y.min()) * up)
    return Camera(tuple(target), max(distance(target), 1e-3), camera.azimuth, camera.elevation, camera.fov)


#: WorldConfig's contact fields → PyBullet's setPhysicsEngineParameter names.
CONTACT_PARAMETERS = {"solver_iterations": "numSolverIterations", "contact_erp": "contactERP", "friction_erp": "frictionERP",
                      "contact_slop": "contactSlop"}


@dataclass(frozen=True)
class WorldConfig:
    """Physics settings. `dt` is the physics step (s); 1 kHz by default. The contact settings are PyBullet's
    setPhysicsEngineParameter ones; None leaves PyBullet's default (so the envs without contact-rich tasks
    keep their physics bit for bit): `solver_iterations` (PGS iterations per step), `contact_erp` (the
    fraction of a contact's penetration corrected per step, Baumgarte), `friction_erp`, `contact_slop`
    (m, penetration left uncorrected)."""

    dt: float = 1e-3
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    solver_iterations: int | None = None
    contact_erp: float | None = None
    friction_erp: float | None = None
    contact_slop: float | None = None

    def engine_parameters(self) -> dict:
        """The set contact fields as setPhysicsEngineParameter's keyword arguments."""
        return {key: getattr(self, field) for field, key in CONTACT_PARAMETERS.items() if getattr(self, field) is not None}


#: Contact settings of the peg-in-hole env. PyBullet's default slop leaves a peg pressed, slid or jammed
#: 1.0–1.2e-5 m deep, half the 20 % bar at 0.1 mm clearance; slop 1e-6 m with contact ERP 0.5 keeps it within
#: 3e-6 m (tests/test_peg_sim.py, Panda + Cartesian PD, 50 N press, 100 N jam). A tilted peg hitting an edge
#: still sinks v_n·dt in its first step (1e-5 m at 1 cm/s): Bullet's box–box contacts are not speculative.
PEG_WORLD = WorldConfig(contact_erp=0.5, contact_slop=1e-6)


class World:
    """Owns one PyBullet client (DIRECT, or GUI for render_mode="human"); close() releases it."""

    def __init__(self, config: WorldConfig = WorldConfig(), render_mode: str | None = None):
        if render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; choose one of: {', '.join(map(repr, RENDER_MODES))}")
        if not config.dt > 0:
            raise ValueError(f"physics dt must be > 0 s, got {config.dt}")
        self.config = config
        self.dt = config.dt
        self.render_mode = render_mode
        if render_mode == "human" and not display_available():
            # PyBullet's GUI would exit the whole process on "cannot connect to X server".
            raise RuntimeError("render_mode='human' needs a display (DISPLAY is not set); use render_mode='rgb_array' (frames "
                               "from env.render(); a video with `robot-envs record` or gymnasium.wrappers.RecordVideo)")
        self.client = pb.connect(pb.GUI if render_mode == "human" else pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("could not start a PyBullet client (only one GUI client is allowed per process)")
        pb.setTimeStep(config.dt, physicsClientId=self.client)
        pb.setGravity(*config.gravity, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        if config.engine_parameters():
            pb.setPhysicsEngineParameter(**config.engine_parameters(), physicsClientId=self.client)
        self._step = pb.stepSimulation
        #: Physics steps taken since the world was made (restore_state does not rewind it).
        self.steps = 0
        self.camera = Camera()
        #: A static visual body drawn from a cache (scene.VisualFloor sets it): see render().
        self.backdrop = None
        self._frames_seen = None  # the last render's camera (view, projection, size), and whether its backdrop is cached

    def step(self) -> None:
        self._step(physicsClientId=self.client)
        self.steps += 1

    def set_contact_parameters(self, **fields) -> None:
        """Change the contact settings of a running world (WorldConfig's solver_iterations, contact_erp, friction_erp,
        contact_slop; e.g. scripts/scaling.py's solver sweep): self.config records them."""
        unknown = sorted(set(fields) - set(CONTACT_PARAMETERS))
        if unknown:
            raise ValueError(f"unknown contact parameter(s) {', '.join(unknown)}; choose from: {', '.join(CONTACT_PARAMETERS)}")
        pb.setPhysicsEngineParameter(**{CONTACT_PARAMETERS[k]: v for k, v in fields.items() if v is not None},
                                     physicsClientId=self.client)
        self.config = replace(self.config, **fields)

    def save_state(self) -> int:
        return pb.saveState(physicsClientId=self.client)

    def restore_state(self, state_id: int) -> None:
        pb.restoreState(stateId=state_id, physicsClientId=self.client)

    def remove_state(self, state_id: int) -> None:
        pb.removeState(state_id, physicsClientId=self.client)

    def _matrices(self, width: int, height: int):
        c = self.camera
        near, far = max(0.01, 0.05 * c.distance), 20.0 * c.distance
        view = pb.computeViewMatrix(c.eye().tolist(), list(c.target), c.axes()[2].tolist(), physicsClientId=self.client)
        proj = pb.computeProjectionMatrixFOV(np.degrees(c.fov), width / height, near, far, physicsClientId=self.client)
        return view, proj, near, far

    def render(self, width: int = FRAME_SIZE[0], height: int = FRAME_SIZE[1], segmentation: bool = False):
        """An RGB frame (height × width × 3, uint8) from `self.camera`; with segmentation=True also the body id
        seen at each pixel (height × width, int; −1: background).

        With a backdrop (a static visual body, e.g. the floor, that `self.backdrop` can render alone and hide), the
        second and later frames from the same camera are composited: the backdrop's own image, rendered once for that
        camera in a side client, where the rest of the scene, rendered with the backdrop hidden, draws nothing (its
        segmentation mask −1); elsewhere the rest. The TINY renderer draws without shadows, so a body's pixels do not depend on the
        others; the backdrop lies under everything, so nothing it could hide is drawn over (tests/test_render.py:
        the same pixels as a direct render). The floor costs 40 % of a direct 480×360 frame of JointTracking."""
        view, proj, _, _ = self._matrices(width, height)
        flags = 0 if segmentation else pb.ER_NO_SEGMENTATION_MASK
        key = (tuple(view), tuple(proj), width, height)
        seen = self._frames_seen
        if self.backdrop is None or segmentation or seen is None or seen[0] != key:
            self._frames_seen = (key, False)
            # No shadows: they double the TINY renderer's time per frame.
            _, _, rgba, _, seg = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, flags=flags,
                                                   physicsClientId=self.client)
            rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()
            return (rgb, np.asarray(seg, dtype=int).reshape(height, width)) if segmentation else rgb
        if not seen[1]:
            self._backdrop_image = self.backdrop.image(view, proj, width, height)
            self._frames_seen = (key, True)
        self.backdrop.hide()
        try:  # with the segmentation mask: a pixel no body covers is −1 (the depth buffer's far value is not exactly 1)
            _, _, rgba, _, seg = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, flags=0,
                                                   physicsClientId=self.client)
        finally:
            self.backdrop.show()
        drawn = (np.asarray(seg).reshape(height, width) >= 0)[:, :, None]
        return np.where(drawn, np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3], self._backdrop_image)

    def render_direct(self, width: int = FRAME_SIZE[0], height: int = FRAME_SIZE[1]) -> np.ndarray:
        """render() without the backdrop's cache: every body drawn in one getCameraImage (the reference)."""
        backdrop, seen, self.backdrop = self.backdrop, self._frames_seen, None
        try:
            return self.render(width, height)
        finally:
            self.backdrop, self._frames_seen = backdrop, seen

    def visible_points(self, bodies, width: int = 160, height: int = 120) -> np.ndarray:
        """World points (k × 3, m) of the surfaces of `bodies` that self.camera sees: the pixels of a small
        segmented depth image, unprojected (OpenGL depth: d = 2nf / (f + n − (2z − 1)(f − n)) along the axis)."""
        view, proj, near, far = self._matrices(width, height)
        _, _, _, depth, seg = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client)
        depth = np.asarray(depth, float).reshape(height, width)
        rows, cols = np.nonzero(np.isin(np.asarray(seg).reshape(height, width), list(bodies)))
        z = 2 * near * far / (far + near - (2 * depth[rows, cols] - 1) * (far - near))
        c = self.camera
        back, right, up = c.axes()
        tan_v = np.tan(c.fov / 2)
        x = (2 * (cols + 0.5) / width - 1) * tan_v * width / height * z
        y = (1 - 2 * (rows + 0.5) / height) * tan_v * z
        return c.eye() + np.outer(z, -back) + np.outer(x, right) + np.outer(y, up)

    def close(self) -> None:
        if self.backdrop is not None:
            self.backdrop.close()
            self.backdrop = None
        if self.client is not None and self.client >= 0:
            try:
                pb.disconnect(physicsClientId=self.client)
            except pb.error:
                pass
        self.client = None
