"""PegInHole-v0's observation, info and rendered view (a mixin of PegInHoleEnv): the observation in the estimated
hole's frame from the controller's kinematics, the truth of the tip's place in the true hole, and the markers."""

from __future__ import annotations

import numpy as np

from robot_envs.envs.base import PATH_MARKERS, controller_info
from robot_envs.model.kinematics import pose_error
from robot_envs.tasks.insertion import PHASES

#: The block's outer side (m).
BLOCK_SIDE = 0.1
#: The start: the peg tip this high above the estimated mouth (m).
START_HEIGHT = 0.05


def _yaw_frame(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class PegObservation:
    """The observation, the info of a step and the rendered markers of PegInHoleEnv."""

    # -- observation and info -------------------------------------------------------------------------
    def _goal(self) -> np.ndarray:
        p, yaw = self.hole_true
        if self.task == "press":
            return p + _yaw_frame(yaw) @ np.array([self.strategy_config.press_offset, 0.0, 0.0])
        return p - np.array([0.0, 0.0, 0.9 * self.depth])

    def _observe(self, q, qd):
        qm, qdm = self._measured(q, qd)
        model = self.model
        p, R, J = model.ee_kinematics(qm)
        twist = J @ qdm
        est_p, est_yaw = self.hole_estimate
        Ft = self._frame.T
        e_R = pose_error(p, self._R_hole, p, R)[3:]
        phase = np.zeros(len(PHASES))
        if not self.raw:
            phase[PHASES.index(self._phase)] = 1.0
        gamma = self._gamma
        obs = np.concatenate([Ft @ (p - est_p), Ft @ e_R, Ft @ twist[:3], Ft @ twist[3:], est_p, [np.cos(est_yaw), np.sin(est_yaw)],
                              Ft @ gamma[:3], Ft @ gamma[3:], [est_p[2] - p[2]], phase, qm, qdm,
                              *(() if self.drive_train is None else self.drive_train.measurements(q, qd))]).astype(np.float32)
        self._last_obs = obs
        # The truth, from the plant: the tip's place in the true hole.
        pt, _ = self.plant_model.forward_kinematics(q)
        true_p, true_yaw = self.hole_true
        local = (_yaw_frame(true_yaw) if self.hole_tilt_noise == 0 else self._R_true).T @ (pt - true_p)
        inside = bool(np.all(np.abs(local[:2]) < (self.peg_spec.size + self.clearance) / 2))
        depth = float(-local[2])
        self._succeeded = self.task == "insert" and inside and depth >= 0.9 * self.depth
        info = {"is_success": self._succeeded if self.task == "insert" else bool(abs(-gamma[2] - self.force_setpoint) <= 0.05 * self.force_setpoint),
                "insertion_depth": depth, "distance_to_goal": float(np.linalg.norm(pt - self._goal())),
                "wrench": gamma.copy(), "normal_force": float(-gamma[2])}
        return obs, info

    def _episode_info(self, contact: np.ndarray, penetration: float) -> dict:
        info = {"contact_force": np.asarray(contact, float).copy(), "max_force": self._max_force, "max_impulse_force": self._max_spike,
                "force_limit_exceeded": self._force_exceeded,
                "penetration": float(penetration), "max_penetration": self._max_penetration, "phase": self._phase,
                "hole_error": self.hole_error.copy(), "grasp_error": self.grasp_error.copy(), "grasp_tilt": self.grasp_tilt.copy(),
                "hole_tilt": self.hole_tilt.copy(), "friction": self.friction}
        info.update(controller_info(self.controller))
        return info

    def _desired_pose(self):
        if self.raw:
            return self._setpoint[:3], _yaw_frame(self._setpoint[3]) @ self._R_hole
        return self.strategy.p, self.strategy.R

    def _task_path(self):
        """The estimated hole's axis, from the start height down to 90 % of the depth."""
        est_p, _ = self.hole_estimate
        z = np.linspace(START_HEIGHT, -0.9 * self.depth, PATH_MARKERS // 4)
        return est_p + np.outer(z, [0.0, 0.0, 1.0])

    def _task_extent(self):
        """The hole's axis above the mouth and the block's top face down to 1 cm below it: the peg entering the hole."""
        p, yaw = self.hole_true
        half = BLOCK_SIDE / 2
        corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (0.0, -0.01)])
        return np.vstack([self._task_path()[:len(self._task_path()) // 2 + 1], p + corners @ _yaw_frame(yaw).T])
