"""The force law, eddy factor, Sperling index and track profiles as functions over NumPy arrays
(issue 7), checked against the numbers of docs/model.md and against the runs."""

import math

import numpy as np
import pytest

import maglev
from conftest import SCENARIOS


def test_force_law_numbers_of_the_model_doc():
    assert maglev.xi(0.010, 10.0) == pytest.approx(1.085, abs=5e-4)
    assert maglev.peak_current(0.010) == pytest.approx(126.0, abs=1.0)
    assert maglev.peak_current(0.005) == pytest.approx(68.0, abs=1.0)
    assert maglev.equilibrium_current(0.010, 750 * 9.81 / 2) == pytest.approx(28.380, abs=5e-4)
    assert maglev.equilibrium_current(0.010, 6565.3) == pytest.approx(43.047, abs=5e-3)
    assert maglev.equilibrium_current(0.020, 6565.3) == pytest.approx(84.0, abs=0.1)
    assert maglev.eddy_factor_lead(40.0) == pytest.approx(0.8013, abs=1e-4)
    assert maglev.eddy_factor_lead(np.array([0.0, 25.0])) == pytest.approx([1.0, 0.8750], abs=1e-4)
    assert math.isnan(maglev.equilibrium_current(0.010, 1e7))  # cannot be carried


def test_force_is_the_run_equilibrium():
    sc = maglev.load(SCENARIOS / "single_point_pid_sine.toml")
    law = maglev.ForceLaw(sc)
    i0 = sc.feedforward_current()
    assert law.force(sc["sim.target_gap"], i0) * 2 == pytest.approx(750 * 9.81, rel=1e-9)


def test_shapes_broadcasting_and_scalars():
    gap = np.linspace(0.005, 0.025, 5)[:, None]
    cur = np.array([10.0, 30.0, 60.0])
    f = maglev.force(gap, cur)
    assert f.shape == (5, 3) and f.dtype == np.float64
    assert isinstance(maglev.force(0.01, 30.0), float)
    assert f[2, 1] == maglev.force(float(gap[2, 0]), 30.0)
    assert np.all(np.diff(f, axis=1) > 0)  # monotone in I
    assert maglev.force([0.01], [30], phi=0.8)[0] == pytest.approx(0.8 * maglev.force(0.01, 30.0))
    law = maglev.ForceLaw(model="saturation")
    assert law.model == "saturation" and "saturation" in repr(law)
    assert law.deep_saturation(0.010, [100.0, 150.0]).tolist() == [False, True]
    assert law.out_of_fit([0.004, 0.010], 30.0).tolist() == [True, False]


def test_classic_law():
    law = maglev.ForceLaw(model="classic")
    assert law.force(0.01, 30.0) == pytest.approx(law.k * 900 / 1e-4)
    assert math.isinf(law.peak_current(0.01))
    assert law.k == pytest.approx(5.49653e-4, rel=1e-5)
    with pytest.raises(maglev.ConfigError, match="key 'force.model': value 'clasic' is not one of"):
        maglev.ForceLaw(model="clasic")


def test_sperling_of_a_sine_on_a_bin():
    fs, n, f0, a = 100.0, 1000, 2.0, 0.5
    t = np.arange(n) / fs
    w = maglev.sperling_index(a * np.sin(2 * np.pi * f0 * t), fs)
    assert w == pytest.approx(3.57 * (a**3 / f0 * 0.325 * f0**2) ** 0.1, rel=1e-12)
    assert maglev.sperling_weight([1.0, 10.0, 30.0]).tolist() == pytest.approx([0.325, 4.0, 1.0])
    freq, amp = maglev.amplitude_spectrum(a * np.sin(2 * np.pi * f0 * t), fs)
    assert freq[np.argmax(amp)] == pytest.approx(f0) and amp.max() == pytest.approx(a)
    assert maglev.sperling_rating(2.4) == "excellent" and maglev.sperling_rating(3.1) == "fail"
    seg = maglev.sperling_index(a * np.sin(2 * np.pi * f0 * t), fs, method="segmented")
    assert seg == pytest.approx(w, rel=0.03)


def test_sperling_reproduces_the_run_metric():
    r = maglev.run(SCENARIOS / "single_point_pid_sine.toml")
    window = r["t"] >= 2.0 - 1e-12
    assert maglev.sperling_index(r["accel"][window], 1000.0) == r.metrics["W"]


def test_sperling_bad_input():
    with pytest.raises(ValueError, match="1-D"):
        maglev.sperling_index(np.zeros((4, 4)), 100.0)
    with pytest.raises(ValueError, match="method"):
        maglev.sperling_index(np.zeros(100), 100.0, method="welch")
    with pytest.raises(ValueError):
        maglev.sperling_index(np.zeros(100), -1.0)


def test_random_profile():
    p = maglev.random_profile(0.0, 100.0, seed=3)
    assert isinstance(p, maglev.SampledProfile)
    assert len(p) == len(p.s) == len(p.z) == 10001 and p.ds == 0.01
    assert np.max(np.abs(p.z)) == pytest.approx(0.003, rel=1e-12)
    assert np.array_equal(p(p.s), p.z)  # exact at the nodes
    s = np.linspace(10, 20, 101) + 0.003
    fd = (p(s + 1e-6) - p(s - 1e-6)) / 2e-6
    assert np.allclose(p.slope(s), fd, rtol=1e-4, atol=1e-7)
    assert not np.array_equal(maglev.random_profile(0.0, 100.0, seed=4).z, p.z)
    raw = maglev.random_profile(0.0, 200.0, peak=0.0)
    assert np.max(np.abs(raw.z)) > 0.003
    assert maglev.natural_rms() == pytest.approx(2.57e-3, abs=0.01e-3)
    assert maglev.natural_rms(lambda_max=20.0) == pytest.approx(0.83e-3, abs=0.01e-3)
    om = np.array([0.1, 1.0])
    av, oc, orr = 4.032e-7, 0.8246, 0.0206
    assert maglev.german_low_psd(om) == pytest.approx(av * oc**2 / ((om**2 + orr**2) * (om**2 + oc**2)))
    with pytest.raises(ValueError):
        maglev.random_profile(10.0, 0.0, bands=0)


def test_rail_profile_parts():
    sc = maglev.load(SCENARIOS / "paper/vcurve_sine_pidsat.toml")
    s = np.linspace(-10, 400, 2000)
    z, dz = maglev.rail_profile(sc, s)
    zi, _ = maglev.rail_profile(sc, s, part="irregularity")
    zg, _ = maglev.rail_profile(sc, s, part="geometry")
    assert z.shape == dz.shape == s.shape
    assert np.min(zg) == pytest.approx(-14.7, abs=0.05)  # the rise of the curve, z down
    assert np.max(np.abs(zi)) == pytest.approx(0.003, abs=1e-6)
    with pytest.raises(ValueError, match="side"):
        maglev.rail_profile(sc, s, side="middle")
