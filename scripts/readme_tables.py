"""Print the README's result tables (markdown) from runs/evaluate/results.json and runs/bench/bench.json.

Usage: robot-envs evaluate && for i in 1 2 3 4 5; do robot-envs bench --out runs/bench_$i; done &&
       python scripts/readme_tables.py [--write README.md]
With --write, the tables between the README's `<!-- results|bars|bench:begin/end -->` markers are replaced.
"""

from __future__ import annotations

import glob
import json
import math
import os
import sys


def _fmt(x: float, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"  # results.json writes both "undefined" and "never" as null; see settle rules there
    if math.isinf(x):
        return "∞"
    return f"{x:.{digits}g}" if abs(x) >= 1e-2 else f"{x:.{digits - 1}e}"


def results_table(rows) -> str:
    out = ["| robot | case | controller | RMS error (rad) | ± 95 % | max error (rad) | τ RMS (N·m) | τ TV (N·m) | settle (s) | unstable |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['robot']} | {r['case']} | `{r['controller']}` | {_fmt(r['rms_error'])} | {_fmt(r['rms_error_ci95'], 2)} | "
                   f"{_fmt(r['max_error'])} | {r['torque_rms']:.2f} | {r['torque_tv']:.0f} | {_fmt(r['settle_time'])} | {r['unstable']}/{r['episodes']} |")
    return "\n".join(out)


def bars_table(rows, bench) -> str:
    get = {(r["robot"], r["case"], r["controller"]): r for r in rows}
    ct = get[("panda", "nominal", "computed_torque")]["rms_error"]
    pdg = get[("panda", "nominal", "pd_gravity")]["rms_error"]
    ctp = get[("panda", "payload", "computed_torque")]
    ad = get[("panda", "payload", "adaptive")]
    rb = get[("panda", "payload", "robust")]
    lines = ["| bar | measured | met |", "|---|---|---|"]
    lines.append(f"| nominal Panda: `computed_torque` RMS ≤ 1e-4 rad | {_fmt(ct)} rad | {'yes' if ct <= 1e-4 else 'NO'} |")
    lines.append(f"| `pd_gravity` RMS ≥ 50× `computed_torque`'s | {pdg / ct:.0f}× | {'yes' if pdg / ct >= 50 else 'NO'} |")
    lines.append(f"| 2 kg payload, last 5 s: `adaptive` ≤ 1/5 of `computed_torque` | {ad['rms_error'] / ctp['rms_error']:.3f} | {'yes' if ad['rms_error'] <= ctp['rms_error'] / 5 else 'NO'} |")
    lines.append(f"| 2 kg payload, last 5 s: `robust` ≤ 1/3 of `computed_torque` (τ TV {rb['torque_tv']:.0f} vs {ctp['torque_tv']:.0f} N·m) | {rb['rms_error'] / ctp['rms_error']:.3f} | {'yes' if rb['rms_error'] <= ctp['rms_error'] / 3 else 'NO'} |")
    for (robot, case, c), r in sorted(get.items()):
        if case == "regulation" and c == "pd_gravity":
            ok = r["settle_time_max"] is not None and r["settle_time_max"] <= 3.0 and r["unstable"] == 0
            lines.append(f"| `pd_gravity` regulation (0.2 rad on every joint) to ≤ 1e-3 rad within 3 s, {robot} | {_fmt(r['settle_time_max'])} s (worst of {r['episodes']}) | {'yes' if ok else 'NO'} |")
    if bench:
        ratio = bench["ratio_env_to_bare"]
        lines.append(f"| bench: env ≤ 2.5× bare physics | {ratio:.2f}× | {'yes' if ratio <= 2.5 else 'NO'} |")
        peer = bench.get("ratio_ours_to_panda_gym")
        if peer:
            lines.append(f"| bench: ≥ 1.5× panda-gym's env steps/s (goal 2×) | {peer:.2f}× | {'yes' if peer >= 1.5 else 'NO'}{'' if peer >= 2 else ' (goal 2× not reached)'} |")
    return "\n".join(lines)


def bench_table(runs) -> str:
    lines = ["| run | env steps/s | env µs / physics step | bare µs / physics step | env / bare | panda-gym steps/s | ours / panda-gym |",
             "|---|---|---|---|---|---|---|"]
    for name, b in runs:
        peer = b.get("panda_gym_steps_per_s")
        peer_rate = f"{peer:.0f}" if peer else "–"
        peer_ratio = f"{b['ratio_ours_to_panda_gym']:.2f}×" if peer else "–"
        lines.append(f"| {name} | {b['env_steps_per_s']:.0f} | {b['env_us_per_physics_step']:.1f} | {b['bare_us_per_physics_step']:.1f} | "
                     f"{b['ratio_env_to_bare']:.2f}× | {peer_rate} | {peer_ratio} |")
    return "\n".join(lines)


def main() -> int:
    rows = json.load(open("runs/evaluate/results.json"))["rows"]
    # Only runs of the configuration the bars are about (a bench of another robot or controller is not one).
    runs = [(os.path.dirname(p), b) for p in sorted(glob.glob("runs/bench*/bench.json")) for b in [json.load(open(p))]
            if b["config"]["robot"] == "panda" and b["config"]["controller"] == "computed_torque" and b["config"]["control_dt"] == 0.02]
    # The bars quote the worst run: the machines are noisy and a bar must hold in each.
    worst = max(runs, key=lambda r: r[1]["ratio_env_to_bare"])[1] if runs else None
    if worst and any(r[1].get("ratio_ours_to_panda_gym") for r in runs):
        worst = dict(worst, ratio_ours_to_panda_gym=min(r[1]["ratio_ours_to_panda_gym"] for r in runs if r[1].get("ratio_ours_to_panda_gym")))
    tables = {"results": results_table(rows), "bars": bars_table(rows, worst)}
    if runs:
        tables["bench"] = bench_table(runs)
    if len(sys.argv) == 3 and sys.argv[1] == "--write":
        path = sys.argv[2]
        text = open(path).read()
        for name, table in tables.items():
            begin, end = f"<!-- {name}:begin -->\n", f"<!-- {name}:end -->"
            a, b = text.index(begin) + len(begin), text.index(end)
            text = text[:a] + table + "\n" + text[b:]
        open(path, "w").write(text)
        print(f"wrote {', '.join(tables)} into {path}")
    else:
        print("\n\n".join(f"## {name}\n{table}" for name, table in tables.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
