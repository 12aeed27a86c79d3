"""What every arm environment shares: the plant and its uncertainties, the rates, the action check, the torque
log of a step, divergence, rendering. Each task keeps its own inner loop (the hot path of every env step)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from robot_envs.control import per_joint
from robot_envs.envs.plant import make_plant
from robot_envs.sim import World, WorldConfig
from robot_envs.sim.world import display_available

#: Joint speed beyond this multiple of the URDF velocity limit counts as divergence.
DIVERGENCE_SPEED_FACTOR = 20.0


class ArmEnv(gym.Env):
    """Base of the torque-controlled arm environments (see JointTrackingEnv for the shared arguments)."""

    # "human" (the PyBullet GUI) is offered only where a display exists, so headless checkers do not try it.
    metadata = {"render_modes": ["rgb_array"] + (["human"] if display_available() else []), "render_fps": 50}

    def __init__(self, robot: str = "panda", episode_seconds: float = 10.0, physics_dt: float = 1e-3, control_dt: float = 0.02,
                 residual_scale: float = 0.1, payload_mass: float = 0.0, model_mass_error: float = 0.0, viscous_friction=0.0,
                 coulomb_friction=0.0, torque_noise_std: float = 0.0, encoder_noise_std: float = 0.0,
                 velocity_noise_std: float = 0.0, action_weight: float = 1e-3, unstable_penalty: float = 100.0,
                 render_mode: str | None = None):
        frame_skip = control_dt / physics_dt
        if not (physics_dt > 0 and control_dt > 0 and abs(frame_skip - round(frame_skip)) < 1e-9 and round(frame_skip) >= 1):
            raise ValueError(f"control_dt ({control_dt}) must be a positive multiple of physics_dt ({physics_dt})")
        if not episode_seconds >= control_dt:
            raise ValueError(f"episode_seconds must be at least control_dt, got {episode_seconds}")
        for name, value in (("torque_noise_std", torque_noise_std), ("encoder_noise_std", encoder_noise_std),
                            ("velocity_noise_std", velocity_noise_std), ("residual_scale", residual_scale),
                            ("action_weight", action_weight), ("unstable_penalty", unstable_penalty)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        self.render_mode = render_mode
        self.world = World(WorldConfig(dt=physics_dt), render_mode=render_mode)
        try:
            plant = make_plant(self.world, robot, payload_mass, model_mass_error)
        except Exception:
            self.world.close()
            raise
        self.robot_spec = plant.spec
        self.robot = plant.robot
        self.plant_model = plant.plant_model
        self.model = plant.model
        n = self.robot.dof
        self.n = n
        self.frame_skip = int(round(frame_skip))
        self.physics_dt = physics_dt
        self.control_dt = control_dt
        self.episode_steps = int(round(episode_seconds / control_dt))
        self.effort = self.robot.limits.effort.copy()
        self.residual_scale = float(residual_scale)
        self.viscous = per_joint(viscous_friction, n, "viscous_friction")
        coulomb = per_joint(coulomb_friction, n, "coulomb_friction")
        if np.any(self.viscous < 0) or np.any(coulomb < 0):
            raise ValueError("viscous_friction and coulomb_friction must be >= 0")
        self.robot.set_coulomb_friction(coulomb)
        self.torque_noise_std = float(torque_noise_std)
        self.encoder_noise_std = float(encoder_noise_std)
        self.velocity_noise_std = float(velocity_noise_std)
        self.action_weight, self.unstable_penalty = float(action_weight), float(unstable_penalty)
        self._vel_bound = DIVERGENCE_SPEED_FACTOR * self.robot.limits.velocity
        self._applied = np.zeros((self.frame_skip + 1, n))
        self._tau_prev = None

    @property
    def noisy(self) -> bool:
        """Whether any noise or unmodelled viscous friction runs in the inner loop (the slower path)."""
        return self.encoder_noise_std > 0 or self.velocity_noise_std > 0 or self.torque_noise_std > 0 or bool(np.any(self.viscous > 0))

    def _measured(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) as the sensors report them: plus Gaussian encoder and velocity noise where asked."""
        rng = self.np_random
        q_m = q + self.encoder_noise_std * rng.standard_normal(self.n) if self.encoder_noise_std > 0 else q
        qd_m = qd + self.velocity_noise_std * rng.standard_normal(self.n) if self.velocity_noise_std > 0 else qd
        return q_m, qd_m

    def _disturbance(self, qd: np.ndarray) -> np.ndarray:
        """The plant-side torque the controller does not know: −F_v q̇ plus Gaussian torque noise (N·m)."""
        disturbance = -self.viscous * qd
        if self.torque_noise_std > 0:
            disturbance = disturbance + self.torque_noise_std * self.np_random.standard_normal(self.n)
        return disturbance

    def _check_action(self, action) -> np.ndarray:
        """The action as a float array clipped to [-1, 1]; a wrong shape or a non-finite value raises."""
        action = np.asarray(action, dtype=float)
        if action.shape != (self.n,):
            raise ValueError(f"action must have shape ({self.n},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        return np.clip(action, -1.0, 1.0)

    def _torque_log(self, applied: list) -> tuple[float, float]:
        """Close the step's log of applied torques: (total variation, saturated fraction of physics steps).
        The first step of an episode has no previous torque: its variation starts at τ(0)."""
        if applied[0] is None:
            applied[0] = applied[1]
        self._applied = log = np.array(applied)
        tv = float(np.abs(np.diff(log, axis=0)).sum())
        saturation = float(np.mean(np.any(np.abs(log[1:]) >= self.effort, axis=1)))
        self._tau_prev = log[-1].copy()
        return tv, saturation

    def _diverged(self, q, qd) -> bool:
        """Non-finite state, or a joint speed beyond DIVERGENCE_SPEED_FACTOR × its URDF limit."""
        return not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.abs(qd) <= self._vel_bound))

    def render(self):
        if self.render_mode == "rgb_array":
            return self.world.render()
        return None

    def close(self):
        if getattr(self, "world", None) is not None:
            self.world.close()
            self.world = None

    @property
    def step_torques(self) -> np.ndarray:
        """The clipped motor torques of every physics step of the last env step (frame_skip × n, N·m)."""
        return self._applied[1:].copy()
