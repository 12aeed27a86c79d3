"""Benchmark tiers as data: env kwargs, registered by `import robot_envs` as ids of their own
(`gymnasium.make("robot_envs/PegInHole-hard-v0")`, env-table key `peg_hard`; robot_envs.core.env_table.register_tier),
so one `gymnasium.make` line gives each and every command takes `--env peg_hard`.

A tier is built from physical causes a real cell has, each with its source, not from arbitrary noise. `default`
is PegInHole-v0 as published (its tables stay as they are); `hard` stacks the causes below, and runs the
"twist" strategy (robot_envs.tasks.insertion), the better of the two baseline strategies.

PegInHole `hard`, cause by cause (where each one lands: plant = the simulated cell, estimate = what the controller
is told, measurement = what its sensors report):

| cause | kwarg (hard) | lands in | source |
|---|---|---|---|
| tight clearance: 0.1 mm total on a 20 mm peg | `clearance=1e-4` | plant | ISO 286-2: an H9/d9 running fit at 18–30 mm leaves 65–169 µm |
| worse hole estimate: σ 2 mm, 2° | `hole_position_noise=2e-3` (m), `hole_yaw_noise=np.radians(2)` (rad) | estimate | issue 19's figure for a fixture-less cell; Wilson & Pham (arXiv:2003.03047) insert at 0.1 mm clearance from up to 2 cm of initial error |
| unknown grasp: offset σ 0.5 mm, yaw σ 0.5°, tilt σ 0.25° | `grasp_noise=5e-4` (m), `grasp_yaw_noise=np.radians(0.5)`, `grasp_tilt_noise=np.radians(0.25)` (rad) | plant (the controller's model keeps the nominal grasp) | a part picked without in-hand localisation: grasp pose uncertainty in translation and orientation, as in the key-insertion trials of arXiv:2410.02595 |
| unknown friction: μ ~ U(0.2, 0.6) per episode | `friction_range=(0.2, 0.6)` | plant | the 0.2–0.6 that handbooks list for dry metal pairs (robot_envs.sim.hole.FRICTION takes 0.3 from it) |
| unknown hole tilt: σ 0.25° about each horizontal axis | `hole_tilt_noise=np.radians(0.25)` (rad) | plant (the estimate stays level) | ISO 2768-2 class K: a perpendicularity tolerance of 0.4 mm over 100 mm (0.23°) for a block's seat |
| F/T bias drift after the tare: σ 0.1 N/s per force axis (× 0.01 m per moment axis) | `ft_bias_drift=0.1` | measurement | temperature drift of strain-gauge F/T sensors (Andrade Chavez et al., arXiv:1812.00650); the rate is our assumption, not a datasheet figure |
| cycle-time limit: 6 s | `episode_seconds=6.0` | the episode's end | a cell's takt: the default strategy inserts in 3.4–3.9 s (docs/peg_in_hole.md) |

The hard tier's severity was set on the PegInHole tuning seeds 0–49 to land the best baseline between 20 % and
70 %: `impedance` 38 % there; on the evaluation seeds 100–149 it inserts 20 %, the band's lower edge
(docs/benchmark.md gives every figure with its command).
"""

from __future__ import annotations

import numpy as np

#: PegInHole-v0's tiers: name → env kwargs.
PEG_TIERS: dict[str, dict] = {
    "default": {},
    "hard": {
        "strategy": "twist",
        "clearance": 1e-4,
        "hole_position_noise": 2e-3,
        "hole_yaw_noise": float(np.radians(2.0)),
        "grasp_noise": 5e-4,
        "grasp_yaw_noise": float(np.radians(0.5)),
        "grasp_tilt_noise": float(np.radians(0.25)),
        "friction_range": (0.2, 0.6),
        "hole_tilt_noise": float(np.radians(0.25)),
        "ft_bias_drift": 0.1,
        "episode_seconds": 6.0,
    },
}


def peg_tier(name: str) -> dict:
    """A copy of PEG_TIERS[name], or a ValueError naming the tiers."""
    if name not in PEG_TIERS:
        raise ValueError(f"unknown PegInHole tier '{name}'; choose one of: {', '.join(PEG_TIERS)}")
    return dict(PEG_TIERS[name])


