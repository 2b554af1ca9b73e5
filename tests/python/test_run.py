"""Runs through Python equal the CLI's for the same scenario (issue 7): metrics.json to 1e-12
(in fact bit for bit), every time-series column bitwise against timeseries.csv."""

import json
import os

import numpy as np
import pytest

import maglev
from conftest import SCENARIOS, assert_close_tree, read_csv

CASES = [
    # (scenario file, overrides): short versions of the pinned and paper cases.
    ("single_point_pid_sine.toml", []),
    ("single_point_robustpi_sine.toml", ["sim.duration=3", "output.columns=all"]),
    ("paper/straight_random_pidsat.toml", ["sim.duration=2.5", "sim.metrics_from=1.5"]),
    ("paper/vcurve_sine_robustpi.toml", ["sim.duration=2.5", "sim.metrics_from=1.5"]),
]


def without_wall_time(report):
    """The report without the wall time and without the record of a file written (run.timeseries:
    only a run with out_dir has one)."""
    report = json.loads(json.dumps(report))
    report["run"].pop("wall_time_s")
    report["run"].pop("timeseries", None)
    return report


@pytest.mark.parametrize("name, overrides", CASES, ids=[c[0] for c in CASES])
def test_python_equals_cli(cli, tmp_path, name, overrides):
    path = SCENARIOS / name
    args = ["run", path, "--out", tmp_path / "cli", "--quiet"]
    for kv in overrides:
        args += ["--set", kv]
    cli(*args)
    with open(tmp_path / "cli" / "metrics.json") as f:
        cli_report = json.load(f)
    csv = read_csv(tmp_path / "cli" / "timeseries.csv")

    r = maglev.run(maglev.load(path, set=overrides))
    assert r.status == cli_report["status"] == "ok"
    assert r.failure == cli_report["failure"]
    assert_close_tree(r.metrics, cli_report["metrics"], rel=1e-12)
    # Stronger than asked: the whole report is identical, except the wall time.
    assert without_wall_time(r.report) == without_wall_time(cli_report)
    assert r.columns == list(csv)
    for col in r.columns:
        a, b = r.series[col], csv[col]
        assert a.dtype == np.float64 and a.shape == b.shape, col
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), f"column {col} differs"


def test_out_dir_writes_the_cli_files(tmp_path):
    r = maglev.run(SCENARIOS / "single_point_pid_sine.toml", out_dir=tmp_path / "o",
                   set=["sim.duration=2.2"])
    with open(tmp_path / "o" / "metrics.json") as f:
        on_disk = json.load(f)
    assert on_disk == r.report
    csv = read_csv(tmp_path / "o" / "timeseries.csv")
    assert all(np.array_equal(csv[c], r[c]) for c in r.columns)


def test_no_files_unless_asked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = maglev.run(SCENARIOS / "single_point_pid_sine.toml", set=["sim.duration=2.2"])
    assert os.listdir(tmp_path) == []
    assert r.status == "ok" and not r.failure


def test_series_off_and_result_access():
    sc = maglev.load(SCENARIOS / "single_point_pid_sine.toml", set=["sim.duration=2.2"])
    r = maglev.run(sc, series=False)
    assert r.series is None and r.columns[0] == "t"
    r2 = maglev.run(sc)
    assert r2.metrics == r.metrics
    t = r2["t"]
    assert t[0] == 0.0 and abs(t[-1] - 2.2) < 1e-12 and len(t) == 2201
    with pytest.raises(KeyError, match="did you mean 'gap'"):
        r2["gapp"]
    assert "max|e| front" in repr(r2)


def test_run_from_dict_and_path_leave_inputs_alone():
    sc = maglev.load(SCENARIOS / "single_point_pid_sine.toml")
    before = sc.to_dict()
    maglev.run(sc, set=["sim.duration=2.1"])
    assert sc.to_dict() == before  # overrides apply to a copy
    r = maglev.run({"sim": {"duration": 2.1}, "track.irregularity.type": "sine"})
    assert r.status == "ok"


def test_rail_profile_matches_the_run():
    sc = maglev.load(SCENARIOS / "paper/straight_random_pidsat.toml",
                     set=["sim.plant=single_point", "sim.duration=3", "output.columns=t,z_r"])
    r = maglev.run(sc)
    s = sc["track.speed"] * (r["t"] - sc["track.start_time"])
    z, dz = maglev.rail_profile(sc, s)
    assert np.array_equal(z, r["z_r"])
    assert np.max(np.abs(z)) <= sc["track.irregularity.amplitude"] * (1 + 1e-12)
