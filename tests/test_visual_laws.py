"""The visual-servoing laws (baselines.visual), one call at a time against each law written out here in numpy with the
notes' interaction matrix L(λ, x, y, Z) typed below (not the module's), and in closed loop on a kinematic camera:
IBVS's exponential decay, PBVS's straight lines.

Every one-call case has a miscalibrated-looking setup — a focal length ≠ 128 px, an off-centre principal point, a
depth estimate ≠ the true depth, a point missing, a residual ≠ 0 — so a wrong sign, a gain off by a factor, L at the
wrong features, the mean without its ½ or a frame mix-up changes the command by far more than the tolerance. No
simulator.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

import baselines
from baselines.visual import adaptive_gain
from robot_envs.core.control import VISUAL_CONTROLLERS, VisualModel, VisualReference, VisualState, make_controller
from robot_envs.vision import Intrinsics

INTRINSICS = Intrinsics(150.0, (70.0, 58.0), 160, 120)
LAM = INTRINSICS.focal_length
SIZE = 0.15
ATOL = 1e-9


# -- the notes' quantities, written out --------------------------------------------------------------------
def L_notes(lam, x, y, Z):
    """The notes' interaction matrix (§7.2.3)."""
    return np.array([[-lam / Z, 0.0, x / Z, x * y / lam, -(lam * lam + x * x) / lam, y],
                     [0.0, -lam / Z, y / Z, (lam * lam + y * y) / lam, -x * y / lam, -x]])


def L_stacked(lam, xy, Z):
    return np.vstack([L_notes(lam, x, y, z) for (x, y), z in zip(xy, Z)])


def target_points(n):
    """The spec's target: the square's corners for 4, else n points on their circle from 225°, counter-clockwise."""
    if n == 4:
        h = SIZE / 2
        return np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    angle = np.deg2rad(225.0) + 2 * np.pi * np.arange(n) / n
    r = SIZE / np.sqrt(2)
    return np.column_stack([r * np.cos(angle), r * np.sin(angle), np.zeros(n)])


def pose(t, rotvec):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


#: ᶜ*T_t: the camera 0.5 m in front of the target's face, x_c = x_t, y_c = −y_t, z_c = −z_t.
T_CD_T = np.linalg.inv(pose([0.0, 0.0, 0.5], [np.pi, 0.0, 0.0]))


def camera_points(T_ct, points_t):
    """ᶜP = R P + t; its centred image coordinates (x, y) = λ(X, Y)/Z and depth Z."""
    P = points_t @ T_ct[:3, :3].T + T_ct[:3, 3]
    return LAM * P[:, :2] / P[:, 2:], P[:, 2]


def scene(n=5, offset=([0.04, -0.03, 0.08], [0.15, -0.1, 0.5]), visible=None, depth_error=None, seed=0):
    """(model, state, reference): the camera displaced from its goal by ᶜ*T_c = (t, θu), features centred with ĉ."""
    pts = target_points(n)
    T_ct = np.linalg.inv(pose(*offset)) @ T_CD_T  # ᶜT_t = (ᶜ*T_c)⁻¹ ᶜ*T_t
    xy, Z = camera_points(T_ct, pts)
    xy_d, Z_d = camera_points(T_CD_T, pts)
    vis = np.ones(n, bool) if visible is None else np.asarray(visible, bool)
    rng = np.random.default_rng(seed)
    Z_hat = Z * (1 + (rng.uniform(-0.2, 0.2, n) if depth_error is None else depth_error))
    features = np.where(vis[:, None], xy, np.nan)
    pixels = features + np.asarray(INTRINSICS.principal_point)
    state = VisualState(features, pixels, vis, np.where(vis, Z_hat, np.nan), np.zeros(0), np.zeros(0),
                        np.zeros((6, 0)), 0.0)
    return VisualModel(INTRINSICS, pts), state, VisualReference(xy_d, Z_d, T_CD_T), T_ct


def check(got, expected, wrong, atol=ATOL):
    np.testing.assert_allclose(got, expected, rtol=0, atol=atol)
    for name, value in wrong.items():
        margin = np.abs(value - expected).max()
        assert margin > 1e3 * atol, f"the test cannot tell the law from '{name}' (differ by {margin:.3g})"


