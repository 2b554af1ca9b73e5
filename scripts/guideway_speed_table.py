#!/usr/bin/env python3
"""The speed sweep's table for docs/guideway.md (study 2): per speed and controller the DAF,
the largest midspan deflection and midspan acceleration of the four spans, and the leading
unit's max|e| and the body's W on the spans beside the rigid guideway's, from the sweep's
results.csv (`maglev sweep sweeps/guideway_speed.toml`). Writes Markdown to stdout.

    python3 scripts/guideway_speed_table.py out/guideway_speed/results.csv
"""
import csv
import sys


def main(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    by = {}
    for r in rows:
        kmh = round(float(r["track.speed"]) * 3.6, 2)
        by[(r["controller.type"], r["guideway.type"], kmh)] = r
    speeds = sorted({k[2] for k in by})
    ctls = [c for c in ("pidsat", "robustpi") if any(k[0] == c for k in by)]
    name = {"pidsat": "PIDSAT", "robustpi": "RobustPI"}
    head = "| v [km/h] |"
    rule = "|---|"
    for c in ctls:
        n = name[c]
        head += (f" {n} DAF | {n} max w(L/2) [mm] | {n} max w''(L/2) [m/s^2] |"
                 f" {n} max\\|e\\| 1L front [mm], spans / rigid | {n} W, spans / rigid |")
        rule += "---|---|---|---|---|"
    print(head)
    print(rule)
    for v in speeds:
        line = f"| {v:g} |"
        for c in ctls:
            s, g = by.get((c, "spans", v)), by.get((c, "rigid", v))
            if s is None:
                line += " - | - | - | - | - |"
                continue
            e_r = f"{float(g['max_e_front_mm']):.2f}" if g else "-"
            w_r = f"{float(g['W']):.2f}" if g else "-"
            line += (f" {float(s['daf']):.4f} | {float(s['max_midspan_mm']):.3f} |"
                     f" {float(s['peak_midspan_accel']):.3f} |"
                     f" {float(s['max_e_front_mm']):.2f} / {e_r} | {float(s['W']):.2f} / {w_r} |")
        print(line)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: guideway_speed_table.py RESULTS_CSV")
    main(sys.argv[1])
