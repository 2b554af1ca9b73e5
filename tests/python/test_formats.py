"""Result formats (issue 20, docs/formats.md 2.6-2.7): h5py reads timeseries.h5 and the .mat
export back with the very bits of timeseries.csv."""

import numpy as np
import pytest

from conftest import SCENARIOS, read_csv

h5py = pytest.importorskip("h5py")


def test_hdf5_run_and_mat_export_hold_the_csv_bits(cli, tmp_path):
    scenario = SCENARIOS / "paper/straight_sine_robustpi.toml"
    common = ["--set", "sim.duration=3", "--set", "output.columns=all", "--quiet"]
    cli("run", scenario, "--out", tmp_path / "csv", *common)
    cli("run", scenario, "--out", tmp_path / "h5", *common, "--set", "output.format=hdf5")
    want = read_csv(tmp_path / "csv" / "timeseries.csv")
    with h5py.File(tmp_path / "h5" / "timeseries.h5", "r") as f:
        columns = list(f.attrs["columns"])
        assert columns == list(want) and len(columns) == 287
        assert sorted(f) == sorted(columns)  # h5py lists by name: the attribute gives the order
        assert f.attrs["rows"] == 3001
        assert f["gap_1L_front"].attrs["unit"] == "m"
        assert f["body_accel_center"].attrs["unit"] == "m/s^2"
        assert f["adaptive_gain_1L_front"].attrs["unit"] == "A^2 s/m"
        assert f["t"].compression == "gzip" and f["t"].shuffle
        for c in columns:
            got = f[c][:]
            assert got.dtype == np.float64
            assert np.array_equal(got.view(np.uint64), want[c].view(np.uint64)), c
    cli("export", tmp_path / "h5", "--to", "mat")
    with h5py.File(tmp_path / "h5" / "timeseries.mat", "r") as m:  # MAT 7.3 is HDF5
        for c in columns:
            got = m[c][()].ravel()  # MATLAB's column vector N x 1 reads as (1, N)
            assert np.array_equal(got.view(np.uint64), want[c].view(np.uint64)), c
    sizes = {p.name: p.stat().st_size for p in [tmp_path / "csv" / "timeseries.csv",
                                                 tmp_path / "h5" / "timeseries.h5",
                                                 tmp_path / "h5" / "timeseries.mat"]}
    assert sizes["timeseries.h5"] < sizes["timeseries.csv"] / 2, sizes
