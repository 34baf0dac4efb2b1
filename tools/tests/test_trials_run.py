"""Grasp trials end to end: commands through the arm link move the physics, two trials through the
command (records, resume, summary), and the same seed gives the same outcome."""
from __future__ import annotations

import json
import math

import pytest

pytest.importorskip("mujoco")

from fusegrasp.links.arm import WorkspaceError  # noqa: E402
from fusegrasp_sim.scenes import PlacedObject, TabletopScene, get_entry  # noqa: E402
from fusegrasp_sim.trials.cli import main  # noqa: E402
from fusegrasp_sim.trials.rig import TrialRig  # noqa: E402
from fusegrasp_sim.trials.runner import make_policy, run_scene, trial_config  # noqa: E402


def test_bus_commands_move_the_physics_and_the_gripper_presses_the_commanded_force():
    cfg = trial_config()
    scene = TabletopScene((PlacedObject(get_entry("glass_a_glass"), (0.05, 0.0), 0.0),))
    with TrialRig(scene, cfg) as rig:
        link, ph = rig.link, rig.physics
        q = (math.cos(0.2), 0.0, 0.0, math.sin(0.2))              # the tool yawed 23°
        tcp = (0.05, 0.0, 0.10)
        link.move_to(rig.flange_for_tcp((0.05, 0.0, 0.22), q), q, timeout_s=60)
        link.move_to(rig.flange_for_tcp(tcp, q), q, speed_m_s=0.05, timeout_s=60)
        assert ph.tcp() == pytest.approx(tcp, abs=1e-3)
        pose = link.latest(2.0)                                   # the pose stream reports the physics
        assert pose.xyz_m[2] == pytest.approx(tcp[2] + 0.1034, abs=1e-3)
        st = link.wait_gripper(link.grasp(0.064, force_n=25.0, speed_m_s=0.05), timeout_s=60)
        assert st["OBJECT_DETECTED"] == 1 and st["FORCE"] == pytest.approx(25.0, rel=0.03)
        assert st["WIDTH"] == pytest.approx(2 * 0.032 * 1.0, abs=2.5e-3)
        with pytest.raises(WorkspaceError):                       # refused before anything is sent
            link.move_to((0.5, 0.0, 0.3), q)
        with pytest.raises(WorkspaceError):
            link.grasp(0.03, force_n=500.0)


def test_two_trials_through_the_command_resume_and_summarize(tmp_path, capsys):
    """The ground-truth policy and the host's own pipeline (the radar-fused depth; a reduced raster so the
    scan is simulated in seconds, hence no material model) on one object."""
    out = tmp_path / "trials"
    argv = ["--out", str(out), "--scenes", "1", "--start", "2", "--objects", "1", "--policy", "ground_truth", "fused",
            "--raster", "41", "2", "--material-model", "none", "--strip", str(tmp_path / "s.png")]
    assert main(argv) == 0
    recs = {p.parent.name: json.loads(p.read_text()) for p in out.glob("*/seed_*.json")}
    assert set(recs) == {"ground_truth", "fused"}
    for r in recs.values():
        assert r["attempts"] and all(a["outcome"] in ("lifted", "missed", "collided", "slipped", "crushed",
                                                      "toppled", "out_of_workspace", "aborted")
                                     for a in r["attempts"])
        assert all("why" in a for a in r["attempts"])
    fused = recs["fused"]
    # the pipeline saw the table through recordings (one scan per new state of the table, not per attempt)
    assert fused["pipeline"] and 1 <= fused["scans_simulated"] <= len(fused["pipeline"])
    assert any(a.get("plan", {}).get("material") == "unknown" for a in fused["attempts"])
    assert list((out / "_recordings").glob("empty-*.mcap")) and list((out / "_recordings" / "seed_0002").iterdir())
    assert (tmp_path / "s.png").stat().st_size > 10_000 and (out / "summary.png").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ground_truth"]["overall"]["placed"] == 1 and summary["fused"]["overall"]["placed"] == 1
    assert main(argv[:-2]) == 0                                   # resumed: nothing left to run
    assert "2 of 2 scenes were already done; ran 0" in capsys.readouterr().out


def test_the_fixed_force_policies_send_their_one_force():
    cfg = trial_config()
    assert make_policy("fused_fixed_force", cfg, fixed_force_n=17.0, material_model="none").fixed == 17.0
    assert make_policy("fused", cfg, material_model="none").fixed is None


def test_bad_shard_is_one_line(capsys, tmp_path):
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path), "--shard", "3/2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert "0 ≤ K < N" in err[-1] and err[-1].startswith("usage") is False   # the reason under argparse's usage
    assert not any("Traceback" in line for line in err)


def test_the_same_seed_gives_the_same_trial():
    cfg = trial_config()
    a = run_scene(0, make_policy("fixed_force", cfg), cfg, n_objects=1)
    b = run_scene(0, make_policy("fixed_force", cfg), cfg, n_objects=1)
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b


def test_efficiency_counts_the_grasps_tried_and_completion_every_object_placed():
    from fusegrasp_sim.trials.runner import summarize

    plan = {"tcp_xyz": [0, 0, 0.05]}
    rec = {"policy": "fused", "lighting": "dark", "objects": [{}, {}, {}], "lifted": [0],
           "attempts": [{"plan": plan, "outcome": "collided"}, {"plan": plan, "outcome": "lifted"},
                        {"object": 1, "outcome": "aborted", "why": "no force holds it"},
                        {"object": 2, "outcome": "aborted", "why": "on no object found"}]}
    s = summarize([rec])["fused"]["overall"]
    assert (s["placed"], s["lifted"], s["attempts"], s["not_tried"]) == (3, 1, 2, 2)
    assert s["completion"] == pytest.approx(1 / 3) and s["efficiency"] == pytest.approx(1 / 2)
    assert s["outcomes"]["aborted"] == 2 and s["outcomes"]["collided"] == 1


def test_backing_out_after_a_stop_is_tried_again_after_a_fault_on_the_way_and_says_why_it_failed():
    from types import SimpleNamespace

    from fusegrasp.links.errors import LinkIOError
    from fusegrasp_sim.trials.runner import _back_out

    def rig_with(faults: int):
        calls = []

        def move_to(*a, **k):
            calls.append("move")
            if calls.count("move") <= faults:
                raise LinkIOError("arm trial-arm fault command 4: none")

        link = SimpleNamespace(release=lambda speed_m_s: calls.append("release"), move_to=move_to,
                               wait_gripper=lambda seq, timeout_s: None, stop=lambda: calls.append("stop"))
        rig = SimpleNamespace(link=link, physics=SimpleNamespace(tcp=lambda: (0.0, 0.0, 0.05)), on_step=object(),
                              reflex=True, flange_for_tcp=lambda p, q: p)
        return rig, calls

    rig, calls = rig_with(1)
    assert _back_out(rig, (1.0, 0.0, 0.0, 0.0)) is None and rig.reflex is True and rig.on_step is None
    assert calls == ["release", "move", "stop", "release", "move"]
    rig, calls = rig_with(99)
    assert "fault command 4" in _back_out(rig, (1.0, 0.0, 0.0, 0.0)) and calls.count("stop") == 3 and rig.reflex