RESIDUAL = np.array([0.01, -0.02, 0.03, -0.04, 0.05, -0.06])


# -- the adaptive gain -------------------------------------------------------------------------------------
def test_adaptive_gain_end_values_and_slope():
    l0, linf, slope = 4.0, 0.4, 0.25
    assert adaptive_gain(0.0, l0, linf, slope) == pytest.approx(l0, abs=1e-12)
    assert adaptive_gain(1e4, l0, linf, slope) == pytest.approx(linf, abs=1e-12)
    h = 1e-6
    assert (adaptive_gain(h, l0, linf, slope) - l0) / h == pytest.approx(-slope, rel=1e-5)
    # (λ₀ − λ∞)e^(−λ̇₀x/(λ₀ − λ∞)) + λ∞ at 20 px, written out
    assert adaptive_gain(20.0, l0, linf, slope) == pytest.approx(3.6 * np.exp(-0.25 * 20 / 3.6) + 0.4, rel=1e-12)
    assert adaptive_gain(7.0, 1.5, 1.5, slope) == 1.5


# -- IBVS: one call ----------------------------------------------------------------------------------------
IBVS_LAWS = {"ibvs": "current", "ibvs_desired": "desired", "ibvs_mean": "mean"}


@pytest.mark.parametrize("name", list(IBVS_LAWS))
@pytest.mark.parametrize("adaptive", [False, True])
def test_ibvs_one_call(name, adaptive):
    visible = [True, True, False, True, True]
    model, state, ref, T_ct = scene(visible=visible)
    gains = dict(adaptive=True, gain_zero=3.0, gain_inf=0.5, gain_slope=0.05) if adaptive else dict(gain=1.7)
    ctrl = make_controller(name, model, 0.04, registry=VISUAL_CONTROLLERS, **gains)
    v = ctrl(state, ref, RESIDUAL)

    vis = np.array(visible)
    s, sd = state.features[vis], ref.features[vis]
    e = (s - sd).ravel()
    lam = 2.5 * np.exp(-0.05 * np.abs(e).max() / 2.5) + 0.5 if adaptive else 1.7
    L_current = L_stacked(LAM, s, state.depth[vis])
    L_desired = L_stacked(LAM, sd, ref.depth[vis])
    L_hat = {"current": L_current, "desired": L_desired, "mean": 0.5 * (L_current + L_desired)}[IBVS_LAWS[name]]
    expected = -lam * np.linalg.pinv(L_hat) @ e + RESIDUAL
    others = {k: -lam * np.linalg.pinv(L) @ e + RESIDUAL for k, L in
              {"L at the current features": L_current, "L at the desired features": L_desired,
               "the mean": 0.5 * (L_current + L_desired), "the mean without ½": L_current + L_desired}.items()}
    wrong = {k: w for k, w in others.items() if not np.allclose(w, expected, atol=1e-12)}
    assert len(wrong) == 3
    wrong.update({"sign": lam * np.linalg.pinv(L_hat) @ e + RESIDUAL, "gain × 0.1": 0.1 * (expected - RESIDUAL) + RESIDUAL,
                  "no residual": expected - RESIDUAL})
    if name != "ibvs_desired":
        L_true = L_stacked(LAM, s, camera_points(T_ct, model.target_points)[1][vis])
        L_true = L_true if name == "ibvs" else 0.5 * (L_true + L_desired)
        wrong["the true depth, not the estimate"] = -lam * np.linalg.pinv(L_true) @ e + RESIDUAL
    check(v, expected, wrong)
    d = ctrl.diagnostics
    assert d["gain"] == pytest.approx(lam, rel=1e-12) and d["visible"] == 4
    assert d["error_inf"] == pytest.approx(np.abs(e).max(), rel=1e-12)
    assert d["error_rms"] == pytest.approx(np.sqrt(np.mean(np.sum((s - sd) ** 2, axis=1))), rel=1e-12)


