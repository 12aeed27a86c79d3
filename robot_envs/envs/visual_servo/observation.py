"""VisualServo-v0's observation and info of a camera frame (a mixin of VisualServoEnv; the tables are the env's
docstring)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robot_envs.envs.base import controller_info
from robot_envs.envs.visual_servo.measurement import rms_pixel_error
from robot_envs.vision import inverse_pose, pose_vector


class Observation:
    """The observation vector (or dict with obs_image) and the info of the env's current frame."""

    def _observe(self):
        lam = self.believed_intrinsics.focal_length
        s = np.nan_to_num(self._state.features / lam, nan=0.0).ravel()
        parts = [s, self.reference.features.ravel() / lam, self._visible.astype(float), self._depth_estimate]
        if self.robot is not None:
            parts += [self._state.q, self._state.qd]
        if self.obs_previous:
            parts.append(s if self._previous_features is None else self._previous_features)
            self._previous_features = s
        if self.drive_train is not None:  # drive train (issue 21): the motor-side block
            parts += self.drive_train.measurements(*self.robot.state())
        state = np.concatenate(parts).astype(np.float32)
        if self.obs_image:
            return {"image": self._image.copy(), "state": state}
        return state

    def _info(self) -> dict:
        visible = self._visible
        n_visible = int(visible.sum())
        rms = rms_pixel_error(self._true_pixels, self._desired_pixels, visible)
        T_err = inverse_pose(self._desired) @ self._T_tc
        pose_error = np.array([np.linalg.norm(T_err[:3, 3]), np.linalg.norm(pin.log3(T_err[:3, :3]))])
        info = {"feature_error_px": rms, "n_visible": n_visible, "features_lost": self.n_points - n_visible,
                "all_features_lost": n_visible == 0, "is_success": self._hold >= self.success_frames,
                "camera_pose_error": pose_error, "min_depth": float(self._true_depth.min()),
                "max_depth": float(self._true_depth.max()), "pixels": self._pixels.copy(),
                "true_pixels": self._true_pixels.copy(), "desired_pixels": self._desired_pixels.copy(),
                "camera_pose": pose_vector(self._T_tc), "camera_twist": self._twist.copy(),
                "calibration": {key: np.array(value) for key, value in self._calibration.items()}, "start_draws": self._start_draws,
                "target_velocity": self._target_velocity.copy(),
                "time": self._step_count * self.control_dt, "unstable": self._unstable}
        info.update(controller_info(self.controller))
        return info
