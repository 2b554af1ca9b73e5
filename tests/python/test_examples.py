"""The examples of examples/python run (short versions) and print what docs/python.md shows."""

import os
import pathlib
import subprocess
import sys

from conftest import ROOT

EXAMPLES = ROOT / "examples" / "python"


def run_example(name, *args):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(pathlib.Path(__import__("maglev").__file__).parents[1]),
                                                      env.get("PYTHONPATH")]))
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_reproduce_case(tmp_path):
    png = tmp_path / "case.png"
    out = run_example("reproduce_case.py", "--duration", "2.5", "--out", png)
    assert "Table 4, case straight_sine: ours / paper (runs shortened to 2.5 s)" in out
    assert "e_RMS front [mm]" in out and "RobustPI cuts e_RMS" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000


def test_custom_controller_single_point_and_vehicle():
    out = run_example("custom_controller.py", "--duration", "2.5")
    assert "PD (Python, kP=9000, kD=90)" in out and "RobustPI (C++)" in out
    assert "ns per update()" in out and "FAILED" not in out
    out = run_example("custom_controller.py", "--plant", "vehicle", "--duration", "0.6")
    assert "on the vehicle" in out and "(120020 calls)" in out


def test_controller_cost():
    out = run_example("controller_cost.py", "--repeat", "1", "--duration", "0.4")
    assert "PIDSAT (Python), 1 unit" in out and "busy thread" in out and "ns per call" in out


def test_readme_usage_line():
    """The README's Python line, with build/python replaced by this build's folder."""
    readme = (ROOT / "README.md").read_text()
    line = next(l.strip() for l in readme.splitlines() if l.strip().startswith("PYTHONPATH=build/python"))
    code = line.split(' -c "', 1)[1].rstrip('"')
    env = dict(os.environ)
    env["PYTHONPATH"] = str(pathlib.Path(__import__("maglev").__file__).parents[1])
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    import maglev

    expected = maglev.run(ROOT / "scenarios" / "single_point_pid_sine.toml").metrics["e_rms_front_mm"]
    assert float(proc.stdout) == expected
