#!/usr/bin/env python3
"""Reproduce one case of the paper's Table 4 from Python: PIDSAT and RobustPI on the 23-DOF
vehicle, our figures beside the paper's, and a plot of the front module (gap errors, current,
body acceleration) written to a PNG.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/reproduce_case.py
    ... reproduce_case.py --case vcurve_random --out out/python/vcurve_random.png
    ... reproduce_case.py --duration 3          # a short version (the tests run this)
"""

import argparse
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import maglev  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]

# The paper's Table 4 (also in src/maglev/metrics/table4.cc): W, a_m,RMS [m/s^2], max|e| front,
# max|e| rear, e_RMS front, e_RMS rear [mm].
PAPER = {
    ("straight_sine", "pidsat"): (2.01, 0.5824, 2.5337, 1.1704, 1.1215, 0.4811),
    ("straight_sine", "robustpi"): (1.80, 0.4288, 0.5272, 0.2956, 0.1906, 0.1071),
    ("straight_random", "pidsat"): (2.23, 1.0925, 2.4255, 1.2355, 0.8993, 0.3657),
    ("straight_random", "robustpi"): (2.38, 2.2065, 0.6971, 0.3312, 0.2083, 0.1038),
    ("vcurve_sine", "pidsat"): (1.78, 0.2491, 2.5653, 0.9935, 0.6815, 0.2262),
    ("vcurve_sine", "robustpi"): (1.52, 0.2330, 0.4627, 0.2675, 0.1373, 0.0726),
    ("vcurve_random", "pidsat"): (2.11, 0.8065, 2.2024, 0.9746, 0.8114, 0.3691),
    ("vcurve_random", "robustpi"): (2.19, 0.9482, 0.7215, 0.3253, 0.2171, 0.0972),
}
FIGURES = [("W", "W"), ("a_m_rms", "a_m,RMS [m/s^2]"), ("max_e_front_mm", "max|e| front [mm]"),
           ("max_e_rear_mm", "max|e| rear [mm]"), ("e_rms_front_mm", "e_RMS front [mm]"),
           ("e_rms_rear_mm", "e_RMS rear [mm]")]
COLUMNS = ["t", "gap_1L_front", "gap_1L_rear", "current_1L_front", "body_accel_center"]


def run_case(case, controller, duration):
    sc = maglev.load(ROOT / "scenarios" / "paper" / f"{case}_{controller}.toml")
    if duration is not None:
        sc["sim.duration"] = duration
        sc["sim.metrics_from"] = min(sc["sim.metrics_from"], duration / 2)
    sc["output.columns"] = COLUMNS
    return sc, maglev.run(sc)


def plot(case, runs, path):
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    style = {"pidsat": ("PIDSAT", "tab:red"), "robustpi": ("RobustPI", "tab:blue")}
    for controller, (sc, r) in runs.items():
        label, color = style[controller]
        target = sc["sim.target_gap"]
        ax[0].plot(r["t"], (r["gap_1L_front"] - target) * 1e3, color=color, lw=0.9, label=f"{label} front unit")
        ax[0].plot(r["t"], (r["gap_1L_rear"] - target) * 1e3, color=color, lw=0.9, ls="--", label=f"{label} rear unit")
        ax[1].plot(r["t"], r["current_1L_front"], color=color, lw=0.9, label=f"{label} front unit")
        ax[2].plot(r["t"], r["body_accel_center"], color=color, lw=0.8, label=label)
    sc = runs["pidsat"][0]
    for a in ax:
        a.axvline(sc["sim.metrics_from"], color="0.6", lw=0.8, ls=":")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right", ncol=2)
    ax[0].set_ylabel("gap error [mm]")
    ax[1].set_ylabel("coil current [A]")
    ax[2].set_ylabel("body accel. [m/s²]")
    ax[2].set_xlabel("time [s] (dotted: start of the metrics window)")
    ax[0].set_title(f"{case}: front module (bogie 1, left), run from Python")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="straight_sine",
                    choices=sorted({c for c, _ in PAPER}), help="Table 4 case (default straight_sine)")
    ap.add_argument("--out", type=pathlib.Path, help="PNG to write (default out/python/CASE.png)")
    ap.add_argument("--duration", type=float, help="shorten the runs to this many seconds")
    a = ap.parse_args()
    out = a.out or ROOT / "out" / "python" / f"{a.case}.png"

    t0 = time.perf_counter()
    runs = {c: run_case(a.case, c, a.duration) for c in ("pidsat", "robustpi")}
    wall = time.perf_counter() - t0
    print(f"Table 4, case {a.case}: ours / paper"
          + (f" (runs shortened to {a.duration:g} s)" if a.duration else ""))
    print(f"{'':22}{'PIDSAT':>22}{'RobustPI':>22}")
    for i, (key, label) in enumerate(FIGURES):
        cells = []
        for c in ("pidsat", "robustpi"):
            ours = runs[c][1].metrics[key]
            paper = PAPER[(a.case, c)][i]
            cells.append("n/a" if ours is None else f"{ours:.4f} / {paper:.4f}")
        print(f"{label:22}{cells[0]:>22}{cells[1]:>22}")
    for c in ("pidsat", "robustpi"):
        r = runs[c][1]
        if r.failure:
            print(f"warning: the {c} run failed ({r.status}, contacts {r.metrics['contacts']})")
    pid, rob = (runs[c][1].metrics for c in ("pidsat", "robustpi"))
    cut = 1 - rob["e_rms_front_mm"] / pid["e_rms_front_mm"]
    peak = {c: runs[c][1].metrics["units"]["1L_front"]["peak_current"] for c in runs}
    print(f"RobustPI cuts e_RMS at the front unit by {100 * cut:.0f} %; peak current in the window "
          f"{peak['robustpi']:.1f} A (PIDSAT {peak['pidsat']:.1f} A)")
    plot(a.case, runs, out)
    print(f"wrote {out} ({wall:.1f} s for the two runs)")


if __name__ == "__main__":
    main()
