"""Commands and scene sources other packages plug in (fusegrasp.plugins), tried with stand-in distributions."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fusegrasp.plugins import PluginMissing, load_scene_source

ROOT = Path(__file__).resolve().parents[2]


def _distribution(tmp: Path, entry_points: str, modules: dict[str, str] | None = None) -> dict:
    """A minimal installed distribution in ``tmp`` (a dist-info folder and its modules); the environment
    that puts it on the path."""
    info = tmp / "standin-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: standin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points))
    for name, src in (modules or {}).items():
        (tmp / f"{name}.py").write_text(textwrap.dedent(src))
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp), str(ROOT / "host")])}


def _fusegrasp(env, *args):
    return subprocess.run([sys.executable, "-m", "fusegrasp.cli", *args], capture_output=True, text=True, env=env,
                          timeout=120)


def test_a_plugged_in_command_runs(tmp_path):
    env = _distribution(tmp_path, """
        [fusegrasp.commands]
        hello = standin_cmd:add
        """, {"standin_cmd": """
        def add(sub):
            p = sub.add_parser("hello", help="say hello")
            p.add_argument("--name", default="table")
            p.set_defaults(func=lambda a: print(f"hello {a.name}") or 0)
        """})
    p = _fusegrasp(env, "hello", "--name", "bowl")
    assert p.returncode == 0 and p.stdout.strip() == "hello bowl", p.stderr
    assert "hello" in _fusegrasp(env, "--help").stdout


def test_a_command_whose_dependencies_are_missing_says_which_extra_to_install(tmp_path):
    env = _distribution(tmp_path, """
        [fusegrasp.commands]
        render = standin_render:add [fancy]
        """, {"standin_render": "import a_module_that_is_not_installed\n\ndef add(sub):\n    pass\n"})
    h = _fusegrasp(env, "--help")
    assert h.returncode == 0 and "render" in h.stdout                  # the parser still builds
    p = _fusegrasp(env, "render", "--anything", "x")
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "a_module_that_is_not_installed" in lines[0] and "pip install 'fusegrasp-edge[fancy]'" in lines[0]
    assert "Traceback" not in p.stderr


def test_an_unknown_scene_source_is_a_clear_error():
    with pytest.raises(PluginMissing, match="no emulator scene source 'no-such-scene'"):
        load_scene_source("no-such-scene")


def test_a_command_that_imports_a_missing_module_as_it_adds_itself_says_so_too(tmp_path):
    env = _distribution(tmp_path, """
        [fusegrasp.commands]
        physics = standin_physics:add [sim]
        """, {"standin_physics": "def add(sub):\n    p = sub.add_parser('physics', help='half built')\n"
                              "    p.add_argument('--out', required=True)\n"
                              "    import a_physics_engine_that_is_not_installed\n"})
    h = _fusegrasp(env, "--help")
    assert h.returncode == 0 and "physics" in h.stdout, h.stderr
    p = _fusegrasp(env, "physics")
    assert p.returncode == 2 and "pip install 'fusegrasp-edge[sim]'" in p.stderr and "Traceback" not in p.stderr

