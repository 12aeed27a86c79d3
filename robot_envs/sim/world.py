"""A PyBullet world: one client of its own, the time step and gravity."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np

from robot_envs.sim.bullet import pb

RENDER_MODES = (None, "rgb_array", "human")


def display_available() -> bool:
    """Whether PyBullet's GUI can open: on Linux it needs an X display (DISPLAY)."""
    return not (sys.platform.startswith("linux") and not os.environ.get("DISPLAY"))


@dataclass(frozen=True)
class WorldConfig:
    """Physics settings. `dt` is the physics step (s); 1 kHz by default."""

    dt: float = 1e-3
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)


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
            raise RuntimeError("render_mode='human' needs a display (DISPLAY is not set); use render_mode='rgb_array'")
        self.client = pb.connect(pb.GUI if render_mode == "human" else pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("could not start a PyBullet client (only one GUI client is allowed per process)")
        pb.setTimeStep(config.dt, physicsClientId=self.client)
        pb.setGravity(*config.gravity, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        self._step = pb.stepSimulation
        #: Physics steps taken since the world was made (restore_state does not rewind it).
        self.steps = 0
        self._camera = dict(distance=1.6, yaw=50.0, pitch=-30.0, target=(0.0, 0.0, 0.4))

    def step(self) -> None:
        self._step(physicsClientId=self.client)
        self.steps += 1

    def save_state(self) -> int:
        return pb.saveState(physicsClientId=self.client)

    def restore_state(self, state_id: int) -> None:
        pb.restoreState(stateId=state_id, physicsClientId=self.client)

    def render(self, width: int = 480, height: int = 360) -> np.ndarray:
        """An RGB frame (height × width × 3, uint8) from a fixed camera looking at the robot."""
        c = self._camera
        view = pb.computeViewMatrixFromYawPitchRoll(c["target"], c["distance"], c["yaw"], c["pitch"], 0.0, 2, physicsClientId=self.client)
        proj = pb.computeProjectionMatrixFOV(50.0, width / height, 0.05, 10.0, physicsClientId=self.client)
        _, _, rgba, _, _ = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            try:
                pb.disconnect(physicsClientId=self.client)
            except pb.error:
                pass
        self.client = None
