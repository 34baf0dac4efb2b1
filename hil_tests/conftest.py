"""HIL targets: the same tests run on a real board (when found), the QEMU firmware and the emulator.

``FUSEGRASP_RADAR`` selects one target: ``CLI_URL,DATA_URL`` of a real board (``/dev/ttyUSB0,/dev/ttyUSB1``),
``auto`` (find it by USB id), ``emulator`` or ``qemu``. Unset: a board found by USB id, else both the
emulator and QEMU. The emulator and QEMU sit behind the same loopback taps (UART pacing, fault
injection), so the host code under test is identical: :func:`fusegrasp.links.radar.open_radar` on a URL.
"""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "tests"))

ENV = "FUSEGRASP_RADAR"
_REPORT: dict[str, str] = {}


def _hardware_url() -> str | None:
    v = os.environ.get(ENV, "")
    if v and v not in ("emulator", "qemu"):
        return v
    if v:
        return None
    try:
        from fusegrasp.links.discovery import list_boards

        b = [x for x in list_boards() if x.cli and x.data]
        return f"{b[0].cli},{b[0].data}" if b else None
    except Exception:
        return None


def target_names() -> list[str]:
    v = os.environ.get(ENV, "")
    if v in ("emulator", "qemu"):
        return [v]
    hw = _hardware_url()
    if hw:
        _REPORT["radar"] = f"REAL board at {hw}"
        return ["hardware"]
    _REPORT["radar"] = "no board (no CP2105 10c4:ea70 / XDS110 0451:bef3 on USB, FUSEGRASP_RADAR unset): emulated"
    return ["emulator", "qemu"]


def _adc_file(tmp: Path, n: int, lines) -> Path:
    import fgref

    p = fgref.parse_cfg_text("\n".join(lines))
    adc = fgref.synth_adc(p, n, np.random.default_rng(3))
    path = tmp / "adc.bin"
    adc.tofile(path)
    return path


class Target:
    """A radar behind taps: ``url`` for open_radar; ``restart()``, ``unplug(s)``, ``inject(**faults)``."""

    kind = "?"
    faults_ok = True

    def __init__(self, tmp: Path, cfg):
        from fusegrasp.config import to_cfg_lines

        self.cfg, self.lines, self.tmp = cfg, to_cfg_lines(cfg), tmp

    def _taps(self, cli_addr, data_addr):
        from fusegrasp.emulate.tap import CliTap, DataTap

        self.cli_tap = CliTap(cli_addr)
        self.data_tap = DataTap(data_addr, baud=self.cfg.link.data_baud)
        self.cli_tap.data_tap = self.data_tap          # configDataPort re-paces the data port
        self.url = f"{self.cli_tap.url},{self.data_tap.url}"

    def inject(self, after: int = 3, **kw):
        """Faults on the frames ``after`` frames from now (keys as :class:`Faults`, values keyed 0, 1, …)."""
        from fusegrasp.emulate.tap import Faults

        base = self.data_tap.n_in + after
        f = Faults(latency_s=kw.pop("latency_s", 0.0), jitter_s=kw.pop("jitter_s", 0.0))
        for k, v in kw.items():
            cur = getattr(f, k)
            if isinstance(cur, set):
                cur.update(base + i for i in v)
            else:
                cur.update({base + i: x for i, x in v.items()})
        self.data_tap.faults = f
        return base

    def state(self) -> str:
        """What the taps saw, for a failure message: the last CLI lines forwarded, frames passed."""
        return (f"{self.kind}: CLI lines the tap forwarded (last 5): {self.cli_tap.lines[-5:]}; "
                f"data frames in/out: {self.data_tap.n_in}/{self.data_tap.n_out}")

    def unplug(self, seconds: float) -> None:
        self.cli_tap.disappear(seconds)
        self.data_tap.disappear(seconds)

    def close(self) -> None:
        for t in (getattr(self, "cli_tap", None), getattr(self, "data_tap", None)):
            if t is not None:
                t.close()


