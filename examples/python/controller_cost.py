#!/usr/bin/env python3
"""What a controller written in Python costs: wall time of the same run with the built-in PIDSAT
and with Python laws (a constant, i.e. the call overhead alone, and a PIDSAT re-implementation),
on the single point and on the vehicle; the best of --repeat runs each. docs/python.md quotes it.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/controller_cost.py
"""

import argparse
import pathlib
import threading
import time

import maglev

ROOT = pathlib.Path(__file__).resolve().parents[2]


class Constant:
    """The cheapest law: the measured time is the binding's overhead (GIL, Measurement, call)."""

    def __init__(self, current):
        self.current = current

    def reset(self):
        pass

    def update(self, m):
        return self.current


class PidSat:
    """PIDSAT in Python, operation for operation as control/pidsat.cc (same results, bit for bit)."""

    def __init__(self, sc):
        self.kp, self.ki, self.kd = (sc["controller.pidsat." + k] for k in ("kp", "ki", "kd"))
        self.ff, self.target = sc.feedforward_current(), sc["sim.target_gap"]
        self.period, self.current_max = sc["sim.control_period"], sc["controller.current_max"]
        self.integral = 0.0

    def reset(self):
        self.integral = 0.0

    def update(self, m):
        e = m.gap - self.target
        cur = self.ff + self.kp * e + self.ki * self.integral + self.kd * m.gap_rate
        clamped = False
        if cur > self.current_max:
            cur, clamped = self.current_max, True
        if cur < 0.0:
            cur, clamped = 0.0, True
        if not clamped:
            self.integral += e * self.period
        return cur


def best_wall(sc, repeat, controllers=None):
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        maglev.run(sc, controllers=controllers, series=False)
        best = min(best, time.perf_counter() - t)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--duration", type=float, default=None, help="run length [s] (default: the scenarios')")
    a = ap.parse_args()
    cases = [("single point", ROOT / "scenarios" / "single_point_pid_sine.toml", 5.0),
             ("vehicle", ROOT / "scenarios" / "paper" / "straight_sine_pidsat.toml", 3.0)]
    print(f"{'plant':14}{'law':26}{'wall [ms]':>10}{'ns/update':>11}{'slowdown':>10}")
    for plant, path, duration in cases:
        sc = maglev.load(path)
        sc["sim.duration"] = a.duration or duration
        sc["sim.metrics_from"] = min(sc["sim.metrics_from"], sc["sim.duration"] / 2)
        n = len(sc.units) * (round(sc["sim.duration"] / sc["sim.control_period"]) + 1)
        base = best_wall(sc, a.repeat)
        print(f"{plant:14}{'PIDSAT (C++)':26}{base * 1e3:10.1f}{'':>11}{1.0:10.2f}")
        i0 = sc.feedforward_current()
        for label, make in [("constant (Python)", lambda i, name: Constant(i0)),
                            ("PIDSAT (Python)", lambda i, name: PidSat(sc)),
                            ("PIDSAT (Python), 1 unit", {0: PidSat(sc)})]:
            if plant == "single point" and isinstance(make, dict):
                continue
            calls = n if callable(make) else n // len(sc.units)
            w = best_wall(sc, a.repeat, make)
            print(f"{plant:14}{label:26}{w * 1e3:10.1f}{(w - base) / calls * 1e9:11.0f}{w / base:10.2f}")

    # The same Python PIDSAT while another Python thread spins: every update() waits for the GIL.
    sc = maglev.load(cases[0][1])
    sc["sim.duration"] = a.duration or 5.0
    sc["sim.metrics_from"] = min(sc["sim.metrics_from"], sc["sim.duration"] / 2)
    n = round(sc["sim.duration"] / sc["sim.control_period"]) + 1
    stop = False

    def spin():
        x = 0
        while not stop:
            x += 1

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    base = best_wall(sc, 1)
    w = best_wall(sc, 1, {0: PidSat(sc)})
    stop = True
    th.join()
    print(f"{'single point':14}{'PIDSAT (Python), busy thread':26}{w * 1e3:10.1f}"
          f"{(w - base) / n * 1e9:11.0f}{w / base:10.2f}")
    m = maglev.Measurement(0.0, 0.0101, 0.001)
    law = PidSat(sc)
    t = time.perf_counter()
    for _ in range(n):
        law.update(m)
    print(f"(PidSat.update called from a Python loop: {(time.perf_counter() - t) / n * 1e9:.0f} ns per call)")


if __name__ == "__main__":
    main()
