"""Issue 16 from Python: runs from two threads into one folder leave one run's pair; every public
model function propagates NaN and infinity as NaN (or raises), never a plausible number; the
Sperling index of extreme values is finite and of a record without a band bin is an error that
says why; outputs that cannot be written raise OSError naming the file."""

import json
import math
import os
import threading

import numpy as np
import pytest

import maglev
from conftest import SCENARIOS, read_csv

NAN, INF = float("nan"), float("inf")


def test_case2_two_threads_into_one_out_dir_leave_one_runs_pair(tmp_path):
    # 3-s runs with every column, different kp, the same out_dir, from two threads at once.
    base = SCENARIOS / "single_point_pid_sine.toml"
    sets = {kp: ["sim.duration=3", "sim.metrics_from=2", "output.columns=all", f"controller.pidsat.kp={kp}"]
            for kp in (5000, 7000)}
    alone = {kp: maglev.run(base, set=s) for kp, s in sets.items()}
    out = tmp_path / "same"
    for trial in range(3):
        errors, results = [], {}

        def work(kp):
            try:
                results[kp] = maglev.run(base, out_dir=out, set=sets[kp])
            except Exception as e:  # noqa: BLE001 - the test reports it
                errors.append(f"kp={kp}: {type(e).__name__}: {e}")

        threads = [threading.Thread(target=work, args=(kp,)) for kp in sets]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert errors == [], errors  # was "cannot rename" in one of the threads
        with open(out / "metrics.json") as f:
            report = json.load(f)
        kp = int(report["scenario"]["controller"]["pidsat"]["kp"])
        series = read_csv(out / "timeseries.csv")  # was a malformed, interleaved row
        assert list(series) == alone[kp].columns
        for col in alone[kp].columns:
            assert np.array_equal(series[col], alone[kp][col]), f"trial {trial}: {col} is not kp={kp}'s"
        assert report["run"]["timeseries"]["bytes"] == os.path.getsize(out / "timeseries.csv")
        assert [n for n in os.listdir(out) if ".tmp." in n] == []


def test_case11_sperling_of_extreme_values_is_finite():
    w = maglev.sperling_index([1e200, -1e200] * 50, 1000)
    assert math.isfinite(w) and w > 1e50  # was inf
    # W of c x is c^0.3 W of x, exactly as the scaling promises (up to rounding).
    x = np.sin(2 * np.pi * 10 * np.arange(2000) / 1000.0)
    for c in (1e-310, 1e-200, 1e200, 1.7e308 / 2):
        assert maglev.sperling_index(c * x, 1000) == pytest.approx(c ** 0.3 * maglev.sperling_index(x, 1000), rel=1e-9)
    f, a = maglev.amplitude_spectrum([1e308, -1e308] * 4, 10.0)
    assert np.all(np.isfinite(a)) and a[-1] == pytest.approx(1e308)


def test_case12_sperling_without_a_band_bin_says_why():
    with pytest.raises(ValueError, match="no spectral bin lies in the band 0.5-40 Hz"):
        maglev.sperling_index([1.0, 2.0, 3.0, 4.0], 1e6)  # was 0.0, "excellent"
    with pytest.raises(ValueError, match="no spectral bin"):
        maglev.sperling_index(np.sin(np.arange(4000) * 0.1), 1e6, method="segmented")
    r = maglev.run(SCENARIOS / "single_point_pid_sine.toml",
                   set=["sim.dt=1e-5", "sim.control_period=1e-5", "output.every=1e-5", "sim.duration=0.05",
                        "sim.metrics_from=0.04"])
    assert r.metrics["W"] is None and r.metrics["W_rating"] is None
    assert "no spectral bin" in r.metrics["not_computed"]["W"]