#: The tracking envs' `hard` tier, cause by cause (the same for JointTracking-v0 and CartesianTracking-v0):
#:
#: | cause | kwarg (hard) | lands in | source |
#: |---|---|---|---|
#: | an unknown 2 kg payload | `payload_mass=2.0` | plant (the controller's model has none) | two thirds of the Panda's rated 3 kg payload (Franka Emika datasheet): a part the cell does not weigh |
#: | unmodelled joint friction | `viscous_friction=0.1` N·m·s/rad, `coulomb_friction=0.5` N·m | plant | the order of the Coulomb and viscous terms identified on the Panda's joints (Gaz et al., IEEE RA-L 2019) |
#: | encoder delay and noise | `sensor_timing={"encoders": {"delay": 1, ...}}`: one sample (1 ms) late, σ 1e-4 rad on q and 5e-3 rad/s on q̇ | measurement | a 1 kHz joint-torque interface hands the controller the state of the cycle before (Franka's FCI); the noise levels are our assumption |
#:
#: Measured (scripts/tier_headroom.py, tuning seeds 0–2, the baseline with zero residual): the best JointTracking
#: baseline, adaptive, 1.16e-2 rad against 3.65e-5 rad on the default (318×); CartesianTracking's osc_pd_gravity
#: 2.07e-2 m against 1.27e-3 m (16×, seed 0). docs/benchmark.md quotes them, with the evaluation seeds' figures.
TRACKING_HARD = {
    "payload_mass": 2.0,
    "viscous_friction": 0.1,
    "coulomb_friction": 0.5,
    "sensor_timing": {"encoders": {"delay": 1, "noise_std": (1e-4,) * 7 + (5e-3,) * 7}},
}

#: CartesianTracking-v0's `elastic` tier: the `hard` tier's causes on elastic joints (`drive="elastic"`: a motor, a
#: harmonic gear and its torsional stiffness per joint, robot_envs.sim.drive_params; the controller is fed the motor
#: encoders q_m/n, the metric is the links' pose, so a gear's deflection is an error the laws of the notes cannot see).
#:
#: | cause | kwarg | lands in | source |
#: |---|---|---|---|
#: | the `hard` tier's payload, friction and encoders | `TRACKING_HARD` | plant, measurement | above |
#: | elastic joints behind motor-side encoders | `drive="elastic"` | plant (the laws' model is rigid), measurement (q_m/n, not q) | harmonic gears' output stiffness K3 of the CSG-14/20/32 size classes (Harmonic Drive's catalogue, docs/drive_train.md); an industrial arm's position sensing on the motor shaft |
#:
#: Why it exists: on CartesianTracking-hard a PD with gravity compensation tuned up to its stability limit (ω_n ≈
#: 150–180 rad/s with the block gain scaling on the direct-drive plant with 1 ms of encoder delay) tracks as well as on
#: the nominal env, so that tier leaves a tuned baseline no room (docs/benchmark.md). An elastic transmission is what bounds a real
#: arm's bandwidth: measured (`scripts/gain_sweep.py`, tuning seeds 0–2, `osc_pd_gravity`, ζ 1) the error stays
#: 1.4–2.3 mm from ω_n 70 to 150 rad/s with either gain scaling (least at 70–100), while the hard tier's falls to
#: 0.26–0.29 mm.
TRACKING_ELASTIC = {**TRACKING_HARD, "drive": "elastic"}