def test_ibvs_acts_on_two_points_and_holds_on_none():
    model, state, ref, _ = scene(visible=[False, True, False, True, False])
    ctrl = baselines.make("ibvs", model, 0.04, gain=0.8)
    v = ctrl(state, ref)
    s, sd, Z = state.features[[1, 3]], ref.features[[1, 3]], state.depth[[1, 3]]
    e = (s - sd).ravel()
    L = L_stacked(LAM, s, Z)
    check(v, -0.8 * np.linalg.pinv(L) @ e, {"sign": 0.8 * np.linalg.pinv(L) @ e})
    np.testing.assert_allclose(L @ v, -0.8 * e, atol=1e-9)  # 4 × 6, full row rank: what is seen decays at λ
    _, none, _, _ = scene(visible=[False] * 5)
    for name in VISUAL_CONTROLLERS:
        if name == "ibvs_joint":
            continue
        c = baselines.make(name, model, 0.04)
        np.testing.assert_array_equal(c(none, ref), np.zeros(6))
        np.testing.assert_array_equal(c(none, ref, RESIDUAL), RESIDUAL)
        assert c.diagnostics["visible"] == 0


# -- IBVS: closed loop on a kinematic camera ---------------------------------------------------------------
def _fly(ctrl, n_points, offset, seconds, h, pbvs=False):
    """Integrate a free camera under the law (zero-order hold over h): ᵗT_c ← ᵗT_c exp(h[v; ω]). Returns the
    features' errors e(t) (steps × 2n) and the poses ᶜT_t."""
    model, _, ref, T_ct = scene(n=n_points, offset=offset, depth_error=np.zeros(n_points))
    T_tc = np.linalg.inv(T_ct)
    errors, poses = [], []
    for _ in range(int(round(seconds / h)) + 1):
        T_ct = np.linalg.inv(T_tc)
        xy, Z = camera_points(T_ct, model.target_points)
        assert np.all(Z > 0.05)
        state = VisualState(xy, xy + np.asarray(INTRINSICS.principal_point), np.ones(n_points, bool), Z,
                            np.zeros(0), np.zeros(0), np.zeros((6, 0)), 0.0)
        errors.append((xy - ref.features).ravel())
        poses.append(T_ct)
        twist = ctrl(state, ref)
        T_tc = T_tc @ pin.exp6(pin.Motion(twist * h)).homogeneous
    return np.array(errors), np.array(poses), ref


def test_ibvs_error_decays_exponentially_on_each_feature():
    """Three points (L is 6 × 6) and the true L: ė = −λe exactly, so every feature's error is e(0)e^(−λt) — straight
    lines in the image — while ibvs_desired (L* ≠ L off the goal) strays from it by far more."""
    offset = ([0.05, -0.04, 0.1], [0.1, -0.15, 0.6])
    h, lam = 2e-3, 1.5
    model = scene(n=3)[0]
    e, _, _ = _fly(baselines.make("ibvs", model, h, gain=lam), 3, offset, 1.0, h)
    t = h * np.arange(len(e))
    exact = e[0] * np.exp(-lam * t)[:, None]
    deviation = np.abs(e - exact).max() / np.abs(e[0]).max()
    assert deviation < 1e-3, deviation  # measured 4.9e-4: the zero-order hold, (1 − λh)^k against e^(−λt)
    e_desired, _, _ = _fly(baselines.make("ibvs_desired", model, h, gain=lam), 3, offset, 1.0, h)
    assert np.abs(e_desired - exact).max() / np.abs(e[0]).max() > 100 * deviation  # measured 0.18


def test_ibvs_retreats_on_a_large_rotation_about_the_optical_axis_and_the_mean_does_not():
    """The classic failure of L at the current features: a 170° rotation about the optical axis makes IBVS back away
    along it (the features go straight through the image's centre), while the mean ½(L + L*) rotates in place."""
    offset = ([0.0, 0.0, 0.0], [0.0, 0.0, np.deg2rad(170.0)])
    model = scene(n=4)[0]
    depth = {}
    for name in ("ibvs", "ibvs_mean"):
        e, poses, _ = _fly(baselines.make(name, model, 0.01, gain=1.0), 4, offset, 10.0, 0.01)
        assert np.abs(e[-1]).max() < 0.01  # both converge: measured 2.1e-3, 1.9e-3 px
        depth[name] = poses[:, 2, 3].max()
    assert depth["ibvs"] > 3.0  # measured 6.0 m, from 0.5
    assert depth["ibvs_mean"] < 0.5 + 1e-6


