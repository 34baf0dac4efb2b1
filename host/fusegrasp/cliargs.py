"""Argument types shared by every ``fusegrasp`` subcommand.

Paths are checked when the command line is read (an input exists and is a file or a folder, an output
can be written), numbers for their range, so a bad argument is refused before any work starts, with a
one-line message that names the option and the value. They are ``argparse`` ``type=`` callables; a
subcommand plugged in from ``fusegrasp_sim`` uses them too, and the command-line tests find every
path argument of every subcommand through them.
"""
from __future__ import annotations

import argparse
import math
import struct
import os
import tempfile
from pathlib import Path

__all__ = ["input_file", "input_dir", "output_file", "output_dir", "PATH_TYPES", "INPUT_TYPES", "OUTPUT_TYPES",
           "output_problem", "positive_int", "nonnegative_int", "finite_float", "positive_float",
           "nonnegative_float", "scan_config", "error_message"]


def _refuse(text: str, why: str):
    raise argparse.ArgumentTypeError(f"{text}: {why}")


def input_file(text: str) -> str:
    """An existing file (not a folder)."""
    p = Path(text)
    if not p.exists():
        _refuse(text, "does not exist")
    if p.is_dir():
        _refuse(text, "is a folder, not a file")
    return text


def input_dir(text: str) -> str:
    """An existing folder."""
    p = Path(text)
    if not p.exists():
        _refuse(text, "does not exist")
    if not p.is_dir():
        _refuse(text, "is not a folder")
    return text


def _writable_dir(d: Path) -> str | None:
    try:
        with tempfile.TemporaryFile(dir=d):
            return None
    except OSError as exc:
        return f"cannot write in {d} ({exc.strerror or exc})"


def output_problem(path, *, folder: bool) -> str | None:
    """Why ``path`` cannot be written as a file (``folder`` False) or a folder to write into (True), or
    None. Nothing is created: a missing path is judged by its nearest existing parent, which the command
    will create it in."""
    p = Path(path)
    if p.exists():
        if folder:
            return _writable_dir(p) if p.is_dir() else "exists and is not a folder"
        if p.is_dir():
            return "is a folder, not a file"
        return None if os.access(p, os.W_OK) else "is not writable"
    parent = p.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a folder"
    return _writable_dir(parent)


def output_file(text: str) -> str:
    """A file that can be written (its folders are created by the command)."""
    why = output_problem(text, folder=False)
    if why:
        _refuse(text, why)
    return text


def output_dir(text: str) -> str:
    """A folder that can be written into (created by the command if missing)."""
    why = output_problem(text, folder=True)
    if why:
        _refuse(text, why)
    return text


INPUT_TYPES = (input_file, input_dir)
OUTPUT_TYPES = (output_file, output_dir)
PATH_TYPES = INPUT_TYPES + OUTPUT_TYPES


def _int(text: str, lo: int, what: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = None
    if v is None or v < lo:
        _refuse(text, f"expected {what}")
    return v


def positive_int(text: str) -> int:
    return _int(text, 1, "a whole number >= 1")


def nonnegative_int(text: str) -> int:
    return _int(text, 0, "a whole number >= 0")


def _float(text: str, ok, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and ok(v)):
        _refuse(text, f"expected {what}")
    return v


def finite_float(text: str) -> float:
    return _float(text, lambda v: True, "a finite number")


def positive_float(text: str) -> float:
    return _float(text, lambda v: v > 0, "a finite number > 0")


def nonnegative_float(text: str) -> float:
    return _float(text, lambda v: v >= 0, "a finite number >= 0")


def scan_config(args: argparse.Namespace):
    """The configuration of ``args.config`` (default: the built-in one) with ``--nx`` and ``--passes``
    applied and the result validated: a raster the configuration checks refuse (``nx`` < 2, more passes
    than the workspace holds) raises :class:`~fusegrasp.config.ConfigError` before anything is simulated."""
    from .config import default_config, load_config, validate

    cfg = load_config(args.config) if args.config else default_config()
    scan = {k: getattr(args, k) for k in ("nx", "passes") if getattr(args, k, None) is not None}
    if scan:
        cfg = cfg.replace(scan=scan)
        validate(cfg)
    return cfg


def _one_line(text: str) -> str:
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def error_message(exc: BaseException) -> str:
    """The one-line message for an expected failure: an OSError names its path and the reason."""
    if isinstance(exc, OSError) and exc.filename is not None:
        where = f"{exc.filename} -> {exc.filename2}" if exc.filename2 is not None else f"{exc.filename}"
        return _one_line(f"{where}: {exc.strerror or exc}")
    if isinstance(exc, struct.error):
        return _one_line(f"malformed binary data ({exc})")
    return _one_line(str(exc) or type(exc).__name__)
