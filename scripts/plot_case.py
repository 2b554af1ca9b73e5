#!/usr/bin/env python3
"""Overlay PIDSAT and RobustPI runs of one Table 4 case: front-module gap errors, coil current,
body acceleration. Usage: plot_case.py PID_DIR ROBUST_DIR OUT.png [TITLE]"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(run_dir):
    data = np.genfromtxt(f"{run_dir}/timeseries.csv", delimiter=",", names=True)
    with open(f"{run_dir}/metrics.json") as f:
        report = json.load(f)
    return data, report


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    runs = [load(d) for d in sys.argv[1:3]]
    title = sys.argv[4] if len(sys.argv) > 4 else runs[0][1]["scenario"]["name"]
    target = runs[0][1]["scenario"]["sim"]["target_gap"]
    imax = runs[0][1]["scenario"]["controller"]["current_max"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    colors = {"pidsat": "tab:red", "robustpi": "tab:blue"}
    for data, rep in runs:
        ctrl = rep["scenario"]["controller"]["type"]
        label = {"pidsat": "PIDSAT", "robustpi": "RobustPI"}[ctrl]
        c = colors[ctrl]
        ax[0].plot(data["t"], (data["gap_1L_front"] - target) * 1e3, color=c, lw=0.9, label=f"{label} front unit")
        ax[0].plot(data["t"], (data["gap_1L_rear"] - target) * 1e3, color=c, lw=0.9, ls="--", label=f"{label} rear unit")
        ax[1].plot(data["t"], data["current_1L_front"], color=c, lw=0.9, label=f"{label} front unit")
        ax[2].plot(data["t"], data["body_accel_center"], color=c, lw=0.8, label=label)
    t_from = runs[0][1]["scenario"]["sim"]["metrics_from"]
    for a in ax:
        a.axvline(t_from, color="0.6", lw=0.8, ls=":")
        a.grid(alpha=0.3)
    ax[1].axhline(imax, color="k", lw=0.8, ls=":", label="current limit")
    ax[0].set_ylabel("gap error [mm]")
    ax[0].set_ylim(-4, 11)
    ax[1].set_ylabel("coil current [A]")
    ax[2].set_ylabel("body accel. [m/s²]")
    ax[2].set_xlabel("time [s] (dotted: start of the metrics window)")
    ax[0].set_title(f"{title}: front module (bogie 1, left)")
    for a in ax:
        a.legend(fontsize=7, loc="upper right", ncol=2)
    fig.tight_layout()
    fig.savefig(sys.argv[3], dpi=80)


if __name__ == "__main__":
    main()
