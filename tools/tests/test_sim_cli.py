"""`fusegrasp simulate` / `python -m fusegrasp_sim.sim` on a tiny raster."""
import pytest

from fusegrasp_sim.sim.cli import PRESETS, main, preset_scene


def test_cli_writes_a_session(tmp_path, capsys):
    from fusegrasp.session import open_session

    out = tmp_path / "s.mcap"
    assert main(["--scene", "empty", "--nx", "11", "--passes", "2", "--out", str(out), "--workers", "1"]) == 0
    assert "wrote" in capsys.readouterr().out
    s = open_session(out)
    assert s.topics["/radar/frames"] > 0 and s.truth["scene"]["table"]["material"] == "table_chipboard"
    assert len(s.truth["errors"]["channel_gain"]["re"]) == 8


def test_host_cli_dispatches_to_the_simulator(tmp_path):
    from fusegrasp.cli import main as host_main

    out = tmp_path / "p.mcap"
    assert host_main(["simulate", "--scene", "point", "--errors", "none", "--no-noise", "--nx", "11",
                      "--passes", "1", "--out", str(out)]) == 0
    assert out.exists()


def test_presets():
    for name in PRESETS:
        preset_scene(name)
    assert preset_scene("bowls").objects[1].material == "soda_lime_glass"
    assert preset_scene("empty", table=False).table is None
    with pytest.raises(ValueError):
        preset_scene("nope")