# -- IBVSJoint ---------------------------------------------------------------------------------------------
def _arm_case(n_joints=7, seed=3):
    rng = np.random.default_rng(seed)
    lower = -rng.uniform(1.5, 3.0, n_joints)
    upper = rng.uniform(0.5, 3.0, n_joints)
    q = lower + rng.uniform(0.1, 0.9, n_joints) * (upper - lower)
    J_c = rng.normal(size=(6, n_joints))
    return lower, upper, q, J_c


@pytest.mark.parametrize("interaction", ["current", "desired", "mean"])
def test_ibvs_joint_one_call(interaction):
    lower, upper, q, J_c = _arm_case()
    model, state, ref, _ = scene(visible=[True, False, True, True, True])
    model = model._replace(joint_lower=lower, joint_upper=upper)
    state = state._replace(q=q, qd=np.zeros(7), camera_jacobian=J_c)
    lam, k0 = 1.3, 7.0
    ctrl = baselines.make("ibvs_joint", model, 0.04, gain=lam, k0=k0, interaction=interaction)
    qd = ctrl(state, ref, RESIDUAL)
    assert ctrl.command_space == "joint_velocity"

    vis = state.visible
    s, sd = state.features[vis], ref.features[vis]
    e = (s - sd).ravel()
    L_current, L_desired = L_stacked(LAM, s, state.depth[vis]), L_stacked(LAM, sd, ref.depth[vis])
    L_hat = {"current": L_current, "desired": L_desired, "mean": 0.5 * (L_current + L_desired)}[interaction]
    # L̂ has full column rank and J_c full row rank: (L̂J_c)⁺ = J_c⁺L̂⁺ and I − J_I⁺J_I = I − J_c⁺J_c
    J_c_pinv = J_c.T @ np.linalg.inv(J_c @ J_c.T)
    null = np.eye(7) - J_c_pinv @ J_c
    mid, span = 0.5 * (lower + upper), upper - lower
    grad_w = -(q - mid) / (span * span * 7)  # w = −1/(2n) Σ((q − q̄)/(q_M − q_m))²
    task = J_c_pinv @ np.linalg.pinv(L_hat) @ (lam * -e)
    expected = task + null @ (k0 * grad_w) + J_c_pinv @ RESIDUAL
    check(qd, expected, {"sign": -task + null @ (k0 * grad_w) + J_c_pinv @ RESIDUAL,
                         "gain × 0.1": 0.1 * task + null @ (k0 * grad_w) + J_c_pinv @ RESIDUAL,
                         "no null-space term": task + J_c_pinv @ RESIDUAL,
                         "q̇₀ unprojected": task + k0 * grad_w + J_c_pinv @ RESIDUAL,
                         "q̇₀ descending w": task - null @ (k0 * grad_w) + J_c_pinv @ RESIDUAL}, atol=1e-10)
    # the camera moves as IBVS says; the joint-limit term is the arm's self-motion
    np.testing.assert_allclose(J_c @ qd, -lam * np.linalg.pinv(L_hat) @ e + RESIDUAL, atol=1e-10)
    assert ctrl.diagnostics["null_space_speed"] == pytest.approx(np.linalg.norm(null @ (k0 * grad_w)), rel=1e-8)


def test_ibvs_joint_holds_without_features_and_needs_an_arm():
    lower, upper, q, J_c = _arm_case()
    model, state, ref, _ = scene(visible=[False] * 5)
    ctrl = baselines.make("ibvs_joint", model._replace(joint_lower=lower, joint_upper=upper), 0.04)
    state = state._replace(q=q, qd=np.zeros(7), camera_jacobian=J_c)
    np.testing.assert_array_equal(ctrl(state, ref), np.zeros(7))
    np.testing.assert_allclose(J_c @ ctrl(state, ref, RESIDUAL), RESIDUAL, atol=1e-12)
    with pytest.raises(ValueError, match="needs an arm"):
        baselines.make("ibvs_joint", model, 0.04)


