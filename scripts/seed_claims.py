#!/usr/bin/env python3
"""How often the paper's claims hold across random-track seeds.

Reads the results.csv of `maglev sweep sweeps/paper_random_seeds.toml`, pairs the PIDSAT and
RobustPI runs of each case and seed, applies the claim rules of src/maglev/metrics/table4.cc to
each pair, and prints a Markdown table (and the distribution of the errors).
Standard library only.  Usage: seed_claims.py RESULTS.csv
"""
import csv
import statistics
import sys
from collections import defaultdict

ERRORS = ["max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm"]


def case_of(path):
    name = path.rsplit("/", 1)[-1].removesuffix(".toml")
    case, ctrl = name.rsplit("_", 1)
    return case, ctrl


def pct(values, p):
    v = sorted(values)
    pos = p * (len(v) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (pos - lo) * (v[hi] - v[lo])


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    rows = list(csv.DictReader(open(sys.argv[1])))
    runs = defaultdict(dict)
    not_ok = 0
    for r in rows:
        case, ctrl = case_of(r["scenario"])
        if r["status"] != "ok":
            not_ok += 1
        if r["max_e_front_mm"] == "":
            continue
        runs[(case, r["track.irregularity.seed"])][ctrl] = {k: float(r[k]) for k in ERRORS + ["W", "contacts"]}
    tally = defaultdict(lambda: [0, 0])
    dist = defaultdict(list)
    for (case, seed), pair in sorted(runs.items()):
        if "pidsat" not in pair or "robustpi" not in pair:
            continue
        p, q = pair["pidsat"], pair["robustpi"]
        for k in ERRORS:
            dist[(case, "PIDSAT", k)].append(p[k])
            dist[(case, "RobustPI", k)].append(q[k])
        red = [1 - q[k] / p[k] for k in ERRORS]
        claims = {
            "RobustPI cuts every gap-error figure by > 70 %": all(x > 0.70 for x in red),
            "RobustPI cuts max|e| front by > 70 %": red[0] > 0.70,
            "RobustPI cuts e_RMS front by > 70 %": red[2] > 0.70,
            "RobustPI has the smaller max|e| front": q["max_e_front_mm"] < p["max_e_front_mm"],
            "W < 3 for both controllers": p["W"] < 3 and q["W"] < 3,
            "no contact in the window (both)": p["contacts"] == 0 and q["contacts"] == 0,
        }
        if case.startswith("vcurve"):
            claims["front-rear difference of max|e| falls"] = abs(q["max_e_front_mm"] - q["max_e_rear_mm"]) < abs(
                p["max_e_front_mm"] - p["max_e_rear_mm"])
        else:
            claims["front worse than rear, more so under PIDSAT"] = (
                p["max_e_front_mm"] > p["max_e_rear_mm"] and q["max_e_front_mm"] > q["max_e_rear_mm"]
                and p["max_e_front_mm"] - p["max_e_rear_mm"] > q["max_e_front_mm"] - q["max_e_rear_mm"])
        for name, holds in claims.items():
            tally[(case, name)][0] += int(holds)
            tally[(case, name)][1] += 1
    print(f"runs: {len(rows)}, not ok: {not_ok}\n")
    print("| case | claim | holds in |")
    print("|---|---|---|")
    for (case, name), (h, n) in sorted(tally.items()):
        print(f"| {case} | {name} | {h}/{n} seeds ({100 * h / n:.0f} %) |")
    print("\n| case | controller | figure | mean | std | p5 | p50 | p95 |")
    print("|---|---|---|---|---|---|---|---|")
    for (case, ctrl, k), v in sorted(dist.items()):
        print(f"| {case} | {ctrl} | {k} | {statistics.mean(v):.3f} | {statistics.stdev(v):.3f} | "
              f"{pct(v, .05):.3f} | {pct(v, .5):.3f} | {pct(v, .95):.3f} |")


if __name__ == "__main__":
    main()
