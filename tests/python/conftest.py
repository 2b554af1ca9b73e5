"""Shared fixtures of the Python-binding tests (issue 7).

Run by ctest (`make test`) as `/usr/bin/python3 -m pytest tests/python` with PYTHONPATH set to the
build's python/ folder and MAGLEV_BINARY to the CLI; by hand:

    PYTHONPATH=build/python /usr/bin/python3 -m pytest tests/python
"""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest

import maglev

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


def cli_binary():
    """The maglev CLI: $MAGLEV_BINARY, else bin/maglev next to the imported module's build."""
    env = os.environ.get("MAGLEV_BINARY")
    if env:
        return pathlib.Path(env)
    build = pathlib.Path(maglev.__file__).resolve().parents[2]  # <build>/python/maglev/
    return build / "bin" / "maglev"


@pytest.fixture(scope="session")
def cli():
    path = cli_binary()
    if not path.exists():
        pytest.skip(f"the maglev CLI is not built ({path})")

    def run(*args, check=True):
        proc = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True)
        if check and proc.returncode != 0:
            raise AssertionError(f"maglev {' '.join(map(str, args))}: exit {proc.returncode}\n{proc.stderr}")
        return proc

    return run


def read_csv(path):
    """{column: float64 array} of a timeseries.csv (its numbers read back exactly)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    data = np.array([[float(x) for x in row] for row in body], dtype=np.float64)
    return {name: data[:, i] for i, name in enumerate(header)}


def assert_close_tree(a, b, rel=1e-12, path=""):
    """Equal nested dicts/lists; floats to `rel` relative."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), f"{path}: keys {sorted(a)} vs {sorted(b)}"
        for k in a:
            assert_close_tree(a[k], b[k], rel, f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close_tree(x, y, rel, f"{path}[{i}]")
    elif isinstance(a, float) and not isinstance(b, bool) and isinstance(b, (int, float)):
        assert abs(a - b) <= rel * max(abs(a), abs(b)), f"{path}: {a!r} vs {b!r}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"
