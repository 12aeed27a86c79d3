"""The drive train under PegInHole and VisualServo (docs/drive_train.md): the baselines with drive="direct", "rigid"
and "elastic", and the ablations that show what each env's coupling is for.

    python scripts/drive_envs.py peg      # impedance, zero residual: insertions (seeds 0–4), RCC (0–2), the 10 N press
    python scripts/drive_envs.py visual   # ibvs_mean, eye_in_hand, exact features: frames to 1 px, seeds 0–2

Ablations (rows "without …"): PegInHole's rigid coupling without the last step's unmodelled torque (contacts,
friction: `PegInHoleEnv._unmodelled` replaced by zeros), and VisualServo's joint servo without the rotors in its
model (the drive's armature and reflected friction zeroed in what the servo reads). Seeds are tuning seeds: these
are the layer's checks, not benchmark figures.
"""

from __future__ import annotations

import argparse
import types

import numpy as np


def _peg_episode(drive: str, seed: int, ablate: bool = False, **kwargs) -> dict:
    from robot_envs.envs.peg_in_hole import PegInHoleEnv

    env = PegInHoleEnv(controller="impedance", drive=drive, **kwargs)
    if ablate:
        env._unmodelled = lambda q, qd, qd1, tau: np.zeros(env.n)
    forces = []
    if kwargs.get("task") == "press":
        contact = env.block.contact

        def spy(robot):
            f, d = contact(robot)
            forces.append(f.copy())
            return f, d

        env.block.contact = spy
    try:
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
            if terminated or truncated:
                break
    finally:
        env.close()
    out = {"success": bool(info["is_success"]), "time": float(info["time"]), "max_force": float(info["max_force"])}
    if forces:
        fz = -np.array(forces)[-1000:, 2]  # the last 1 s of physics steps: the block's normal force on the peg
        spectrum = np.abs(np.fft.rfft(fz - fz.mean()))
        out.update(press_mean=float(fz.mean()), press_std=float(fz.std()),
                   press_hz=float(np.fft.rfftfreq(len(fz), env.physics_dt)[np.argmax(spectrum)]))
    return out


def peg() -> None:
    cases = [("direct", False), ("rigid", False), ("rigid", True), ("elastic", False)]
    label = {("direct", False): "direct", ("rigid", False): "rigid", ("rigid", True): "rigid without the estimate",
             ("elastic", False): "elastic"}
    print("| case | " + " | ".join(label[c] for c in cases) + " |")
    print("|---|" + "---|" * len(cases))
    inserts = {c: [_peg_episode(c[0], s, c[1]) for s in range(5)] for c in cases}
    print("| insert, seeds 0–4: successes, time (s) | " + " | ".join(
        f"{sum(e['success'] for e in inserts[c])}/5, {min(e['time'] for e in inserts[c]):.2f}–{max(e['time'] for e in inserts[c]):.2f}"
        for c in cases) + " |")
    print("| insert, seeds 0–4: episode peak force (N, 5 ms mean) | " + " | ".join(
        f"{min(e['max_force'] for e in inserts[c]):.1f}–{max(e['max_force'] for e in inserts[c]):.1f}" for c in cases) + " |")
    rcc = {c: [_peg_episode(c[0], s, c[1], compliance="rcc") for s in range(3)] for c in cases if not c[1]}
    print("| insert with `compliance=\"rcc\"`, seeds 0–2 | " + " | ".join(
        f"{sum(e['success'] for e in rcc[c])}/3" if c in rcc else "–" for c in cases) + " |")
    press = {c: _peg_episode(c[0], 0, c[1], task="press", episode_seconds=4) for c in cases}
    print("| `task=\"press\"` (10 N), seed 0: true normal force, mean ± std over the last 1 s of 4 s (N) | " + " | ".join(
        f"{press[c]['press_mean']:.3f} ± {press[c]['press_std']:.2f}" for c in cases) + " |")
    print("| the press force's dominant frequency over that second (Hz) | " + " | ".join(
        f"{press[c]['press_hz']:.0f}" for c in cases) + " |")


def _visual_frames(drive: str, seed: int, ablate: bool = False) -> int | None:
    from robot_envs.envs.visual_servo import VisualServoEnv

    env = VisualServoEnv(controller="ibvs_mean", drive=drive, features="exact")
    if ablate:
        d = env.drive_train
        zeros = np.zeros(d.nj)
        env.drive_train = types.SimpleNamespace(encoders=d.encoders, measurements=d.measurements, armature=zeros,
                                                reflected_friction=zeros)
    try:
        env.reset(seed=seed)
        frame = 0
        while True:
            frame += 1
            _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
            if info["feature_error_px"] < 1.0:
                return frame
            if terminated or truncated:
                return None
    finally:
        env.close()


def visual() -> None:
    cases = [("direct", False), ("rigid", False), ("elastic", False), ("rigid", True)]
    names = ["direct", "rigid", "elastic", "rigid, the servo without the rotors"]
    print("| seed | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(cases))
    for seed in range(3):
        frames = [_visual_frames(d, seed, a) for d, a in cases]
        print(f"| {seed} | " + " | ".join("not in the episode" if f is None else str(f) for f in frames) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=("peg", "visual"))
    args = parser.parse_args()
    peg() if args.part == "peg" else visual()


if __name__ == "__main__":
    main()
