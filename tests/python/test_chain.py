"""The levitation chain from Python (issue 17): the measurement's new fields and voltage-mode
controllers (SPEC 9-10)."""

import math

import numpy as np
import pytest

import maglev
from conftest import SCENARIOS

SP_PID = SCENARIOS / "single_point_pid_sine.toml"


def test_measurement_fields():
    m = maglev.Measurement(t=1.0, gap=0.01, gap_rate=-0.1, accel=0.5, current=28.0)
    assert (m.t, m.gap, m.gap_rate, m.accel, m.current) == (1.0, 0.01, -0.1, 0.5, 28.0)
    assert "accel=0.5" in repr(m) and "current=28.0" in repr(m)
    assert maglev.Measurement().accel == 0.0


def test_controller_sees_acceleration_and_current():
    # A Python PD with the feedforward: what it is given matches the recorded columns (with the
    # ideal actuator the current it reads is the one held over the previous period).
    sc = maglev.load(SP_PID, set=["sim.duration=1.0", "sim.metrics_from=0.5", "output.every=1e-4",
                                  "output.columns=accel,current"])
    seen = []

    def pd(m):
        seen.append((m.t, m.accel, m.current))
        return 28.38 + 6000.0 * (m.gap - 0.010) + 60.0 * m.gap_rate

    r = maglev.run(sc, controllers={"unit": pd})
    t, accel, current = map(np.array, zip(*seen))
    assert np.array_equal(t, r["t"])
    # The current at sample n is what was held over the step before it.
    assert np.array_equal(current[1:], r["current"][:-1]) and current[0] == 0.0
    # The acceleration at sample n is the derivative at t_n with those currents: at t = 0, no
    # current, the skid not yet compressed, g; later it differs from the recorded acceleration
    # (the derivative with the new command) by the effect of one command change.
    assert accel[0] == 9.81
    assert np.max(np.abs(accel[200:] - r["accel"][200:])) < 0.5 * np.max(np.abs(r["accel"][200:]))


def test_voltage_mode_python_controller():
    # A cascade written in Python: PD on the gap for a current command, then a P current loop
    # returning the chopper voltage; the chopper clamps it to +-U_dc.
    sc = maglev.load(SP_PID, set=["actuator.type=voltage", "sim.duration=2.0", "sim.metrics_from=1.5",
                                  "output.columns=gap,current,voltage,current_cmd"])

    class Cascade:
        def reset(self):
            self.calls = 0

        def update(self, m):
            self.calls += 1
            i_cmd = min(max(28.38 + 6000.0 * (m.gap - 0.010) + 60.0 * m.gap_rate, 0.0), 100.0)
            return 400.0 * (i_cmd - m.current) + 28.38  # ~R I at the operating point

    ctrl = Cascade()
    r = maglev.run(sc, controllers={"unit": ctrl})
    assert r.status == "ok" and not r.failure
    assert ctrl.calls == round(2.0 / 1e-4) + 1
    assert r.metrics["controller"]["custom_units"] == ["unit"]
    assert np.max(np.abs(r["voltage"])) <= 330.0
    assert np.max(r["voltage"]) == 330.0  # lift-off at the chopper's limit
    assert abs(r["gap"][-1] - 0.010) < 5e-4
    assert r.metrics["units"]["unit"]["peak_voltage"] <= 330.0
    assert r.metrics["chain"]["actuator"]["type"] == "voltage"


def test_voltage_mode_needs_a_user_controller():
    sc = maglev.load(SP_PID, set=["actuator.type=voltage", "sim.duration=0.1", "sim.metrics_from=0"])
    with pytest.raises(ValueError, match="voltage"):
        maglev.run(sc)


def test_real_sensors_reach_the_python_controller():
    # With sensor.type = "real" the controller sees the noisy, quantised, delayed gap that the
    # gap_meas column records, and the observer's rate.
    sc = maglev.load(SP_PID, set=["sim.duration=1.0", "sim.metrics_from=0.5", "output.every=1e-4",
                                  "sensor.type=real", "sensor.rate=observer",
                                  "output.columns=gap_meas,gap_rate_meas,accel_meas,current_meas"])
    seen = []

    def pd(m):
        seen.append((m.gap, m.gap_rate, m.accel, m.current))
        return 28.38 + 6000.0 * (m.gap - 0.010) + 60.0 * m.gap_rate

    r = maglev.run(sc, controllers={"unit": pd})
    gap, rate, accel, current = map(np.array, zip(*seen))
    assert np.array_equal(gap, r["gap_meas"]) and np.array_equal(rate, r["gap_rate_meas"])
    assert np.array_equal(accel, r["accel_meas"]) and np.array_equal(current, r["current_meas"])
    q = 0.03 / 4096
    assert np.all(gap == q * np.round(gap / q))  # the quantiser's whole steps


def test_fault_list_from_python():
    sc = maglev.load(SP_PID, set=["sim.duration=2.5", "actuator.type=coil"])
    assert sc["fault"] == []
    sc["fault"] = [{"kind": "amplifier_off", "unit": "unit", "time": 2.2}]
    assert sc["fault"][0]["kind"] == "amplifier_off" and sc["fault"][0]["time"] == 2.2
    assert sc.to_dict(flat=True)["fault"] == sc["fault"]
    r = maglev.run(sc)
    assert r.events["faults"][0]["place"] == "unit" and r.events["faults"][0]["time"] == 2.2
    assert r["current"][-1] == 0.0  # the current decayed through the diodes
    with pytest.raises(maglev.ConfigError, match=r"fault\[1\]\.unit"):
        sc["fault"] = [{"kind": "amplifier_off", "time": 1.0}]
    with pytest.raises(TypeError):
        sc["fault"] = {"kind": "amplifier_off"}
