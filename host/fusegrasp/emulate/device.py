"""The firmware's host device program (``firmware/build/host/fgdevice``) as a child process.

It is the radar of the emulator: the same CLI (firmware/core/cli.c) and processing chain as the board,
fed recorded or simulated ADC frames at the configured frame period, CLI and data port as TCP servers
on loopback (firmware/README.md, "host" board).
"""
from __future__ import annotations

import os
import re
import subprocess
import threading
from pathlib import Path

from ..links.errors import DeviceNotFound

#: the source tree this module sits in, when it runs from one (an installed package has no firmware/)
ROOT = Path(__file__).resolve().parents[3]
#: the device program: $FUSEGRASP_FGDEVICE, else the source tree's host build
FGDEVICE = Path(os.environ.get("FUSEGRASP_FGDEVICE") or ROOT / "firmware" / "build" / "host" / "fgdevice")

__all__ = ["FGDEVICE", "FgDevice", "build_fgdevice"]

_BUILT = False


def build_fgdevice() -> Path:
    """The device program's path. In a source tree it is (re)built with ``make -C firmware host`` first
    (make does nothing when it is up to date; a stale program would speak an older wire format); outside
    one, ``$FUSEGRASP_FGDEVICE`` or the program must exist."""
    global _BUILT
    in_tree = (ROOT / "firmware" / "Makefile").exists() and not os.environ.get("FUSEGRASP_FGDEVICE")
    if FGDEVICE.exists() and (not in_tree or _BUILT):
        return FGDEVICE
    if not in_tree:
        raise DeviceNotFound(f"the firmware's device program {FGDEVICE} does not exist and there is no firmware "
                           f"source tree to build it from: build it (make -C firmware host in the repository) "
                           f"and point FUSEGRASP_FGDEVICE at it")
    r = subprocess.run(["make", "-C", str(ROOT / "firmware"), "-s", "host"], capture_output=True, text=True)
    if r.returncode != 0 or not FGDEVICE.exists():
        raise RuntimeError(f"could not build {FGDEVICE}: {r.stdout[-2000:]}{r.stderr[-2000:]}")
    _BUILT = True           # once a process: make is cheap, but not free, and not meant to run concurrently
    return FGDEVICE


class FgDevice:
    """``fgdevice --adc PATH`` on 127.0.0.1 with free ports; ``cli_addr`` / ``data_addr`` once started."""

    def __init__(self, adc_path: str | Path, *, adc_format: str = "iq", tick_rate_hz: int = 200_000_000,
                 line_rate: bool = True, loop: bool = False, exit_on_eof: bool = False, cli_port: int = 0,
                 data_port: int = 0):
        self.adc_path = Path(adc_path)
        self.args = ["--adc", str(adc_path), "--adc-format", adc_format, "--tick-rate", str(int(tick_rate_hz)),
                     "--cli-port", str(cli_port), "--data-port", str(data_port)]
        if not line_rate:
            self.args.append("--no-line-rate")
        if loop:
            self.args.append("--loop")
        if exit_on_eof:
            self.args.append("--exit-on-eof")
        self.proc: subprocess.Popen | None = None
        self.cli_addr: tuple[str, int] | None = None
        self.data_addr: tuple[str, int] | None = None
        self.stderr_lines: list[str] = []
        self.clock0_s: float | None = None   # CLOCK_MONOTONIC (= time.monotonic here) at tick 0

    def start(self, timeout_s: float = 10.0) -> "FgDevice":
        exe = build_fgdevice()
        self.proc = subprocess.Popen([str(exe), *self.args], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        line = [None]

        def first_line():
            line[0] = self.proc.stdout.readline()

        t = threading.Thread(target=first_line, daemon=True)
        t.start()
        t.join(timeout_s)
        m = re.search(r"cli=([\d.]+):(\d+) data=([\d.]+):(\d+)", line[0] or "")
        if not m:
            self.stop()
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError(f"fgdevice did not start: {line[0]!r} {err!r}")
        self.cli_addr = (m.group(1), int(m.group(2)))
        self.data_addr = (m.group(3), int(m.group(4)))
        c0 = re.search(r"clock0_ns=(\d+)", line[0])
        self.clock0_s = int(c0.group(1)) * 1e-9 if c0 else None
        threading.Thread(target=self._drain_stderr, daemon=True).start()
        return self

    def _drain_stderr(self) -> None:
        for ln in self.proc.stderr:
            self.stderr_lines.append(ln.rstrip())

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)

    def __enter__(self) -> "FgDevice":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
