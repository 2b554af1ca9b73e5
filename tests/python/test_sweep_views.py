"""Sweep views through the CLI (issue 20, docs/sweeps.md): summarize's numeric keys and --pivot,
maglev plot SWEEP_DIR's two figures, run folders and legends named by parameter values."""

import json

from conftest import SCENARIOS


def write_sweep(tmp_path, keep_runs=False):
    f = tmp_path / "kd.toml"
    f.write_text(
        f'base = "{SCENARIOS / "single_point_pid_sine.toml"}"\n'
        f'keep_runs = {"true" if keep_runs else "false"}\n'
        'set = ["sim.duration=2.2"]\n[vary]\n'
        '"controller.pidsat.kd" = [100.0, 40.0, 60.0]\n"track.speed" = [20.0, 40.0]\n'
    )
    return f


def test_summarize_and_pivot_are_numeric(cli, tmp_path):
    cli("sweep", write_sweep(tmp_path), "--out", tmp_path / "o", "--quiet")
    s = json.loads(cli("summarize", tmp_path / "o", "--by", "controller.pidsat.kd", "--json").stdout)
    assert [g["key"]["controller.pidsat.kd"] for g in s["groups"]] == [40.0, 60.0, 100.0]
    p = json.loads(cli("summarize", tmp_path / "o", "--pivot", "controller.pidsat.kd", "track.speed",
                       "--metric", "e_rms_front_mm", "--json").stdout)
    assert p["rows"] == [40.0, 60.0, 100.0] and p["cols"] == [20.0, 40.0]
    assert all(n == 1 for row in p["n"] for n in row) and all(v > 0 for row in p["mean"] for v in row)
    bad = cli("summarize", tmp_path / "o", "--by", "kd", check=False)
    assert bad.returncode == 2 and "did you mean 'controller.pidsat.kd'?" in bad.stderr


def test_plot_sweep_dir_draws_the_metric_and_a_heat_map(cli, tmp_path):
    cli("sweep", write_sweep(tmp_path), "--out", tmp_path / "o", "--quiet")
    out = cli("plot", tmp_path / "o", "--metric", "a_wk", "--quiet")
    manifest = json.loads((tmp_path / "o" / "figures" / "manifest.json").read_text())
    files = [f["file"] for f in manifest["figures"]]
    assert files == ["kd_sweep_a_wk.png", "kd_heatmap_a_wk.png"], files
    sweep_fig, heat = manifest["figures"]
    assert sweep_fig["axes"][0]["points"] == 6, sweep_fig  # 2 lines of 3 points
    assert heat["axes"][0]["colored_fraction"] > 0.5, heat
    assert out.returncode == 0
    bad = cli("plot", tmp_path / "o", "--metric", "a_wkk", check=False)
    assert bad.returncode == 2 and "did you mean 'a_wk'?" in bad.stderr


def test_kept_runs_are_named_and_labelled_by_their_values(cli, tmp_path):
    cli("sweep", write_sweep(tmp_path, keep_runs=True), "--out", tmp_path / "o", "--quiet")
    runs = sorted(p.name for p in (tmp_path / "o" / "runs").iterdir())
    assert len(runs) == 6 and runs[0].startswith("kd=100.0_speed=20.0_"), runs
    a, b = tmp_path / "o" / "runs" / runs[0], tmp_path / "o" / "runs" / runs[1]
    assert json.loads((a / "sweep_run.json").read_text())["params"] == {"controller.pidsat.kd": 100.0,
                                                                          "track.speed": 20.0}
    cli("plot", a, b, "--out", tmp_path / "f", "--quiet")
    spec = json.loads((tmp_path / "f" / "data" / "plot_spec.json").read_text())
    labels = [r["label"] for r in spec["jobs"][0]["runs"]]
    assert labels == ["PIDSAT (kd=100.0, speed=20.0)", "PIDSAT (kd=100.0, speed=40.0)"], labels
