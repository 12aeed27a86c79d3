"""The drive train's bars (issue 21), each printed and written under runs/drive_train/ (figures also to docs/ with --docs):

  ratio      rising reduction n = 10, 50, 100, 160 at equal motor-side design (ω_cv, ω_cp): the decentralized
             tracking error of JointTracking (Panda, pi_cascade and feedforward, seeds 100–102)
  elastic    speed-loop step responses on an elastic drive, ω_cv = 0.7 ω_z and 2 ω_z (one PyBullet link)
  feedforward JointTracking with each drive: feedforward vs pi_cascade RMS (seeds 100–102)
  precompute what DriveFeedforward's precompute=True saves: env steps and resets timed in turns with it off and on
(the drive layer's cost: `robot-envs bench --drive rigid,elastic`)

python scripts/drive_train_bars.py [ratio|elastic|feedforward|precompute|all] [--docs]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_envs.envs.joint_tracking import JointTrackingEnv  # noqa: E402
from robot_envs.core.seeds import EVALUATION_SEEDS  # noqa: E402

OUT = ROOT / "runs" / "drive_train"


def episode_rms(env, seed) -> float:
    env.reset(seed=seed)
    errors = []
    zero = np.zeros(env.action_space.shape)
    while True:
        _, _, _, truncated, info = env.step(zero)
        errors.append(info["tracking_error"])
        if truncated:
            break
    if info["unstable"]:
        return float("inf")
    e = np.array(errors)
    return float(np.sqrt(np.mean(e**2)))


def ratio_sweep(ratios=(10, 50, 100, 160), seeds=EVALUATION_SEEDS):
    rows = {}
    for ctrl, kwargs in (("pi_cascade", None), ("feedforward", None), ("feedforward d_hat", {"compensation": "d_hat"})):
        for n in ratios:
            # The same motors and design (ω_cv = 200, ω_cp = 20 rad/s) at every n; the current limit is the effort limit's
            # (a motor able to deliver it) and the supply 48 V, so neither saturation hides the effect of n.
            env = JointTrackingEnv(controller=ctrl.split()[0], drive="rigid", controller_kwargs=kwargs,
                                   drive_params={"ratio": float(n), "supply_voltage": 48.0, "peak_current": 1e3})
            rms = [episode_rms(env, s) for s in seeds]
            env.close()
            rows.setdefault(ctrl, {})[n] = rms
            print(f"ratio n={n:4d} {ctrl:18s} RMS {np.mean(rms):.3e} rad (seeds {list(seeds)}: {np.round(rms, 8).tolist()})", flush=True)
    return rows


def plot_ratio(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for ctrl, style in (("pi_cascade", "o-"), ("feedforward", "s--"), ("feedforward d_hat", "^:")):
        ns = sorted(rows[ctrl])
        label = {"feedforward": "feedforward (model)", "feedforward d_hat": "feedforward (d̂ only, notes 5.1.1)"}.get(ctrl, ctrl)
        ax.loglog(ns, [np.mean(rows[ctrl][n]) for n in ns], style, label=label)
    ax.set_xlabel("reduction ratio n")
    ax.set_ylabel("RMS tracking error (rad)")
    ax.set_title("Panda, rigid drive, ω_cv = 200, ω_cp = 20 rad/s")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def elastic_steps(ratios=(0.7, 2.0), seconds=0.3, J_l=0.5):
    """Motor-speed PI (DriveCascade's speed loop, motor encoder feedback) on one PyBullet link behind a medium
    elastic drive; a joint-side speed step of 0.05 rad/s. Returns t, and per ratio the motor and link speeds."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_drive import one_link  # the one-link URDF of the tests

    from baselines.decentralized_design import elastic_zero
    from baselines.drive_control import DriveCascade
    from robot_envs.core.control import JointReference, JointState
    from robot_envs.model import RobotModel
    from robot_envs.sim.drive_params import GEARS, MOTORS, JointDrive

    drive = JointDrive(MOTORS["medium"], GEARS["medium"])
    wz = float(elastic_zero(drive.k_el, J_l, drive.n))
    out = {"omega_z": wz}
    dt = 1e-3
    steps = int(seconds / dt)
    t = np.arange(steps) * dt
    for r in ratios:
        world, robot = one_link(pathlib.Path(tempfile.mkdtemp()), J_l, "elastic", drive)
        model = RobotModel.from_urdf(robot.urdf_path, inertials=robot.inertials(), ee_frame="arm")
        ctrl = DriveCascade(model, dt, drive=robot.drive, omega_cv=r * wz, omega_cp=r * wz / 10)
        ctrl.kp = np.zeros(1)  # the speed loop alone
        motor, link = np.zeros(steps), np.zeros(steps)
        ref = JointReference(np.zeros(1), np.array([0.05]), np.zeros(1))
        for k in range(steps):
            q, qd = robot.state()
            q_enc, qd_enc = robot.drive.encoders(q, qd)
            motor[k], link[k] = qd_enc[0], qd[0]
            robot.apply_torque(ctrl(JointState(q_enc, qd_enc, t[k]), ref))
            world.step()
        world.close()
        out[r] = (motor, link)
        tail = link[t > seconds * 0.7]
        print(f"elastic ω_cv = {r} ω_z = {r * wz:.1f} rad/s (ω_z = {wz:.1f}): link speed peak {link.max() / 0.05:.3f} × step, "
              f"motor peak {motor.max() / 0.05:.3f} ×, last 30 % of the window: mean {tail.mean() / 0.05:.3f} ×, "
              f"peak-to-peak {np.ptp(tail) / 0.05:.3f} ×", flush=True)
    out["t"] = t
    return out


def elastic_resonance(ratios=(0.7, 2.0), J_l=0.5):
    """|F(jω)| of the closed speed loop (link speed / reference), sine tests from 0.2 to 3 ω_z: the peak."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_drive import _fit, one_link

    from baselines.decentralized_design import elastic_zero
    from baselines.drive_control import DriveCascade
    from robot_envs.core.control import JointReference, JointState
    from robot_envs.model import RobotModel
    from robot_envs.sim.drive_params import GEARS, MOTORS, JointDrive

    drive = JointDrive(MOTORS["medium"], GEARS["medium"])
    wz = float(elastic_zero(drive.k_el, J_l, drive.n))
    dt, result = 1e-3, {}
    for r in ratios:
        peaks = []
        for w in wz * np.linspace(0.2, 3.0, 29):
            world, robot = one_link(pathlib.Path(tempfile.mkdtemp()), J_l, "elastic", drive)
            model = RobotModel.from_urdf(robot.urdf_path, inertials=robot.inertials(), ee_frame="arm")
            ctrl = DriveCascade(model, dt, drive=robot.drive, omega_cv=r * wz, omega_cp=r * wz / 10)
            ctrl.kp = np.zeros(1)
            steps = int((12 * 2 * np.pi / w + 0.3) / dt)
            t = np.arange(steps) * dt
            link = np.zeros(steps)
            for k in range(steps):
                q, qd = robot.state()
                q_enc, qd_enc = robot.drive.encoders(q, qd)
                link[k] = qd[0]
                ref = JointReference(np.zeros(1), np.array([0.01 * np.sin(w * t[k])]), np.zeros(1))
                robot.apply_torque(ctrl(JointState(q_enc, qd_enc, t[k]), ref))
                world.step()
            world.close()
            keep = t >= t[-1] - 4 * 2 * np.pi / w
            gain = abs(_fit(link[keep], t[keep], w) / _fit(0.01 * np.sin(w * t[keep]), t[keep], w))
            peaks.append((w, gain if np.all(np.isfinite(link)) else np.inf))
        w_peak, g_peak = max(peaks, key=lambda p: p[1])
        result[r] = peaks
        print(f"elastic ω_cv = {r} ω_z: closed speed loop |F| peak {g_peak:.2f} at {w_peak:.0f} rad/s ({w_peak / wz:.2f} ω_z)",
              flush=True)
    return result


def plot_elastic(data, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
    t = data["t"] * 1e3
    for ax, r in zip(axes, (0.7, 2.0)):
        motor, link = data[r]
        ax.plot(t, link / 0.05, label="link q̇_l")
        ax.plot(t, motor / 0.05, "--", label="motor q̇_m / n")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_title(f"ω_cv = {r} ω_z ({r * data['omega_z']:.0f} rad/s)")
        ax.set_xlabel("t (ms)")
        ax.set_ylim(-0.5, 3.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("speed / step")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def feedforward_bar(seeds=EVALUATION_SEEDS):
    """pi_cascade against feedforward per drive, per seed; with a drive on, both of DriveFeedforward's compensations
    ("model", the default, and "d_hat", the notes' 5.1.1 as written)."""
    rows = {}
    for drive in ("direct", "rigid", "elastic"):
        cases = [("pi_cascade", "pi_cascade", None), ("feedforward", "feedforward", None)]
        if drive != "direct":
            cases.append(("feedforward d_hat", "feedforward", {"compensation": "d_hat"}))
        for name, ctrl, kwargs in cases:
            env = JointTrackingEnv(controller=ctrl, drive=drive, controller_kwargs=kwargs)
            rms = [episode_rms(env, s) for s in seeds]
            env.close()
            rows[f"{drive}/{name}"] = rms
            print(f"{drive:8s} {name:18s} RMS {np.mean(rms):.3e} rad (seeds {list(seeds)}: {np.round(rms, 9).tolist()})", flush=True)
        for name, *_ in cases[1:]:
            per_seed = np.array(rows[f"{drive}/pi_cascade"]) / np.array(rows[f"{drive}/{name}"])
            print(f"{drive:8s} pi_cascade / {name} = {np.mean(rows[f'{drive}/pi_cascade']) / np.mean(rows[f'{drive}/{name}']):.2f}× "
                  f"on the mean, per seed {np.round(per_seed, 2).tolist()}", flush=True)
    return rows


def precompute_cost(steps=250, repeats=10, control_dt=0.02):
    """`feedforward` on each drive with precompute off and on, in turns (the same machine weather), best of `repeats`:
    the reset (precompute: the plan, one RNEA per physics step of the episode) and `steps` zero-action env steps timed
    apart, as `robot-envs bench` times the steps (reset excluded). An episode of `steps` env steps."""
    envs = {(drive, pre): JointTrackingEnv(controller="feedforward", drive=drive, control_dt=control_dt,
                                           episode_seconds=steps * control_dt, controller_kwargs={"precompute": pre})
            for drive in ("rigid", "elastic") for pre in (False, True)}
    best = {key: [np.inf, np.inf] for key in envs}
    zero = np.zeros(7)
    for _ in range(repeats):
        for key, env in envs.items():
            t0 = time.perf_counter()
            env.reset(seed=0)
            t1 = time.perf_counter()
            for _ in range(steps):
                env.step(zero)
            t2 = time.perf_counter()
            best[key] = [min(best[key][0], t1 - t0), min(best[key][1], t2 - t1)]
    for env in envs.values():
        env.close()
    rows = {}
    for drive in ("rigid", "elastic"):
        (r_off, s_off), (r_on, s_on) = best[drive, False], best[drive, True]
        rows[drive] = {"reset_s": [r_off, r_on], "steps_s": [s_off, s_on], "env_steps_per_s": [steps / s_off, steps / s_on]}
        print(f"{drive:8s} steps: {steps / s_off:6.0f} → {steps / s_on:6.0f} env steps/s (time ratio on/off {s_on / s_off:.3f}); "
              f"reset {1e3 * r_off:6.1f} → {1e3 * r_on:6.1f} ms; episode of {steps} steps + reset: ratio on/off "
              f"{(r_on + s_on) / (r_off + s_off):.3f} (best of {repeats}, in turns)", flush=True)
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("what", nargs="?", default="all", choices=["ratio", "elastic", "feedforward", "precompute", "all"])
    parser.add_argument("--docs", action="store_true", help="copy the figures to docs/")
    a = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    results = {}
    if a.what in ("ratio", "all"):
        rows = ratio_sweep()
        results["ratio"] = {c: {str(n): v for n, v in r.items()} for c, r in rows.items()}
        plot_ratio(rows, OUT / "drive_ratio.png")
    if a.what in ("elastic", "all"):
        data = elastic_steps()
        plot_elastic(data, OUT / "drive_elastic_steps.png")
        res = elastic_resonance()
        results["elastic"] = {"omega_z": data["omega_z"], **{str(r): [list(map(float, p)) for p in v] for r, v in res.items()}}
    if a.what in ("feedforward", "all"):
        results["feedforward"] = feedforward_bar()
    if a.what in ("precompute", "all"):
        results["precompute"] = precompute_cost()
    (OUT / f"{a.what}.json").write_text(json.dumps(results, indent=1))
    if a.docs:
        for name in ("drive_ratio.png", "drive_elastic_steps.png"):
            if (OUT / name).exists():
                shutil.copy(OUT / name, ROOT / "docs" / name)


if __name__ == "__main__":
    main()
