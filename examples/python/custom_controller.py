#!/usr/bin/env python3
"""A controller written in Python on our plants: a plain PD law, I = I0 + kP e + kD e', compared
with the built-in PIDSAT and RobustPI on the same scenario, and what the Python law costs.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/custom_controller.py
    ... custom_controller.py --plant vehicle          # the PD on all 20 units of the vehicle
    ... custom_controller.py --duration 2.5           # a short version (the tests run this)
"""

import argparse
import pathlib

import maglev

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = {
    "single_point": ROOT / "scenarios" / "single_point_robustpi_sine.toml",
    "vehicle": ROOT / "scenarios" / "paper" / "straight_sine_robustpi.toml",
}


class PD:
    """Plain PD around the static current: I = I0 + kp (gap - target) + kd gap_rate [A].

    No integral, no anti-windup: the amplifier clamps the output to [0, controller.current_max].
    """

    def __init__(self, static_current, target_gap, kp=9000.0, kd=90.0):
        self.i0, self.target, self.kp, self.kd = static_current, target_gap, kp, kd

    def reset(self):
        pass  # no state

    def update(self, m):
        return self.i0 + self.kp * (m.gap - self.target) + self.kd * m.gap_rate


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=sorted(SCENARIO), default="single_point")
    ap.add_argument("--duration", type=float, help="shorten the runs to this many seconds")
    ap.add_argument("--kp", type=float, default=9000.0, help="PD gain kP [A/m] (default 9000)")
    ap.add_argument("--kd", type=float, default=90.0, help="PD gain kD [A s/m] (default 90)")
    a = ap.parse_args()

    robust = maglev.load(SCENARIO[a.plant])
    if a.duration is not None:
        robust["sim.duration"] = a.duration
        robust["sim.metrics_from"] = min(robust["sim.metrics_from"], a.duration / 2)
    pidsat = robust.copy()
    pidsat["controller.type"] = "pidsat"
    i0 = pidsat.feedforward_current()  # the static-equilibrium current at the target gap

    def pd_for(index, name):  # a factory: one PD per control unit
        return PD(i0, robust["sim.target_gap"], a.kp, a.kd)

    runs = {
        f"PD (Python, kP={a.kp:g}, kD={a.kd:g})": maglev.run(pidsat, controllers=pd_for, series=False),
        "PIDSAT (C++)": maglev.run(pidsat, series=False),
        "RobustPI (C++)": maglev.run(robust, series=False),
    }
    n_units = len(robust.units)
    updates = n_units * (round(robust["sim.duration"] / robust["sim.control_period"]) + 1)
    print(f"{robust['name']} on the {a.plant.replace('_', ' ')}, {robust['sim.duration']:g} s, "
          f"metrics from {robust['sim.metrics_from']:g} s; front unit {robust.units[0]}")
    print(f"{'controller':30}{'max|e| [mm]':>12}{'e_RMS [mm]':>12}{'a_m,RMS':>10}{'W':>8}"
          f"{'I_peak [A]':>12}{'wall [s]':>10}")
    for label, r in runs.items():
        m = r.metrics
        w = "n/a" if m["W"] is None else f"{m['W']:.3f}"
        peak = m["units"][m["front_unit"]]["peak_current"]
        print(f"{label:30}{m['max_e_front_mm']:12.4f}{m['e_rms_front_mm']:12.4f}"
              f"{m['a_m_rms']:10.4f}{w:>8}{peak:12.2f}{r.wall_time:10.3f}"
              + ("   FAILED" if r.failure else ""))
    python_wall = list(runs.values())[0].wall_time
    builtin_wall = runs["PIDSAT (C++)"].wall_time
    print(f"cost of the Python law: {(python_wall - builtin_wall) / updates * 1e9:.0f} ns per update() "
          f"({updates} calls), {python_wall / builtin_wall:.1f}x the built-in PIDSAT run")


if __name__ == "__main__":
    main()
