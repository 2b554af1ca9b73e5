"""User-defined controllers in Python on the single point and the vehicle (issue 7)."""

import math

import numpy as np
import pytest

import maglev
from conftest import SCENARIOS
from reference_controllers import PyPidSat, PyRobustPi

SP_PID = SCENARIOS / "single_point_pid_sine.toml"
SP_ROBUST = SCENARIOS / "single_point_robustpi_sine.toml"
VEH_PID = SCENARIOS / "paper/straight_sine_pidsat.toml"
VEH_ROBUST = SCENARIOS / "paper/straight_sine_robustpi.toml"
SHORT_SP = ["sim.duration=2.5"]
SHORT_VEH = ["sim.duration=0.6", "sim.metrics_from=0.3", "track.start_time=0.2"]


# RobustPI telemetry (b_hat, adaptive gain and share) is the built-in controller's: a unit with a
# user law reads 0 there, in the columns and in metrics.controller (b_hat_front_final, ...).
TELEMETRY = ("b_hat_front_final", "adaptive_share_front_final", "custom_units")


def metrics_without_custom(r, telemetry):
    m = dict(r.metrics)
    skip = TELEMETRY if telemetry else ("custom_units",)
    m["controller"] = {k: v for k, v in m["controller"].items() if k not in skip}
    return m


def assert_same_run(a, b, skip_columns=(), telemetry=False):
    assert a.status == b.status
    # Bit for bit (1e-12 was asked).
    assert metrics_without_custom(a, telemetry) == metrics_without_custom(b, telemetry)
    assert a.events == b.events
    assert a.columns == b.columns
    for c in a.columns:
        if c not in skip_columns:
            assert np.array_equal(a[c], b[c]), c


@pytest.mark.parametrize("path, ref", [(SP_PID, PyPidSat), (SP_ROBUST, PyRobustPi)],
                         ids=["pidsat", "robustpi"])
def test_python_reimplementation_equals_builtin_single_point(path, ref):
    sc = maglev.load(path, set=SHORT_SP)
    builtin = maglev.run(sc)
    ctrl = ref(sc)
    custom = maglev.run(sc, controllers=ctrl)  # one object: the single point's only unit
    assert custom.metrics["controller"]["custom_units"] == ["unit"]
    skip = [c for c in sc.columns() if c.startswith(("b_hat", "adaptive"))]
    assert all(np.all(custom[c] == 0.0) for c in skip)
    assert_same_run(custom, builtin, skip, telemetry=True)
    if isinstance(ctrl, PyPidSat):
        steps = round(sc["sim.duration"] / sc["sim.control_period"]) + 1
        assert ctrl.calls == steps
        assert abs(custom.metrics["e_rms_front_mm"] - builtin.metrics["e_rms_front_mm"]) <= 1e-12


def test_python_pidsat_on_every_vehicle_unit():
    sc = maglev.load(VEH_PID, set=SHORT_VEH)
    builtin = maglev.run(sc)
    custom = maglev.run(sc, controllers=lambda index, name: PyPidSat(sc))  # a factory
    assert custom.metrics["controller"]["custom_units"] == sc.units
    assert_same_run(custom, builtin)


def test_mixed_units_on_the_vehicle():
    """User laws on some units, the built-in controller on the others."""
    sc = maglev.load(VEH_ROBUST, set=SHORT_VEH)
    builtin = maglev.run(sc)
    chosen = {"3R_rear": PyRobustPi(sc), 7: PyRobustPi(sc)}  # by name and by index
    mixed = maglev.run(sc, controllers=chosen)
    assert mixed.metrics["controller"]["custom_units"] == [sc.units[7], "3R_rear"]
    assert mixed.metrics["controller"]["b_hat_front_final"] == builtin.metrics["controller"]["b_hat_front_final"]
    assert_same_run(mixed, builtin)  # default columns: b_hat of the front units only


def test_a_different_law_changes_the_result_on_that_unit_only():
    sc = maglev.load(VEH_PID, set=SHORT_VEH)

    class Stiffer(PyPidSat):
        def __init__(self, sc):
            super().__init__(sc)
            self.kp *= 1.5

    base = maglev.run(sc)
    r = maglev.run(sc, controllers={"1L_rear": Stiffer(sc)})
    assert r.metrics["units"]["1L_rear"] != base.metrics["units"]["1L_rear"]
    assert r.status == "ok" and not r.failure


def test_measurement_and_reset():
    sc = maglev.load(SP_PID, set=["sim.duration=2.1"])
    seen = []

    class Probe(PyPidSat):
        def reset(self):
            super().reset()
            seen.clear()
            seen.append("reset")

        def update(self, m):
            if len(seen) < 4:
                seen.append((m.t, m.gap, m.gap_rate))
            return super().update(m)

    maglev.run(sc, controllers={"unit": Probe(sc)})
    assert seen[0] == "reset"
    assert seen[1] == (0.0, 0.02, 0.0)  # at rest on the skids
    assert abs(seen[2][0] - 1e-4) < 1e-15 and abs(seen[3][0] - 2e-4) < 1e-15
    m = maglev.Measurement(t=1.0, gap=0.01, gap_rate=-0.1)
    assert (m.t, m.gap, m.gap_rate) == (1.0, 0.01, -0.1) and "gap=0.01" in repr(m)