#: VisualServo-v0's `hard` tier (eye_in_hand, image features, the default `medium` start), cause by cause:
#:
#: | cause | kwarg (hard) | lands in | source |
#: |---|---|---|---|
#: | a moving target: a conveyor at 3–6 cm/s along y_w, the speed drawn per episode | `target_velocity=((0, 0.03, 0), (0, 0.06, 0))` | plant (the controller is not told v) | issue 19's "a conveyor at a few cm/s"; the belt's speed unmeasured (no belt encoder) |
#: | camera latency: 2 frames (80 ms at 25 Hz) | `sensor_timing={"camera": {"delay": 2, ...}}` | measurement | the vision system as a pure delay of whole sample periods (exposure, transfer, processing): Corke & Good, IEEE T-RA 12(5), 1996 |
#: | detection noise: σ 0.5 px per coordinate | `sensor_timing={"camera": {"noise_std": 0.5}}` | measurement | 4× the rendered detector's 0.125 px RMS (docs/visual_servo.md); the order of the ≥ 0.3 px corner accuracy reported for marker detectors; the value is our assumption |
#: | calibration errors: focal 5 %, principal point 4 px, hand–eye 2° and 5 mm | `focal_error=0.05`, `principal_point_error=4.0`, `extrinsic_rotation_error=2.0`, `extrinsic_translation_error=0.005` | estimate (the controller's intrinsics and hand–eye) | a cell calibrated once and not since (refocused lens, a knocked camera mount); the sizes are our assumption, 2° the evaluation's calibration case |
#: | unknown depth: the law has the taught Z* only | `depth="desired"` | estimate | the classical IBVS set-up without a model of the target's size (L̂ at Z*: Chaumette & Hutchinson, IEEE RAM 2006) |
#: | a tracking success: e_rms < 2 px on 12 consecutive frames (0.48 s), within 6 s | `success_threshold=2.0`, `success_frames=12`, `episode_seconds=6.0` | the episode's end | a lag-tolerant criterion for a moving target (2 px ≈ 8 mm at 0.5 m); a cell's takt |
#: | the motion perceivable | `obs_previous_features=True` | observation (s of the previous frame) | a real cell's last detections |
#:
#: The severity was set on the tuning seeds 0–49 (ibvs_mean 40 % at its default λ, ≈ 48 % at λ = 14–18 s⁻¹); on the
#: evaluation seeds 100–199 ibvs_mean succeeds 32 %, tuned (λ = 20.3 s⁻¹) 37 % [28, 47] (docs/benchmark.md).
VISUAL_HARD = {
    "target_velocity": ((0.0, 0.03, 0.0), (0.0, 0.06, 0.0)),
    "sensor_timing": {"camera": {"delay": 2, "noise_std": 0.5}},
    "focal_error": 0.05,
    "principal_point_error": 4.0,
    "extrinsic_rotation_error": 2.0,
    "extrinsic_translation_error": 0.005,
    "depth": "desired",
    "success_threshold": 2.0,
    "success_frames": 12,
    "episode_seconds": 6.0,
    "obs_previous_features": True,
}

#: Every env's tiers beyond its default: env-table key → {tier name → env kwargs}.
TIERS: dict[str, dict[str, dict]] = {
    "joint": {"hard": TRACKING_HARD},
    "cartesian": {"hard": TRACKING_HARD, "elastic": TRACKING_ELASTIC},
    "peg": {name: kwargs for name, kwargs in PEG_TIERS.items() if name != "default"},
    "visual": {"hard": VISUAL_HARD},
}
#: The best baseline of each tier at its default gains (docs/benchmark.md's headroom tables, zero residual): the one
#: `robot-envs leaderboard` tunes and puts the residual on. Env-table key of the tier → controller.
BEST_BASELINES = {"joint_hard": "adaptive", "cartesian_hard": "osc_pd_gravity", "cartesian_elastic": "osc_pd_gravity", "peg_hard": "impedance", "visual_hard": "ibvs_mean"}
#: One line per tier for the CLI's help.
DESCRIPTIONS = {
    ("joint", "hard"): "JointTracking-hard-v0: an unknown 2 kg payload, joint friction, encoders 1 ms late and noisy",
    ("cartesian", "hard"): "CartesianTracking-hard-v0: an unknown 2 kg payload, joint friction, encoders 1 ms late and noisy",
    ("cartesian", "elastic"): "CartesianTracking-elastic-v0: the hard tier on elastic joints seen by motor-side encoders",
    ("peg", "hard"): "PegInHole-hard-v0: 0.1 mm, a 2 mm / 2° hole estimate, grasp and tilt errors, friction, F/T drift, 6 s",
    ("visual", "hard"): "VisualServo-hard-v0: a target on a 3–6 cm/s conveyor, a camera 2 frames late and noisy, calibration errors, unknown depth",
}

