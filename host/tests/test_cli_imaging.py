"""The command line a user runs: simulate → calibrate → image, and its error messages."""
import json
import subprocess
import sys

import numpy as np
import pytest

FG = [sys.executable, "-m", "fusegrasp.cli"]


def _run(*args, ok=True):
    p = subprocess.run(FG + list(args), capture_output=True, text=True, timeout=300)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def test_simulate_calibrate_image(tmp_path):
    cal = tmp_path / "cal.mcap"
    scan = tmp_path / "scan.mcap"
    common = ["--nx", "61", "--passes", "4", "--errors", "random", "--seed", "3", "--workers", "2"]
    _run("simulate", "--scene", "point", "--no-table", "--out", str(cal), *common)
    _run("simulate", "--scene", "point", "--no-table", "--out", str(scan), *common)
    p = _run("calibrate", str(cal), "--out", str(tmp_path / "cal.json"), "--reflector-rcs", "0.05")
    assert "compRangeBiasAndRxChanPhase" in p.stdout and "radar-arm latency" in p.stdout
    assert "radar full scale" in p.stdout
    params = json.loads((tmp_path / "cal.json").read_text())
    assert len(params["delays_s"]) == 8
    assert params["full_scale"] > 0 and params["diagnostics"]["full_scale"]["rcs_m2"] == 0.05
    # the preset point (0.05 m², 3 cm up) is brighter than the 0.01 m² definition: its peak is above full scale −6 dB
    assert params["diagnostics"]["full_scale"]["peak"] > params["full_scale"] / 2
    p = _run("calibrate", str(cal), "--out", str(tmp_path / "bad.json"), "--reflector-rcs", "0", ok=False)
    assert p.returncode != 0 and "RCS 0.0 m² is outside" in p.stderr and not (tmp_path / "bad.json").exists()
    out = tmp_path / "img"
    p = _run("image", str(scan), "--calibration", str(tmp_path / "cal.json"), "--out", str(out))
    for name in ("raw", "calibrated"):
        assert (out / f"scan_{name}.png").stat().st_size > 10_000
        img = np.load(out / f"scan_{name}.npy")
        assert img.shape == (512, 512) and np.iscomplexobj(img) and np.isfinite(img).all()
    grid = np.load(out / "scan_calibrated_grid.npz")
    assert grid["x_m"].shape == (512,) and float(grid["z0_m"]) == pytest.approx(0.4, abs=1e-3)


def test_errors_name_the_problem(tmp_path):
    p = _run("image", str(tmp_path / "missing.mcap"), ok=False)
    assert p.returncode == 2 and "does not exist" in p.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[gate]\nnum_bins = 40\n")
    p = _run("config", "--config", str(bad), "--summary", ok=False)
    assert p.returncode == 2 and "gate.num_bins" in p.stderr and "at most 19 bins" in p.stderr
    p = _run("config", "--summary")
    assert "frame 640 B, link load 69.4%" in p.stdout and "max 19 bins" in p.stdout
    assert "camera mount [0.0, 0.0, 0.0] mm, rpy [180.0, 0.0, 0.0] deg (position_m and rpy_deg the default" in p.stdout


def test_a_refused_full_scale_keeps_the_channel_calibration(tmp_path, monkeypatch, capsys):
    """The full-scale step runs last; when it refuses, cal.json is still written (without full_scale) and the
    command exits 1 with the reason. Refusing a reflector edge in millimetres happens before any work."""
    from fusegrasp import cli
    from fusegrasp.radar import calibrate_scan

    cal = tmp_path / "cal.mcap"
    _run("simulate", "--scene", "point", "--no-table", "--out", str(cal), "--nx", "61", "--passes", "4",
         "--errors", "random", "--seed", "3", "--workers", "2")

    def refuse(*a, **k):
        raise ValueError("12 frames of cal.mcap report ADC saturation")

    monkeypatch.setattr(calibrate_scan, "measure_full_scale", refuse)
    out = tmp_path / "cal.json"
    assert cli.main(["calibrate", str(cal), "--out", str(out), "--reflector-edge", "0.015"]) == 1
    err = capsys.readouterr().err
    assert "radar full scale not measured: 12 frames of cal.mcap report ADC saturation" in err
    params = json.loads(out.read_text())
    assert params["full_scale"] is None and len(params["gains"]) == 8
    p = _run("calibrate", str(cal), "--out", str(tmp_path / "mm.json"), "--reflector-edge", "15", ok=False)
    assert p.returncode != 0 and "inner edge, in metres" in p.stderr and not (tmp_path / "mm.json").exists()
