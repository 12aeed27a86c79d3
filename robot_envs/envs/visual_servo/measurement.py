"""VisualServo-v0's measurement at a camera frame: the true projections, what is seen (exact visibility or the
detector), the depth estimate and the controller's VisualState (a mixin of VisualServoEnv)."""

from __future__ import annotations

import dataclasses

import numpy as np

from robot_envs.core.control import VisualState
from robot_envs.sim import ray_visibility
from robot_envs.sim.sensor_timing import TimedSensor
from robot_envs.vision import inverse_pose
from robot_envs.vision.detection import detect_points
from robot_envs.vision.pose import pose_from_points
from robot_envs.vision.projection import centred, in_image, project


def rms_pixel_error(pixels: np.ndarray, desired: np.ndarray, seen: np.ndarray) -> float:
    """√(mean over the seen points of ‖p − p*‖²) (px); inf when no point is seen."""
    if not seen.any():
        return float("inf")
    return float(np.sqrt(np.mean(np.sum((pixels[seen] - desired[seen]) ** 2, axis=1))))


class Measurement:
    """The frame's measurement, kept on the env for the observation, the info and the residual's gate."""

    # -- measurement ----------------------------------------------------------------------------------
    def _timed_camera(self, pixels: np.ndarray, visible: np.ndarray):
        """(pixels, visible) through the camera's timing (sensor_timing["camera"]): one tick per camera frame; noise and
        bias on the pixels only; a point missing in the delayed sample is missing (NaN)."""
        n = len(visible)
        value = np.r_[np.nan_to_num(pixels, nan=0.0).ravel(), visible.astype(float)]
        sensor = self._camera_sensor
        if sensor.reading is None:
            t = sensor.timing
            per_channel = {name: np.r_[np.broadcast_to(np.asarray(getattr(t, name), float), (2 * n,)), np.zeros(n)]
                           for name in ("noise_std", "bias_std", "drift_std")}
            self._camera_sensor = sensor = TimedSensor(dataclasses.replace(t, **{k: tuple(v) for k, v in per_channel.items()}))
            reading = sensor.reset(value, self.np_random, self.control_dt, self._step_count)
        else:
            reading = sensor.read(value, self._step_count)
        seen = reading[2 * n:] > 0.5
        return np.where(seen[:, None], reading[: 2 * n].reshape(n, 2), np.nan), seen

    def _camera_points(self, T_ct: np.ndarray) -> np.ndarray:
        return self.points @ T_ct[:3, :3].T + T_ct[:3, 3]

    def _measure(self) -> None:
        """The frame's measurement: true projections, what is seen (exact visibility or the detector), the depth
        estimate, and the controller's VisualState."""
        q = qd = q_true = np.zeros(0)
        if self.robot is not None:
            q, qd = q_true, _ = self.robot.state()
            if self.drive_train is not None:  # drive train (issue 21): the joints' sensors are the motor encoders
                q, qd = self.drive_train.encoders(q, qd)
            T_wc, T_wt = self._world_poses(q_true)
            self._T_tc = inverse_pose(T_wt) @ T_wc
        else:
            T_wc, T_wt = self._world_poses(None, self._T_tc)
        T_ct = inverse_pose(self._T_tc)
        P = self._camera_points(T_ct)
        self._true_depth = P[:, 2].copy()
        self._true_pixels = project(P, self.intrinsics)
        seen = (P[:, 2] > 0.01) & in_image(self._true_pixels, self.intrinsics) & (self._T_tc[2, 3] > 0)
        if self.robot is not None and seen.any():
            points_w = self.points @ T_wt[:3, :3].T + T_wt[:3, 3]
            seen &= ray_visibility(self.world, T_wc[:3, 3], points_w)
        self._image = None if self.scene is None else self._camera_image(T_wc, T_wt, q_true)
        if self.features == "exact":
            pixels = np.where(seen[:, None], self._true_pixels, np.nan)
            visible = seen
        else:
            pixels, visible, _ = detect_points(self._image, self.colours)
        if self._camera_sensor is not None:
            pixels, visible = self._timed_camera(pixels, visible)
        self._pixels, self._visible = pixels, visible
        if self.depth_mode == "true":
            self._depth_estimate = self._true_depth.copy()
        elif self.depth_mode == "estimated" and visible.sum() >= 3:
            T_hat, ok = pose_from_points(pixels, self.points, self.believed_intrinsics)
            if ok:
                self._depth_estimate = self._camera_points(T_hat)[:, 2]
        J_c = np.zeros((6, 0))
        if self.robot is not None:
            J_c = self._camera_jacobian(q)
        self._state = VisualState(centred(pixels, self.believed_intrinsics), pixels, visible.copy(), self._depth_estimate.copy(),
                                  q, qd, J_c, self._step_count * self.control_dt)
        self._update_hold(rms_pixel_error(self._true_pixels, self._desired_pixels, visible), int(visible.sum()))