class EmulatorTarget(Target):
    kind = "emulator"

    def __init__(self, tmp, cfg):
        super().__init__(tmp, cfg)
        from fusegrasp.emulate.device import FgDevice

        self.adc = _adc_file(tmp, 400, self.lines)
        self.dev = FgDevice(self.adc, loop=True).start()
        self._taps(self.dev.cli_addr, self.dev.data_addr)

    def restart(self) -> None:
        from fusegrasp.emulate.device import FgDevice

        self.dev.stop()
        self.dev = FgDevice(self.adc, loop=True).start()
        self.cli_tap.retarget(self.dev.cli_addr)
        self.data_tap.retarget(self.dev.data_addr)

    def close(self) -> None:
        super().close()
        self.dev.stop()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuTarget(Target):
    kind = "qemu"

    def __init__(self, tmp, cfg):
        super().__init__(tmp, cfg)
        self.adc = _adc_file(tmp, 400, self.lines)
        self._boot()
        self._taps(("127.0.0.1", self.cp), ("127.0.0.1", self.dp))

    def _boot(self) -> None:
        import fgqemu

        self.cp, self.dp = _free_port(), _free_port()
        cmd = fgqemu.qemu_command(fgqemu.QEMU_ELF, f"--adc {self.adc} --adc-format iq --loop", self.cp, self.dp)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def _retry(self, fn):
        deadline = time.monotonic() + 20
        while True:       # QEMU listens on the CLI port first, then (once connected) the data port
            try:
                return fn()
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"QEMU did not open its UART sockets: {self.proc.stderr.read()!r}")
                time.sleep(0.05)

    def _taps(self, cli_addr, data_addr):
        from fusegrasp.emulate.tap import CliTap, DataTap

        self.cli_tap = self._retry(lambda: CliTap(cli_addr))
        self.data_tap = self._retry(lambda: DataTap(data_addr, baud=self.cfg.link.data_baud))
        self.cli_tap.data_tap = self.data_tap
        self.url = f"{self.cli_tap.url},{self.data_tap.url}"

    def restart(self) -> None:
        self._stop_qemu()
        self._boot()
        self._retry(lambda: self.cli_tap.retarget(("127.0.0.1", self.cp)))
        self._retry(lambda: self.data_tap.retarget(("127.0.0.1", self.dp)))

    def state(self) -> str:
        rc = self.proc.poll()
        return super().state() + (f"; QEMU running (pid {self.proc.pid})" if rc is None else
                                  f"; QEMU exited with {rc}: {self.proc.stderr.read()[-300:]!r}")

    def _stop_qemu(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)

    def close(self) -> None:
        super().close()
        self._stop_qemu()


class HardwareTarget(Target):
    kind = "hardware"
    faults_ok = False

    def __init__(self, tmp, cfg):
        super().__init__(tmp, cfg)
        self.url = _hardware_url()

    def restart(self) -> None:
        pytest.skip("restarting a real board needs its reset line: press NRST by hand (not automated)")

    def unplug(self, seconds):
        pytest.skip("unplugging a real board is done by hand")

    def inject(self, **kw):
        pytest.skip("fault injection needs the loopback taps (emulator or QEMU)")


@pytest.fixture(params=target_names())
def target(request, tmp_path):
    from fusegrasp.config import default_config

    kind = request.param
    if kind == "qemu":
        import fgqemu

        if shutil.which("qemu-system-arm") is None:
            pytest.skip("qemu-system-arm not installed (scripts/setup.sh)")
        r = subprocess.run(["make", "-C", str(ROOT / "firmware"), "-s", "qemu"], capture_output=True, text=True)
        if r.returncode != 0 or not fgqemu.QEMU_ELF.exists():
            pytest.skip(f"QEMU image not built: {r.stderr[-300:]}")
    cls = {"emulator": EmulatorTarget, "qemu": QemuTarget, "hardware": HardwareTarget}[kind]
    t = cls(tmp_path, default_config())
    try:
        yield t
    finally:
        t.close()


def pytest_report_header(config):
    names = target_names()
    return [f"HIL radar targets: {', '.join(names)} — {_REPORT.get('radar', '')}",
            "HIL arm: simulated (python-can virtual bus); camera: simulated (sim://) unless FUSEGRASP_ARM / "
            "FUSEGRASP_CAMERA name real ones"]


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    names = target_names()
    terminalreporter.write_sep("=", "HIL: real vs emulated")
    terminalreporter.write_line(f"radar: {_REPORT.get('radar', '')}; ran on: {', '.join(names)}")
    arm = os.environ.get("FUSEGRASP_ARM")
    cam = os.environ.get("FUSEGRASP_CAMERA")
    terminalreporter.write_line(f"arm: {'REAL ' + arm if arm else 'simulated arm on a python-can virtual bus'}")
    terminalreporter.write_line(f"camera: {'REAL ' + cam if cam else 'simulated camera (sim://)'}")