# -- PBVS --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_points", [4, 3, 6])
@pytest.mark.parametrize("variant", ["camera", "target"])
def test_pbvs_one_call_on_exact_points(variant, n_points):
    visible = [True] * n_points
    if n_points == 6:
        visible[2] = False
    model, state, ref, T_ct = scene(n=n_points, visible=visible)
    lam = 0.9
    ctrl = baselines.make("pbvs", model, 0.04, gain=lam, variant=variant)
    twist = ctrl(state, ref, RESIDUAL)

    T_cdc = T_CD_T @ np.linalg.inv(T_ct)  # ᶜ*T_c = ᶜ*T_t (ᶜT_t)⁻¹
    R, t = T_cdc[:3, :3], T_cdc[:3, 3]
    theta_u = Rotation.from_matrix(R).as_rotvec()
    t_ct, t_cdt = T_ct[:3, 3], T_CD_T[:3, 3]
    v = -lam * R.T @ t if variant == "camera" else -lam * ((t_cdt - t_ct) + np.cross(t_ct, theta_u))
    expected = np.concatenate([v, -lam * theta_u]) + RESIDUAL
    wrong = {"sign": 2 * RESIDUAL - expected, "gain × 0.1": 0.1 * (expected - RESIDUAL) + RESIDUAL,
             "the other variant": np.concatenate([-lam * R.T @ t if variant == "target" else
                                                  -lam * ((t_cdt - t_ct) + np.cross(t_ct, theta_u)), -lam * theta_u]) + RESIDUAL}
    if variant == "camera":
        wrong["without Rᵀ"] = np.concatenate([-lam * t, -lam * theta_u]) + RESIDUAL
    else:
        wrong["without [t]×θu"] = np.concatenate([-lam * (t_cdt - t_ct), -lam * theta_u]) + RESIDUAL
    # PnP on exact points: 1e-14 (IPPE, SQPnP); Levenberg–Marquardt from the guess for 3 points stops at 1.9e-7
    atol = 1e-6 if n_points == 3 else 1e-9
    check(twist, expected, wrong, atol=atol)
    d = ctrl.diagnostics
    assert d["pose_ok"] and d["translation_error"] == pytest.approx(np.linalg.norm(t), rel=1e-6)
    assert d["rotation_error"] == pytest.approx(np.linalg.norm(theta_u), rel=1e-6)
    # what the law promises, from its output: ᶜ*ṫ_c = ᶜ*R_c v = −λ ᶜ*t_c ("camera");
    # ᶜṫ_t = −v − ω × ᶜt_t = −λ(ᶜt_t − ᶜ*t_t) ("target")
    v, w = twist[:3] - RESIDUAL[:3], twist[3:] - RESIDUAL[3:]
    if variant == "camera":
        np.testing.assert_allclose(R @ v, -lam * t, atol=atol)
    else:
        np.testing.assert_allclose(-v - np.cross(w, t_ct), -lam * (t_ct - t_cdt), atol=atol)


def test_pbvs_three_points_keep_their_pose_from_frame_to_frame():
    """Three points have up to four P3P poses: walking out to a start where LM from the desired pose finds a wrong one
    (0.19 off), the law keeps the right one by starting each frame from the last; reset forgets it."""
    t, r = np.array([0.08, -0.06, 0.12]), np.array([0.1, -0.15, 0.9])
    model = scene(n=3)[0]
    ctrl = baselines.make("pbvs", model, 0.04)
    for f in np.linspace(0.1, 1.0, 10):
        _, state, ref, T_ct = scene(n=3, offset=(f * t, f * r))
        ctrl(state, ref)
        assert np.abs(ctrl.pose - T_ct).max() < 1e-5  # measured ≤ 1.3e-6
    ctrl.reset()
    assert ctrl.pose is None
    ctrl(state, ref)
    assert np.abs(ctrl.pose - T_ct).max() > 0.1


def test_pbvs_holds_without_a_pose():
    model, state, ref, _ = scene(visible=[True, False, False, True, False])
    ctrl = baselines.make("pbvs", model, 0.04)
    np.testing.assert_array_equal(ctrl(state, ref), np.zeros(6))
    assert ctrl.diagnostics["pose_ok"] is False
    np.testing.assert_array_equal(ctrl(state, ref, RESIDUAL), RESIDUAL)


@pytest.mark.parametrize("n_points, offset", [(4, ([0.08, -0.06, 0.12], [0.2, -0.25, 0.9])),
                                               (3, ([0.05, -0.04, 0.1], [0.1, -0.15, 0.6]))])
