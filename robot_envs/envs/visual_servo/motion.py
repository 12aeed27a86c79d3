"""VisualServo-v0's motion over a camera frame: the command with its residual, saturation, and the arm driven by it
(servo: J_c⁺ at every physics step; look-and-move: IK of the frame's pose set-point) under the inner joint loop (a
mixin of VisualServoEnv)."""

from __future__ import annotations

import numpy as np

from robot_envs.envs.base import diverged
from robot_envs.envs.visual_servo.geometry import twist_exp
from robot_envs.envs.visual_servo.measurement import rms_pixel_error

#: The inner joint loop: τ = B(q)(K_P(q_r − q) + K_D(q̇_r − q̇)) + n(q, q̇), K_P = ω², K_D = 2ω (rad/s), with q_r held
#: within TRACKING_GAP rad of q (anti-windup where the arm cannot follow). On a drive train the servo's model has the
#: rotors: τ = (B(q) + n²J_m)(K_P(q_r − q) + K_D(q̇_r − q̇)) + n(q, q̇) + n²D_m q̇, q the motor encoders q_m/n.
INNER_OMEGA = 20.0
TRACKING_GAP = 0.05
#: Damping of the camera Jacobian's pseudo-inverse J_c⁺ = J_cᵀ(J_c J_cᵀ + δ²I)⁻¹ (negligible away from singularities).
PINV_DAMPING = 1e-3
#: δ²I of J_c⁺, built once.
_PINV_DAMPING_I = PINV_DAMPING**2 * np.eye(6)
#: Look-and-move: inverse-kinematics iterations per camera frame.
IK_ITERATIONS = 30


def saturate(command: np.ndarray, v_max: float, w_max: float) -> np.ndarray:
    """The twist scaled uniformly (its direction kept) so that ‖v‖ ≤ v_max and ‖ω‖ ≤ w_max."""
    scale = max(np.linalg.norm(command[:3]) / v_max, np.linalg.norm(command[3:]) / w_max, 1.0)
    return command / scale


class Motion:
    """The command of a frame and the arm's motion under it."""

    def _residual_command(self, ctrl, action: np.ndarray) -> np.ndarray:
        """The controller's command with the residual of `action` (none for a zero action): a · s · gate times the
        bounds ("absolute") or times u_b, the baseline's twist this frame, component by component ("relative")."""
        if not action.any():
            return np.asarray(ctrl(self._state, self.reference, None), dtype=float)
        size = action * (self.residual_scale * self._gate())
        if self.residual_mode == "absolute":
            return np.asarray(ctrl(self._state, self.reference, size * self._twist_scale), dtype=float)
        base = np.asarray(ctrl(self._state, self.reference, None), dtype=float)
        if self.command_space == "camera_twist":  # the residual is added to the twist: no second call
            return base + size * base
        return np.asarray(ctrl(self._state, self.reference, size * (self._state.camera_jacobian @ base)), dtype=float)

    def _gate(self) -> float:
        """min(1, ê/g) of `residual_gate` g, ê the RMS pixel error of the points the camera sees now (1 with no gate
        or no point seen)."""
        if not self.residual_gate or not self._visible.any():
            return 1.0
        return min(1.0, rms_pixel_error(self._pixels, self._desired_pixels, self._visible) / self.residual_gate)

    def _move_arm(self, command: np.ndarray, space: str) -> bool:
        """One camera frame of the arm under the command: the joint reference from the twist (servo: J_c⁺ at every
        physics step; look-and-move: IK of the frame's pose set-point) or the joint velocity, tracked by the inner
        computed-torque loop. Returns whether the arm diverged."""
        model, robot, dt, drive = self.model, self.robot, self.physics_dt, self.drive_train
        state, apply, physics_step = robot.state, robot.apply_torque, self.world.step
        if drive is not None:  # drive train (issue 21): the servo measures the motor encoders and knows its rotors
            def state():
                return drive.encoders(*robot.state())
            armature, friction = drive.armature, drive.reflected_friction
        lower, upper = model.lower, model.upper
        limit_gradient = self._limit_gradient
        minimum, maximum, inv, gap = np.minimum, np.maximum, np.linalg.inv, TRACKING_GAP
        ramp = None
        if space == "joint_velocity":
            ramp = command
        elif self.actuation == "look_and_move":
            q, _ = state()
            T_tc_hat = self._believed_camera_pose(q)
            T_goal = self._ee_target(T_tc_hat @ twist_exp(command * self.control_dt), believed=True)
            q_set, _ = self._inverse_kinematics(T_goal, self._q_r, tolerance=1e-9, iterations=IK_ITERATIONS)
            ramp = (q_set - self._q_r) / self.control_dt
        q_r, qd_prev = self._q_r, self._qd_r
        for _ in range(self.frame_skip):
            q, qd = state()
            if ramp is not None:
                qd_r = ramp
            else:
                J_c = self._camera_jacobian(q)
                pinv = J_c.T @ inv(J_c @ J_c.T + _PINV_DAMPING_I)
                qd_0 = self.k0 * limit_gradient(q)
                qd_r = pinv @ command + qd_0 - pinv @ (J_c @ qd_0)
                qd_r = qd_r / max(1.0, float(np.max(np.abs(qd_r) / self._vmax_joint)))
            # np.clip's value, by the two ufuncs it calls (without its Python-level wrapper, twice per physics step).
            q_r = minimum(maximum(minimum(maximum(q_r + qd_r * dt, q - gap), q + gap), lower), upper)
            qdd_r = self._kp * (q_r - q) + self._kd * (qd_r - qd)
            tau = model.inverse_dynamics(q, qd, qdd_r)
            if drive is not None:
                tau = tau + armature * qdd_r + friction * qd
            apply(tau)
            physics_step()
            qd_prev = qd_r
        self._q_r, self._qd_r = q_r, qd_prev
        return diverged(*robot.state(), self._vel_bound)
