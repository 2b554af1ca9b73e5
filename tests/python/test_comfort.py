"""Ride comfort from Python (SPEC 13, issue 20): maglev.comfort, weighting, weighted."""

import numpy as np
import pytest

import maglev
from conftest import SCENARIOS


def test_weighting_factors_and_a_sine():
    # ISO 2631-1 Table 3: Wk = 0.482 at 1 Hz, 1.054 at 6.3 Hz, 0.132 at 80 Hz.
    f = np.array([1.0, 6.3, 80.0])
    assert np.allclose(np.abs(maglev.weighting(f, "Wk")), [0.482, 1.054, 0.132], atol=5e-4)
    assert isinstance(maglev.weighting(4.0, "Wb"), complex)
    # The realised filter at 1 kHz is within 0.06 % of the analog one at 80 Hz.
    assert abs(abs(maglev.weighting(80.0, "Wb", fs=1000.0)) / abs(maglev.weighting(80.0, "Wb")) - 1) < 6e-4
    fs, amp = 1000.0, 0.5
    t = np.arange(20000) / fs
    x = amp * np.sin(2 * np.pi * 4.0 * t)
    y = maglev.weighted(x, fs, "Wb")
    assert y.shape == x.shape
    want = amp / np.sqrt(2) * abs(maglev.weighting(4.0, "Wb"))
    c = maglev.comfort(x, fs)
    assert c["a_wb"] == pytest.approx(want, rel=1e-3)
    assert c["a_wb"] == pytest.approx(np.sqrt(np.mean(y**2)), rel=1e-12)
    assert c["n_z_blocks"] == 4 and c["n_z"] == pytest.approx(6 * c["a_wb_95"])
    assert c["crest_wk"] == pytest.approx(np.sqrt(2), rel=1e-3)
    with pytest.raises(ValueError, match="unknown weighting 'Wd'"):
        maglev.weighting(1.0, "Wd")


def test_the_runs_comfort_is_maglev_comfort_of_the_window():
    r = maglev.run(SCENARIOS / "single_point_pid_sine.toml", set=["sim.duration=8"])
    a = r["accel"][r["t"] >= 2.0 - 1e-12]
    assert maglev.comfort(a, 1000.0) == r.metrics["comfort"]["center"]
    v = maglev.run(SCENARIOS / "paper/straight_sine_pidsat.toml", set=["sim.duration=4"])
    assert set(v.metrics["comfort"]) == {"center", "front_end", "rear_end"}
    assert v.metrics["comfort"]["center"]["n_z"] is None  # 2 s of window: no whole 5-s block


def test_maglev_comfort_command_reproduces_the_runs_figures(cli, tmp_path):
    import json

    cli("run", SCENARIOS / "paper/straight_sine_pidsat.toml", "--out", tmp_path / "r", "--quiet",
        "--set", "sim.duration=8")
    out = cli("comfort", tmp_path / "r" / "timeseries.csv", "--column", "body_accel_center", "--from", "2",
              "--json").stdout
    got = json.loads(out)
    want = json.loads((tmp_path / "r" / "metrics.json").read_text())["metrics"]["comfort"]["center"]
    assert {k: got[k] for k in want} == want  # a straight track: the recorded column is the rated one
    text = cli("comfort", tmp_path / "r" / "timeseries.csv", "--column", "body_accel_center", "--from", "2").stdout
    assert "N_z = 6 a_Wb,95 = " in text and "1 whole 5-s block)" in text
    bad = cli("comfort", tmp_path / "r" / "timeseries.csv", "--column", "body_accel_centre", check=False)
    assert bad.returncode == 2 and "no column 'body_accel_centre'" in bad.stderr