@pytest.mark.parametrize("variant", ["camera", "target"])
def test_pbvs_straight_lines_in_closed_loop(variant, n_points, offset):
    """'camera': the camera's centre goes straight to its goal (ᶜ*t_c(t) on the segment to 0); 'target': the target's
    origin goes straight in the camera frame (ᶜt_t(t) on the segment to ᶜ*t_t). Both converge at λ. With 3 points
    from a start where SQPnP picks a wrong P3P solution (0.69 off), the desired pose as the first guess and then the
    last pose found keep the right one."""
    h, lam = 0.01, 1.0
    model = scene(n=n_points)[0]
    _, poses, _ = _fly(baselines.make("pbvs", model, h, gain=lam, variant=variant), n_points, offset, 2.0, h)
    if variant == "camera":
        path = np.array([(T_CD_T @ np.linalg.inv(T))[:3, 3] for T in poses])
        goal = np.zeros(3)
    else:
        path = poses[:, :3, 3]
        goal = T_CD_T[:3, 3]
    chord = (path[0] - goal) / np.linalg.norm(path[0] - goal)
    rel = path - goal
    off_line = np.linalg.norm(rel - np.outer(rel @ chord, chord), axis=1).max() / np.linalg.norm(path[0] - goal)
    assert off_line < 2e-3, off_line  # measured 4.4e-4 (camera), 9.1e-4 (target); the other variant 0.09, 0.12
    remaining = np.linalg.norm(path[-1] - goal) / np.linalg.norm(path[0] - goal)
    assert remaining == pytest.approx((1 - lam * h) ** (len(path) - 1), rel=1e-4)  # measured 4e-6


# -- construction ------------------------------------------------------------------------------------------
def test_registry_builds_every_law_with_its_command_space():
    lower, upper, _, _ = _arm_case()
    model = scene()[0]._replace(joint_lower=lower, joint_upper=upper)
    for name in VISUAL_CONTROLLERS:
        ctrl = baselines.make(name, model, 0.04)
        assert ctrl.command_space == ("joint_velocity" if name == "ibvs_joint" else "camera_twist")
        assert isinstance(ctrl.diagnostics, dict)


@pytest.mark.parametrize("gains, message", [
    (dict(not_a_gain=1.0), "not_a_gain"),
    (dict(gain=0.0), "gain must be > 0"),
    (dict(gain=30.0), "gain times dt"),
    (dict(adaptive=True, gain_zero=0.3, gain_inf=0.4), "gain_zero >= gain_inf"),
    (dict(adaptive=True, gain_slope=-1.0), "gain_slope >= 0"),
    (dict(adaptive=True, gain_zero=40.0), "gain times dt"),
])
def test_bad_gains_are_named(gains, message):
    with pytest.raises(ValueError, match=message):
        baselines.make("ibvs", scene()[0], 0.04, **gains)


def test_bad_options_are_named():
    lower, upper, _, _ = _arm_case()
    model = scene()[0]
    with pytest.raises(ValueError, match="choose one of: current, desired, mean"):
        baselines.make("ibvs_joint", model._replace(joint_lower=lower, joint_upper=upper), 0.04, interaction="middle")
    with pytest.raises(ValueError, match="choose one of: camera, target"):
        baselines.make("pbvs", model, 0.04, variant="world")
    with pytest.raises(ValueError, match="dt must be > 0"):
        baselines.make("pbvs", model, 0.0)


def test_the_default_gain_is_10_per_second_capped_at_0_4_per_frame():
    from baselines.visual import IBVSMean
    from robot_envs.core.control import VisualModel
    from robot_envs.vision import Intrinsics
    model = VisualModel(Intrinsics(), np.zeros((4, 3)))
    assert IBVSMean(model, 0.04).gain_at(50.0) == pytest.approx(10.0, rel=1e-12)  # min(10, 0.4/0.04): computed, not copied
    assert IBVSMean(model, 0.1).gain_at(50.0) == pytest.approx(4.0)
    assert IBVSMean(model, 0.1, gain=2.0).gain_at(50.0) == 2.0
    with pytest.raises(ValueError, match="gain times dt must be < 1"):
        IBVSMean(model, 0.1, gain=10.0)