# Every public model function with a NaN or infinite argument: NaN out, or ValueError.
FL = maglev.ForceLaw()
PROFILE = maglev.random_profile(0.0, 10.0)
NAN_OUT = {
    "force gap": lambda v: maglev.force(v, 10.0),
    "force current": lambda v: maglev.force(0.01, v),
    "force phi": lambda v: maglev.force(0.01, 10.0, v),
    "xi": lambda v: maglev.xi(v, 10.0),
    "peak_current": lambda v: maglev.peak_current(v),
    "equilibrium_current gap": lambda v: maglev.equilibrium_current(v, 1000.0),
    "equilibrium_current load": lambda v: maglev.equilibrium_current(0.01, v),
    "eddy_factor_lead speed": lambda v: maglev.eddy_factor_lead(v),
    "eddy_factor_lead tau": lambda v: maglev.eddy_factor_lead(10.0, time_constant=v),
    "sperling_weight": lambda v: maglev.sperling_weight(v),
    "german_low_psd": lambda v: maglev.german_low_psd(v),
    "rail_profile rail": lambda v: maglev.rail_profile(maglev.Scenario(), np.array([v]))[0][0],
    "rail_profile geometry": lambda v: maglev.rail_profile(maglev.Scenario(), np.array([v]), part="geometry")[0][0],
    "SampledProfile": lambda v: PROFILE(v),
    "SampledProfile.slope": lambda v: PROFILE.slope(v),
}
RAISES = {
    "deep_saturation": lambda v: FL.deep_saturation(v, 10.0),
    "out_of_fit": lambda v: FL.out_of_fit(0.01, v),
    "sperling_index sample": lambda v: maglev.sperling_index([1.0, v, 3.0, 4.0] * 100, 100.0),
    "sperling_index fs": lambda v: maglev.sperling_index([1.0, 2.0, 3.0, 4.0] * 100, v),
    "sperling_index band": lambda v: maglev.sperling_index([1.0, 2.0, 3.0, 4.0] * 100, 100.0, f_max=v),
    "amplitude_spectrum": lambda v: maglev.amplitude_spectrum([1.0, v, 3.0], 10.0),
    "random_profile": lambda v: maglev.random_profile(0.0, v),
    "natural_rms": lambda v: maglev.natural_rms(A_v=v),
    "Scenario value": lambda v: maglev.Scenario().__setitem__("sim.duration", v),
}


@pytest.mark.parametrize("value", [NAN, INF, -INF], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("name", sorted(NAN_OUT))
def test_nan_and_inf_are_propagated(name, value):
    out = float(np.asarray(NAN_OUT[name](value)))
    assert math.isnan(out), f"{name}({value}) = {out}, a plausible number"


@pytest.mark.parametrize("value", [NAN, INF, -INF], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("name", sorted(RAISES))
def test_nan_and_inf_are_rejected(name, value):
    with pytest.raises(ValueError):
        RAISES[name](value)


def test_sperling_rating_of_nan_is_an_error_not_fail():
    with pytest.raises(ValueError, match="NaN"):
        maglev.sperling_rating(NAN)  # was "fail"
    assert maglev.sperling_rating(INF) == "fail"


def test_random_profile_work_is_bounded():
    with pytest.raises(ValueError, match="raise max_terms"):
        maglev.random_profile(0.0, 1e5, bands=100000, grid=1e-4, lambda_min=0.01)


def test_outputs_that_cannot_be_written_raise_oserror(tmp_path):
    (tmp_path / "o" / "metrics.json").mkdir(parents=True)
    with pytest.raises(OSError, match="metrics.json: cannot write the result there: it exists and is a directory"):
        maglev.run(SCENARIOS / "single_point_pid_sine.toml", out_dir=tmp_path / "o",
                   set=["sim.duration=0.2", "sim.metrics_from=0.1"])
    assert not (tmp_path / "o" / "timeseries.csv").exists()
    with pytest.raises(OSError, match="cannot create"):
        maglev.Scenario().save(str(tmp_path / "no" / "such" / "s.toml"))
    maglev.Scenario().save(str(tmp_path / "s.toml"))
    assert maglev.load(tmp_path / "s.toml") == maglev.Scenario()
    assert [n for n in os.listdir(tmp_path) if ".tmp." in n] == []
