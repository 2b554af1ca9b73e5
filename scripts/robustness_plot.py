#!/usr/bin/env python3
"""Figures of `maglev robustness --out DIR` (issue 17): reads DIR/robustness.json and the run
folders it names, writes DIR/figures/*.png. Called by the command (unless --no-figures); by hand:

    /usr/bin/python3 scripts/robustness_plot.py DIR

Only matplotlib and numpy (Debian's python3-matplotlib); the numbers are the runs' own.
"""

import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {"pidsat": "#1f77b4", "robustpi": "#d62728"}
NAMES = {"pidsat": "PIDSAT", "robustpi": "RobustPI"}


def read_csv(path, want=None):
    with open(path, newline="") as f:
        rows = csv.reader(row for row in f if not row.startswith("#"))
        header = next(rows)
        idx = [i for i, h in enumerate(header) if want is None or h in want]
        data = [[] for _ in idx]
        for r in rows:
            for k, i in enumerate(idx):
                data[k].append(float(r[i]))
    return {header[i]: np.array(data[k]) for k, i in enumerate(idx)}


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("wrote", path)


def bars(study, rows, out):
    """max|e| front and rear per condition and controller, one panel per case (log scale)."""
    cases = [c["name"] for c in study["cases"]]
    fig, axes = plt.subplots(len(cases), 1, figsize=(11, 3.3 * len(cases)), squeeze=False)
    for ax, case in zip(axes[:, 0], cases):
        rs = [r for r in rows if r["case"] == case]
        conds = []
        for r in rs:
            if r["condition"] not in conds:
                conds.append(r["condition"])
        x = np.arange(len(conds))
        for k, ctrl in enumerate(["pidsat", "robustpi"]):
            for j, (key, hatch) in enumerate([("max_e_front_mm", None), ("max_e_rear_mm", "//")]):
                vals = []
                for c in conds:
                    m = [r for r in rs if r["condition"] == c and r["controller"] == ctrl]
                    vals.append(m[0][key] if m and m[0][key] is not None else np.nan)
                pos = x + (2 * k + j - 1.5) * 0.2
                ax.bar(pos, vals, 0.2, color=COLORS[ctrl], alpha=1.0 if j == 0 else 0.55, hatch=hatch,
                       label=f"{NAMES[ctrl]} {'front' if j == 0 else 'rear'}")
                for p, c, v in zip(pos, conds, vals):
                    m = [r for r in rs if r["condition"] == c and r["controller"] == ctrl]
                    if j == 0 and m and m[0]["verdict"] == "fails":
                        ax.text(p + 0.1, (v if np.isfinite(v) else 1) * 1.08, "x", ha="center",
                                color=COLORS[ctrl], fontsize=9, fontweight="bold")
        ax.axhline(8.0, color="0.4", lw=0.8, ls=":")
        ax.text(len(conds) - 0.5, 8.4, "8 mm: the verdict's limit (skids at +10 mm, rail at -8 mm)",
                ha="right", fontsize=7, color="0.3")
        ax.set_yscale("log")
        ax.set_ylim(0.1, 30)
        ax.set_xticks(x)
        ax.set_xticklabels(conds, rotation=25, ha="right", fontsize=8)
        ax.set_ylabel("max|e| [mm]")
        label = next(c["label"] for c in study["cases"] if c["name"] == case)
        ax.set_title(f"{case}: {label}  (x: fails)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4, loc="upper left")
    fig.tight_layout()
    save(fig, out, "robustness_max_error.png")


def run_dir(study_out, case, cond, ctrl):
    return os.path.join(study_out, "runs", f"{case}__{cond}__{ctrl}")


def traces(study_out, case, cond, cols, title, name, out, t_range=None, scale=None, ylabels=None):
    """Time series of `cols` for both controllers under one condition."""
    fig, axes = plt.subplots(len(cols), 1, figsize=(10, 2.4 * len(cols)), sharex=True, squeeze=False)
    for ctrl in ["pidsat", "robustpi"]:
        d = run_dir(study_out, case, cond, ctrl)
        path = os.path.join(d, "timeseries.csv")
        if not os.path.exists(path):
            continue
        ts = read_csv(path, set(["t"] + [c for group in cols for c in group]))
        t = ts["t"]
        sel = np.ones_like(t, dtype=bool) if t_range is None else (t >= t_range[0]) & (t <= t_range[1])
        for ax, group, s in zip(axes[:, 0], cols, scale or [1.0] * len(cols)):
            for k, c in enumerate(group):
                if c in ts:
                    ax.plot(t[sel], s * ts[c][sel], color=COLORS[ctrl], lw=1.0,
                            ls="-" if k == 0 else "--", label=f"{NAMES[ctrl]} {c}")
    for ax, lab in zip(axes[:, 0], ylabels or [""] * len(cols)):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="best")
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(title, fontsize=9)
    fig.tight_layout()
    save(fig, out, name)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    study_out = sys.argv[1]
    with open(os.path.join(study_out, "robustness.json")) as f:
        study = json.load(f)
    rows = study["rows"]
    out = os.path.join(study_out, "figures")
    os.makedirs(out, exist_ok=True)
    bars(study, rows, out)
    have = {(r["case"], r["condition"]) for r in rows}
    if ("straight_sine", "amplifier_off") in have:
        traces(study_out, "straight_sine", "amplifier_off",
               [["gap_1L_front", "gap_1L_rear"], ["current_1L_front", "current_1L_rear"]],
               "straight sine, coil model: unit 1L_front's amplifier off at 5 s (solid: it, dashed: "
               "its module neighbour 1L_rear)", "robustness_amplifier_off.png", out, (4.5, 7.0),
               [1e3, 1.0], ["gap [mm]", "current [A]"])
    if ("straight_sine", "sensor_stuck") in have:
        traces(study_out, "straight_sine", "sensor_stuck",
               [["gap_1L_front", "gap_1L_rear"], ["current_1L_front", "current_1L_rear"]],
               "straight sine: unit 1L_front's gap sensor stuck at 5 s", "robustness_sensor_stuck.png",
               out, (4.5, 7.0), [1e3, 1.0], ["gap [mm]", "current [A]"])
    for cond in ["sensors_difference", "sensors_observer"]:
        if ("straight_sine", cond) in have:
            traces(study_out, "straight_sine", cond,
                   [["gap_rate_meas_1L_front", "gap_rate_1L_front"], ["current_1L_front"]],
                   f"straight sine, {cond}: the rate the controller sees (solid) and the true rate "
                   "(dashed), unit 1L_front", f"robustness_{cond}.png", out, (5.0, 5.3),
                   [1.0, 1.0], ["gap rate [m/s]", "current [A]"])
    for cond in ["payload_plus15", "payload_plus30_front", "payload_minus20"]:
        if ("straight_sine", cond) in have:
            traces(study_out, "straight_sine", cond, [["gap_1L_front", "gap_1L_rear"], ["current_1L_front"]],
                   f"straight sine, {cond}: payload boarding from 3 s over 1 s", f"robustness_{cond}.png",
                   out, None, [1e3, 1.0], ["gap [mm]", "current [A]"])
    if ("single_point", "mass_plus20") in have:
        traces(study_out, "single_point", "mass_plus20", [["gap"], ["current"]],
               "single point 20 % heavier than the controllers' model", "robustness_mass_plus20.png",
               out, None, [1e3, 1.0], ["gap [mm]", "current [A]"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
