"""What other installed packages add to the host: subcommands and emulator scene sources.

The host never imports the simulator: the simulator announces its parts as entry points of its
distribution (``pyproject.toml``), and the host loads one only when it is used — the way python-can
finds its interfaces. An entry point names the extra its dependencies come with
(``name = "module:function [extra]"``); if loading it fails for a missing module, the command still
appears and says which extra to install.

* ``fusegrasp.commands``: ``name = "module:add"``; ``add(subparsers)`` adds the subcommand ``name``.
* ``fusegrasp.scene_sources``: ``name = "module:make"``; ``make(cfg, scene, **options)`` returns what
  the emulator plays (see :mod:`fusegrasp.emulate`).
* ``fusegrasp.camera_backends``: ``scheme = "module:Class"``; a camera backend
  (:class:`fusegrasp.links.camera.backend.Backend`) for device URLs ``scheme://…`` beyond the host's own.
* ``fusegrasp.tables``: ``name = "module:make"``; ``make(cfg, seed=N)`` returns an emulated table for
  ``fusegrasp run --emulated`` (:mod:`fusegrasp.run.emulated` says what it provides).
"""
from __future__ import annotations

import argparse
import sys
from importlib.metadata import EntryPoint, entry_points

__all__ = ["COMMANDS", "SCENE_SOURCES", "CAMERA_BACKENDS", "TABLES", "PluginMissing", "add_plugin_commands",
           "load_scene_source", "scene_source_names", "load_camera_backend", "camera_backend_names", "load_table",
           "table_names", "DISTRIBUTION"]

COMMANDS = "fusegrasp.commands"
SCENE_SOURCES = "fusegrasp.scene_sources"
CAMERA_BACKENDS = "fusegrasp.camera_backends"
TABLES = "fusegrasp.tables"
#: the distribution to name in "pip install" hints
DISTRIBUTION = "fusegrasp-edge"


class PluginMissing(RuntimeError):
    """A plugin that is announced but cannot be loaded here (a missing dependency or package)."""


def _entry_points(group: str) -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in sorted(entry_points(group=group), key=lambda e: e.name)}


def _hint(ep: EntryPoint, exc: BaseException) -> str:
    missing = getattr(exc, "name", None) or str(exc)
    extra = ",".join(ep.extras)
    how = f"pip install '{DISTRIBUTION}[{extra}]'" if extra else f"reinstall {DISTRIBUTION}"
    return f"needs the {extra or 'full'} install (module {missing} is missing): {how}"


def _load(ep: EntryPoint):
    try:
        return ep.load()
    except ImportError as exc:
        raise PluginMissing(_hint(ep, exc)) from None


def add_plugin_commands(sub) -> None:
    """Add every announced subcommand to the ``fusegrasp`` parser's ``sub``; one that cannot load gets a
    stand-in that says what to install."""
    for name, ep in _entry_points(COMMANDS).items():
        try:
            add = _load(ep)
            try:
                add(sub)
            except ImportError as exc:          # the plug-in imports its dependencies when it adds itself
                raise PluginMissing(_hint(ep, exc)) from None
        except PluginMissing as exc:
            _forget(sub, name)                  # a parser it had half built before the import failed
            p = sub.add_parser(name, help=f"(not available: {exc})", prefix_chars="\0")
            p.add_argument("rest", nargs=argparse.REMAINDER)
            p.set_defaults(func=lambda _args, _name=name, _why=str(exc): _missing(_name, _why))


def _forget(sub, name: str) -> None:
    """Remove subcommand ``name`` from argparse's subparsers action (argparse has no public call for it)."""
    sub._name_parser_map.pop(name, None)
    sub.choices.pop(name, None)
    sub._choices_actions[:] = [a for a in sub._choices_actions if a.dest != name]


def _missing(name: str, why: str) -> int:
    print(f"error: fusegrasp {name} {why}", file=sys.stderr)
    return 2


def scene_source_names() -> list[str]:
    return list(_entry_points(SCENE_SOURCES))


def _load_named(group: str, name: str, what: str):
    """The entry point ``name`` of ``group``; PluginMissing when none is installed or it cannot load."""
    eps = _entry_points(group)
    if name not in eps:
        have = ", ".join(eps) or "none installed"
        raise PluginMissing(f"no {what} {name!r} (have: {have}); the simulated ones come with the simulator "
                            f"package of {DISTRIBUTION}")
    return _load(eps[name])


def load_scene_source(name: str):
    """The emulator scene source ``name`` (``make(cfg, seed=N)`` → a ScanPlan)."""
    return _load_named(SCENE_SOURCES, name, "emulator scene source")


def camera_backend_names() -> list[str]:
    return list(_entry_points(CAMERA_BACKENDS))


def load_camera_backend(scheme: str):
    """The camera backend class for URLs ``scheme://``; None when no installed package announces one,
    PluginMissing when one is announced but cannot load."""
    eps = _entry_points(CAMERA_BACKENDS)
    return _load(eps[scheme]) if scheme in eps else None


def table_names() -> list[str]:
    return list(_entry_points(TABLES))


def load_table(name: str):
    """The emulated table ``name`` (a maker ``make(cfg, seed=N)``)."""
    return _load_named(TABLES, name, "emulated table")