def test_plain_function_and_clamping():
    sc = maglev.load(SP_PID, set=["sim.duration=2.1", "output.columns=t,current"])
    r = maglev.run(sc, controllers={0: lambda m: 1e6})  # clamped to controller.current_max
    assert np.all(r["current"] == sc["controller.current_max"])
    r = maglev.run(sc, controllers={0: lambda m: -5})
    assert np.all(r["current"] == 0.0) and r.events["counts"]["current_lower_limit"] == 1


def test_nan_command_makes_the_run_diverge():
    sc = maglev.load(SP_PID, set=["sim.duration=2.1"])
    r = maglev.run(sc, controllers=lambda i, name: (lambda m: math.nan if m.t > 0.5 else 30.0))
    assert r.status == "diverged" and r.failure and r.events["counts"]["non_finite"] == 1


def test_exception_in_update_propagates(tmp_path):
    sc = maglev.load(SP_PID, set=["sim.duration=2.1"])

    class Broken:
        def update(self, m):
            if m.t > 0.01:
                raise ZeroDivisionError("my controller broke")
            return 30.0

    with pytest.raises(ZeroDivisionError, match="my controller broke"):
        maglev.run(sc, controllers=Broken(), out_dir=tmp_path / "o")
    assert not (tmp_path / "o" / "timeseries.csv").exists()
    assert not (tmp_path / "o" / "metrics.json").exists()
    assert [p for p in (tmp_path / "o").iterdir()] == []  # the temporary CSV is removed
    # And the module still works afterwards.
    assert maglev.run(sc).status == "ok"


def test_bad_return_value():
    sc = maglev.load(SP_PID, set=["sim.duration=2.1"])

    class NoReturn:
        def update(self, m):
            pass

    with pytest.raises(TypeError, match=r"controller of unit 'unit': update\(\) must return a number .* NoneType"):
        maglev.run(sc, controllers=NoReturn())


def test_bad_controller_arguments():
    veh = maglev.load(VEH_PID, set=SHORT_VEH)
    with pytest.raises(maglev.UnknownUnitError, match="unknown unit '1L_frnt'; did you mean '1L_front'"):
        maglev.run(veh, controllers={"1L_frnt": PyPidSat(veh)})
    with pytest.raises(KeyError, match="unit index 20 out of range"):
        maglev.run(veh, controllers={20: PyPidSat(veh)})
    with pytest.raises(TypeError, match="one controller object for a plant with 20 units"):
        maglev.run(veh, controllers=PyPidSat(veh))
    shared = PyPidSat(veh)
    with pytest.raises(ValueError, match="the same controller object is given for units '1L_front' and '1L_rear'"):
        maglev.run(veh, controllers={0: shared, 1: shared})
    with pytest.raises(ValueError, match="more than one controller"):
        maglev.run(veh, controllers={0: PyPidSat(veh), "1L_front": PyPidSat(veh)})
    with pytest.raises(TypeError, match="has no update"):
        maglev.run(veh, controllers={0: 3})


def test_plain_function_as_the_controllers_argument():
    # docs/python.md 4.1: a plain function m -> current is a controller; for the single point it
    # may be given as `controllers` itself (issue 20: it used to be called as a factory).
    sc = maglev.load(SP_PID, set=["sim.duration=2.1"])
    law = PyPidSat(sc)
    want = maglev.run(sc, controllers={"unit": PyPidSat(sc)})
    law.reset()
    got = maglev.run(sc, controllers=lambda m: law.update(m))
    assert_same_run(got, want)
    got = maglev.run(sc, controllers=PyPidSat(sc).update)  # a bound method is such a function too
    assert_same_run(got, want)

    def law2(m, scale=1.0):  # optional extra arguments are fine
        return 30.0 * scale

    assert maglev.run(sc, controllers=law2).metrics["controller"]["custom_units"] == ["unit"]
    # A two-argument function is still a factory.
    assert maglev.run(sc, controllers=lambda i, name: PyPidSat(sc)).status == "ok"
    veh = maglev.load(VEH_PID, set=SHORT_VEH)
    with pytest.raises(TypeError, match="one plain function m -> current for a plant with 20 units"):
        maglev.run(veh, controllers=lambda m: 40.0)
    with pytest.raises(TypeError, match="requires 3"):
        maglev.run(sc, controllers=lambda a, b, c: None)
    with pytest.raises(TypeError, match="a function of 2 required arguments"):
        maglev.run(sc, controllers={"unit": lambda a, b: 30.0})


def test_a_class_instead_of_an_instance_says_so():
    sc = maglev.load(SP_PID, set=["sim.duration=2.1"])

    class PD:
        def __init__(self, kp=9000.0):
            self.kp = kp

        def update(self, m):
            return 28.4 + self.kp * (m.gap - 0.010)

    with pytest.raises(TypeError, match=r"controllers is the class PD, not an instance of it: pass PD\(\.\.\.\)"):
        maglev.run(sc, controllers=PD)
    with pytest.raises(TypeError, match=r"the controller of unit 'unit' is the class PD, not an instance"):
        maglev.run(sc, controllers={"unit": PD})
    with pytest.raises(TypeError, match=r"the controller of unit '1L_front' is the class PD"):
        maglev.run(maglev.load(VEH_PID, set=SHORT_VEH), controllers=lambda i, name: PD)
    assert maglev.run(sc, controllers=PD()).status == "ok"