# -- gaps found by scripts/mutation.sh visual (mutants that survived the tests above) ------------------------------
def test_ibvs_joint_needs_both_joint_bounds_and_checks_k0_at_its_bound():
    lower, upper, q, J_c = _arm_case()
    model = scene()[0]
    message = (r"ibvs_joint needs an arm \(VisualModel.joint_lower/joint_upper\); the free camera has none: use ibvs, "
               r"ibvs_desired or ibvs_mean")
    for bounds in ({"joint_lower": lower}, {"joint_upper": upper}):
        with pytest.raises(ValueError, match=message):
            baselines.make("ibvs_joint", model._replace(**bounds), 0.04)
    arm = model._replace(joint_lower=lower, joint_upper=upper)
    with pytest.raises(ValueError, match="k0 must be >= 0, got -1.0"):
        baselines.make("ibvs_joint", arm, 0.04, k0=-1.0)
    for k0 in (0.0, 0.5):
        assert baselines.make("ibvs_joint", arm, 0.04, k0=k0).gains.k0 == k0


def test_ibvs_joint_cuts_a_numerically_zero_singular_value_of_the_image_jacobian():
    """J_I⁺ with rcond = 1e-10: a singular value of J_I below 1e-10 σ_max is treated as zero (numpy's default,
    1e-15, would invert it and blow q̇ up along it). J_c is built with a singular value 1e-12 of the others."""
    lower, upper, q, J_c = _arm_case()
    U, _, Vt = np.linalg.svd(J_c)
    J_c = U @ np.diag([1.0, 0.9, 0.8, 0.7, 0.6, 1e-12]) @ Vt[:6]
    model, state, ref, _ = scene()
    state = state._replace(q=q, qd=np.zeros(7), camera_jacobian=J_c)
    ctrl = baselines.make("ibvs_joint", model._replace(joint_lower=lower, joint_upper=upper), 0.04, gain=1.3, k0=0.0)
    qd = ctrl(state, ref)
    e = (state.features - ref.features).ravel()
    J_I = L_stacked(LAM, state.features, state.depth) @ J_c
    u, sv, vt = np.linalg.svd(J_I, full_matrices=False)
    keep = sv > 1e-10 * sv[0]
    assert keep.sum() == 5  # the tiny one is cut
    expected = vt[keep].T @ ((u[:, keep].T @ (-1.3 * e)) / sv[keep])
    np.testing.assert_allclose(qd, expected, atol=1e-9)
    assert np.abs(np.linalg.pinv(J_I) @ (-1.3 * e)).max() > 1e3 * np.abs(expected).max()  # what no cut would give


def test_adaptive_gain_bounds_are_inclusive_where_documented():
    """gain_zero ≥ gain_inf > 0 and gain_slope ≥ 0: λ₀ = λ∞ (a constant) and λ̇₀ = 0 are allowed, λ∞ = 0 is not."""
    model = scene()[0]
    ctrl = baselines.make("ibvs", model, 0.04, adaptive=True, gain_zero=6.0, gain_inf=6.0)
    assert ctrl.gain_at(0.0) == ctrl.gain_at(100.0) == pytest.approx(6.0)
    ctrl = baselines.make("ibvs", model, 0.04, adaptive=True, gain_slope=0.0)
    assert ctrl.gain_at(50.0) == pytest.approx(20.0)  # no slope: λ₀ everywhere
    with pytest.raises(ValueError, match="gain_zero >= gain_inf > 0"):
        baselines.make("ibvs", model, 0.04, adaptive=True, gain_inf=0.0)


def test_with_no_point_seen_the_image_error_diagnostics_are_zero():
    model, state, ref, _ = scene(visible=[False] * 5)
    ctrl = baselines.make("ibvs", model, 0.04, adaptive=True)
    np.testing.assert_array_equal(ctrl(state, ref), np.zeros(6))
    d = ctrl.diagnostics
    assert d["visible"] == 0 and d["error_inf"] == 0.0 and d["error_rms"] == 0.0
    assert d["gain"] == pytest.approx(ctrl.gains.gain_zero)  # λ(‖e‖∞ = 0) = λ₀
