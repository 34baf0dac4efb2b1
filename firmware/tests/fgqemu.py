"""Run the firmware's QEMU image from Python: two PL011 UARTs on TCP sockets (pyserial ``socket://``),
recorded ADC frames through semihosting. Used by hil_tests/test_qemu_firmware.py and
scripts/bench_firmware.py.

    with QemuFirmware(elf, adc_path) as fw:
        fw.configure(lines)            # every reply must end in Done
        frames = fw.read_frames(8)     # fusegrasp.wire.Frame objects
"""
from __future__ import annotations

import shutil
import socket
import subprocess
import time
from pathlib import Path

import serial

from fusegrasp.wire import FrameDecoder

FIRMWARE = Path(__file__).resolve().parent.parent
QEMU_ELF = FIRMWARE / "build" / "qemu" / "fg_qemu.elf"
PROMPT = b"mmwDemo:/>"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def qemu_command(elf: Path, append: str, cli_port: int, data_port: int, icount: bool = False) -> list[str]:
    cmd = ["qemu-system-arm", "-M", "versatilepb", "-cpu", "cortex-r5f", "-m", "64M", "-nographic",
           "-monitor", "none", "-audiodev", "none,id=n", "-semihosting-config", "enable=on,target=native",
           "-serial", f"tcp:127.0.0.1:{cli_port},server=on,wait=on",
           "-serial", f"tcp:127.0.0.1:{data_port},server=on,wait=on",
           "-kernel", str(elf), "-append", append]
    if icount:
        cmd[1:1] = ["-icount", "shift=0"]
    return cmd


def _connect(port: int, deadline: float, proc: subprocess.Popen) -> serial.SerialBase:
    while True:
        try:
            return serial.serial_for_url(f"socket://127.0.0.1:{port}", timeout=0.05)
        except (serial.SerialException, OSError):
            if proc.poll() is not None:
                raise RuntimeError(f"QEMU exited with {proc.returncode}: {proc.stderr.read()!r}") from None
            if time.monotonic() > deadline:
                raise TimeoutError(f"QEMU did not open 127.0.0.1:{port}") from None
            time.sleep(0.05)


class CliError(AssertionError):
    pass


class QemuFirmware:
    def __init__(self, adc_path: Path | str, *, adc_format: str = "iq", elf: Path = QEMU_ELF, icount: bool = False,
                 extra: str = ""):
        if shutil.which("qemu-system-arm") is None:
            raise FileNotFoundError("qemu-system-arm is not installed (scripts/setup.sh installs it)")
        self.cli_port, self.data_port = free_port(), free_port()
        append = f"--adc {adc_path} --adc-format {adc_format} {extra}".strip()
        self.cmd = qemu_command(elf, append, self.cli_port, self.data_port, icount)
        self.proc: subprocess.Popen | None = None
        self.cli = self.data = None
        self.decoder = FrameDecoder()
        self._pending: list = []
        self.transcript = bytearray()

    def __enter__(self) -> "QemuFirmware":
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE)
        deadline = time.monotonic() + 20
        self.cli = _connect(self.cli_port, deadline, self.proc)
        self.data = _connect(self.data_port, deadline, self.proc)
        self.banner = self.read_until(PROMPT, 20)
        return self

    def __exit__(self, *exc) -> None:
        for s in (self.cli, self.data):
            if s is not None:
                s.close()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)

    def read_until(self, token: bytes, timeout: float = 10.0) -> bytes:
        buf = bytearray()
        deadline = time.monotonic() + timeout
        while not buf.endswith(token):
            chunk = self.cli.read(4096)
            buf += chunk
            self.transcript += chunk
            if not chunk:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"QEMU exited with {self.proc.returncode}: {bytes(buf)!r}")
                if time.monotonic() > deadline:
                    raise TimeoutError(f"no {token!r} from the CLI; got {bytes(buf)!r}")
        return bytes(buf)

    def read_prompts(self, n: int, timeout: float = 10.0) -> list[str]:
        """Read until ``n`` prompts have come; the replies before each (without the prompt)."""
        buf = bytearray()
        deadline = time.monotonic() + timeout
        while buf.count(PROMPT) < n:
            chunk = self.cli.read(4096)
            buf += chunk
            self.transcript += chunk
            if not chunk and time.monotonic() > deadline:
                raise TimeoutError(f"{buf.count(PROMPT)} of {n} prompts; got {bytes(buf)!r}")
        return [r.decode(errors="replace") for r in bytes(buf).split(PROMPT)[:n]]

    def command(self, line: str, timeout: float = 10.0) -> str:
        """Send one line, return the reply up to (without) the prompt."""
        self.cli.write(line.encode() + b"\r\n")
        return self.read_until(PROMPT, timeout)[:-len(PROMPT)].decode(errors="replace")

    def configure(self, lines) -> list[str]:
        replies = []
        for line in lines:
            reply = self.command(line)
            replies.append(reply)
            if not line.strip().startswith("%") and line.strip() and not reply.rstrip().endswith("Done"):
                raise CliError(f"{line!r} -> {reply!r}")
        return replies

    def read_frames(self, n: int, timeout: float = 60.0) -> list:
        frames = list(self._pending)
        deadline = time.monotonic() + timeout
        while len(frames) < n:
            chunk = self.data.read(65536)
            if chunk:
                frames += self.decoder.feed(chunk)
            elif time.monotonic() > deadline:
                raise TimeoutError(f"{len(frames)} of {n} frames from the data port in {timeout} s "
                                   f"(decoder: {self.decoder.stats})")
            elif self.proc.poll() is not None:
                raise RuntimeError(f"QEMU exited with {self.proc.returncode} after {len(frames)} frames")
        self._pending = frames[n:]
        return frames[:n]
