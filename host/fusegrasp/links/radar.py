"""The radar board's two UARTs as one link: TI CLI out, TLV frames in, device clock onto host time.

    from fusegrasp.links.radar import open_radar
    with open_radar("socket://127.0.0.1:5555", "socket://127.0.0.1:5556") as radar:   # or "auto"
        radar.configure(to_cfg_lines(cfg))          # line by line, each reply checked
        for rx in radar.frames(count=100):           # ReceivedFrame: frame, wire bytes, host time
            ...
        print(radar.stats, radar.clock_model())

Ports are pyserial URLs or device paths (``/dev/ttyUSB0``, ``/dev/ttyACM1``, ``socket://host:port``
for QEMU's chardevs or the emulator, ``loop://``, ``spy://...`` to log the bytes); ``"auto"`` finds the
board by USB id (:mod:`.discovery`). Every wait has a timeout, and every failure is a
:class:`~.errors.LinkError` naming the port and what to check.

Configuration (the TI ROS driver's most reported failure is a CLI left in a half-read state): before
the first line, stray bytes are drained and a numbered comment line (``%sync N``) must come back echoed
and followed by the ``mmwDemo:/>`` prompt (so a stale prompt cannot pass for the next reply);
then each line is sent and its reply read up to the prompt. ``Done`` / ``Skipped`` / ``Ignored`` pass;
``Error`` raises :class:`CliError` with the line and the firmware's own message.

Frames: data-port bytes go through :class:`fusegrasp.wire.FrameDecoder` (resynchronising; dropped
bytes and corrupt candidates counted); each frame is returned with its exact wire bytes and the host
receive time of the read that completed it (``time.monotonic``). Gaps in the frame counter are
counted as missing frames.

Clock: :meth:`RadarLink.clock_model` fits docs/design.md §3's model (host = offset + (1 + drift)·device +
airtime, airtime = bytes × 10 / baud) with :func:`fusegrasp.sync.fit_clock`; its residual against the
plain receive timestamps is ``residual_rms_s`` / ``residual_max_s``.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from ..wire import MAGIC, FrameDecoder, WireError, decode_frame
from .discovery import find_board_ports, open_serial
from .errors import DeviceNotFound, LinkError, LinkIOError, LinkTimeout

log = logging.getLogger(__name__)

__all__ = ["PROMPT", "CliError", "RadarLink", "ReceivedFrame", "RadarStats", "open_radar", "split_frames"]

PROMPT = b"mmwDemo:/>"
CLI_BAUD = 115200
DATA_BAUD = 921600


class CliError(LinkIOError):
    """The firmware refused a CLI line (its reply ended in ``Error``)."""

    def __init__(self, port: str, line: str, reply: str):
        self.port, self.line, self.reply = port, line, reply
        msg = [r for r in reply.splitlines() if r.startswith("Error") or "not recognized" in r]
        super().__init__(f"radar CLI {port} refused {line!r}: {' / '.join(msg) or reply.strip()!r}")


@dataclass(frozen=True)
class ReceivedFrame:
    frame: object               # fusegrasp.wire.Frame
    wire: bytes                 # the frame's exact bytes on the data port
    host_time_s: float          # time.monotonic() when the read completing it returned

    @property
    def device_time_s(self) -> float:
        return self.frame.device_time_s


@dataclass
class RadarStats:
    frames: int = 0
    missing_frames: int = 0      # gaps in the frame counter
    duplicate_frames: int = 0    # a frame number seen again right away (dropped, counted)
    dropped_bytes: int = 0       # decoder: bytes outside valid frames
    corrupt_frames: int = 0      # decoder: candidate frames rejected
    gaps: list = field(default_factory=list)   # (after frame number, missing count), last 50
    restarts: int = 0            # the frame counter went back (board reset / sensorStart)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def split_frames(region: bytes, frames: list) -> list[bytes]:
    """The exact bytes of each decoded frame within ``region`` (the bytes the decoder consumed).

    The decoder accepts the first magic word from which a frame decodes; this searches the same way,
    so the bytes returned are the ones it decoded (rejected candidates and garbage are skipped)."""
    out, pos = [], 0
    for f in frames:
        while True:
            p = region.find(MAGIC, pos)
            if p < 0:
                raise LinkIOError("internal: decoded frame not found in the consumed bytes")
            cand = region[p:p + f.packet_len]
            if len(cand) == f.packet_len and int.from_bytes(cand[20:24], "little") == f.frame_number & 0xFFFFFFFF:
                try:
                    decode_frame(cand)
                except WireError:
                    pos = p + 1
                    continue
                out.append(bytes(cand))
                pos = p + f.packet_len
                break
            pos = p + 1
    return out


class _CliSilent(Exception):
    """The CLI sent nothing at all within the quiet interval (sync_prompt then sends again)."""


def _read_available(ser, wait_s: float) -> bytes:
    """Block up to ``wait_s`` for the first byte, then take whatever else is already there."""
    ser.timeout = wait_s
    first = ser.read(1)
    if not first:
        return b""
    ser.timeout = 0
    return first + ser.read(1 << 16)


class RadarLink:
    """CLI and data port of one radar (real board, QEMU or the emulator: the same code)."""

    def __init__(self, cli, data, *, cli_name: str, data_name: str, data_baud: int = DATA_BAUD,
                 stall_timeout_s: float = 2.0):
        self.cli, self.data = cli, data
        self.cli_name, self.data_name = cli_name, data_name
        self.data_baud = int(data_baud)
        self.stall_timeout_s = float(stall_timeout_s)
        self.decoder = FrameDecoder()
        self.stats = RadarStats()
        self.transcript = bytearray()       # everything the CLI said (for error reports)
        self._syncs = 0                     # numbers the %sync comment lines (sync_prompt)
        self._buf = bytearray()             # bytes fed to the decoder and not yet consumed
        self._last_fn: int | None = None
        self._pending: list[ReceivedFrame] = []
        self._dev: list[float] = []
        self._rx: list[float] = []
        self._nb: list[int] = []

    # ------------------------------------------------------------------ CLI
    def _cli_read_until_prompt(self, timeout_s: float, what: str, done=None, quiet_s: float | None = None,
                               total_s: float | None = None) -> bytes:
        """Read the CLI until it ends in the prompt (and ``done(buf)`` holds, when given).

        With ``quiet_s``: ``_CliSilent`` once that long has passed with not one byte received.
        ``total_s`` is the wait the error names (the caller's whole budget, when it read in parts)."""
        buf = bytearray()
        start = time.monotonic()
        deadline = start + timeout_s
        while not (buf.endswith(PROMPT) and (done is None or done(buf))):
            if quiet_s is not None and not buf and time.monotonic() - start > quiet_s:
                raise _CliSilent()
            try:
                chunk = _read_available(self.cli, min(0.05, max(deadline - time.monotonic(), 0.001)))
            except Exception as exc:      # serial.SerialException, OSError: the port vanished
                raise LinkIOError(f"radar CLI {self.cli_name} failed while waiting for {what}: {exc}; "
                                  f"check the USB cable and that nothing else has the port open") from exc
            buf += chunk
            self.transcript += chunk
            if not chunk and time.monotonic() > deadline:
                got = bytes(buf[-200:])
                raise LinkTimeout(f"radar CLI {self.cli_name}: no prompt {PROMPT.decode()!r} within {total_s or timeout_s:.1f} s "
                                  f"after {what} (got {got!r}); check that this is the CLI port (the "
                                  f"'Enhanced'/'User UART' one), the board is powered and in functional mode "
                                  f"(SOP switches 001 on the ISK), and that the firmware is flashed")
        return bytes(buf)

    def sync_prompt(self, timeout_s: float = 3.0, resend_after_s: float = 0.5) -> None:
        """Drain stray bytes, then send a line end and a numbered comment line (``%sync N``: the CLI
        echoes it and says "Skipped") and read up to the prompt after it. A prompt that was already on
        its way (a boot banner's, a reply half-read) comes before the echo, so it cannot be taken for
        the next reply, however slow the board or the host.

        A board that says nothing at all for ``resend_after_s`` gets a new, higher-numbered line, until
        ``timeout_s`` is spent: one that is still booting when the line arrives loses all of it (QEMU's
        PL011 empties its FIFO when the firmware enables the UART; a real board just after reset)."""
        self.cli.reset_input_buffer()
        stray = _read_available(self.cli, 0.05)
        while stray:
            self.transcript += stray
            stray = _read_available(self.cli, 0.02)
        deadline = time.monotonic() + timeout_s
        first = self._syncs + 1
        while True:
            self._syncs += 1
            token = f"%sync {self._syncs}".encode()
            # a line end first: a UART that comes up while the line is on its way drops its first
            # byte; losing the CR costs an empty line, losing the '%' would turn the comment into an
            # unknown command
            self.cli.write(b"\r\n" + token + b"\r\n")
            self.cli.flush()
            sent = f"'%sync {first}'" + (f" (sent again up to {token.decode()!r})" if self._syncs > first else "")
            left = max(deadline - time.monotonic(), 0.001)
            try:
                # done once the prompt follows the echo of this very token (the last one sent: an
                # earlier token's echo may still come first, and its prompt is not the last)
                self._cli_read_until_prompt(left, sent, total_s=timeout_s, quiet_s=resend_after_s if left > resend_after_s else None,
                                            done=lambda buf, t=token: len(buf) - len(PROMPT) > buf.rfind(t) >= 0)
                return
            except _CliSilent:
                continue

    def command(self, line: str, timeout_s: float = 3.0, *, check: bool = True) -> str:
        """Send one CLI line; its reply without the echo and the prompt. ``CliError`` if it failed."""
        line = line.strip()
        try:
            self.cli.write(line.encode("ascii") + b"\r\n")
            self.cli.flush()
        except UnicodeEncodeError:
            raise ValueError(f"CLI line {line!r} is not ASCII") from None
        except Exception as exc:
            raise LinkIOError(f"radar CLI {self.cli_name}: write failed ({exc}); check the cable") from exc
        raw = self._cli_read_until_prompt(timeout_s, f"{line!r}")[:-len(PROMPT)].decode(errors="replace")
        lines = [x for x in raw.replace("\r", "").split("\n") if x.strip()]
        if lines and lines[0].strip() == line:
            lines = lines[1:]
        reply = "\n".join(lines)
        if check and line and not line.startswith("%"):
            last = lines[-1].strip() if lines else ""
            if last.startswith("Error") or "not recognized" in reply or not (last == "Done" or last == "Skipped"):
                raise CliError(self.cli_name, line, reply)
        return reply

    def configure(self, lines, timeout_s: float = 3.0) -> list[str]:
        """Send a ``.cfg`` (lines or text) line by line after clearing the CLI; the replies.

        A ``configDataPort`` line changes the data port's baud rate after the firmware accepted it."""
        if isinstance(lines, str):
            lines = lines.splitlines()
        self.sync_prompt(timeout_s)
        replies = []
        for line in lines:
            s = line.strip()
            if not s or s.startswith("%"):
                continue
            if s.split()[0] == "sensorStart":
                self.reset_stream()      # frames of the previous run are not this one's
            replies.append(self.command(s, timeout_s))
            if s.split()[0] == "configDataPort":
                self.set_data_baud(int(float(s.split()[1])))
        return replies

    def set_data_baud(self, baud: int) -> None:
        self.data_baud = int(baud)
        try:
            self.data.baudrate = self.data_baud
        except Exception as exc:
            raise LinkIOError(f"radar data port {self.data_name} refused {baud} baud: {exc}") from exc

    def start(self, timeout_s: float = 3.0) -> str:
        self.reset_stream()
        return self.command("sensorStart 0", timeout_s)

    def stop(self, timeout_s: float = 3.0) -> str:
        return self.command("sensorStop", timeout_s)

    # ------------------------------------------------------------------ data
    def reset_stream(self) -> None:
        """Forget buffered data-port bytes (the frame counter restarts at sensorStart)."""
        try:
            self.data.reset_input_buffer()
        except Exception:
            pass
        self.decoder = FrameDecoder()
        self._buf.clear()
        self._last_fn = None

    def _feed(self, chunk: bytes, t: float) -> list[ReceivedFrame]:
        before_drop = self.decoder.stats.dropped_bytes
        self._buf += chunk
        frames = self.decoder.feed(chunk)
        consumed = len(self._buf) - self.decoder.pending_bytes
        region = bytes(self._buf[:consumed])
        del self._buf[:consumed]
        s, d = self.stats, self.decoder.stats
        s.dropped_bytes += d.dropped_bytes - before_drop
        s.corrupt_frames = d.corrupt_frames
        out = []
        for f, wire in zip(frames, split_frames(region, frames) if frames else []):
            fn = f.frame_number
            if self._last_fn is not None:
                gap = (fn - self._last_fn) % (1 << 32)
                if gap == 0:
                    s.duplicate_frames += 1
                    continue
                if gap > (1 << 31):      # the counter went back: the board restarted its stream
                    s.restarts += 1
                    self._dev.clear(), self._rx.clear(), self._nb.clear()   # a new device time line
                    gap = 1
                if gap > 1:
                    s.missing_frames += gap - 1
                    s.gaps = (s.gaps + [(self._last_fn, gap - 1)])[-50:]
            self._last_fn = fn
            s.frames += 1
            rx = ReceivedFrame(f, wire, t)
            if f.frame_start_ticks is not None and f.tick_rate_hz:
                self._dev.append(f.frame_start_ticks / f.tick_rate_hz)
                self._rx.append(t)
                self._nb.append(len(wire))
            out.append(rx)
        return out

    def read(self, timeout_s: float | None = None) -> list[ReceivedFrame]:
        """The frames completed within ``timeout_s`` (default: the stall timeout); ``[]`` if none came."""
        timeout_s = self.stall_timeout_s if timeout_s is None else timeout_s
        if self._pending:
            out, self._pending = self._pending, []
            return out
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                chunk = _read_available(self.data, min(0.05, max(deadline - time.monotonic(), 0.001)))
            except Exception as exc:
                raise LinkIOError(f"radar data port {self.data_name} failed: {exc}; the port vanished? check "
                                  f"the USB cable and `dmesg | tail`") from exc
            t = time.monotonic()
            if chunk:
                got = self._feed(chunk, t)
                if got:
                    return got
            if t >= deadline:
                return []

    def frames(self, count: int | None = None, *, timeout_s: float | None = None) -> Iterator[ReceivedFrame]:
        """Yield frames as they come; ``LinkTimeout`` if the stream stalls for ``timeout_s``."""
        timeout_s = self.stall_timeout_s if timeout_s is None else timeout_s
        n = 0
        while count is None or n < count:
            got = self.read(timeout_s)
            if not got:
                raise LinkTimeout(
                    f"radar data port {self.data_name}: no frame for {timeout_s:.1f} s after {self.stats.frames} "
                    f"frame(s) (decoder dropped {self.stats.dropped_bytes} B); check that the sensor was started "
                    f"(sensorStart), the data port is the 'Standard'/'Auxiliary' one at {self.data_baud} baud, "
                    f"and the cable")
            for rx in got:
                if count is not None and n >= count:
                    self._pending.append(rx)
                    continue
                n += 1
                yield rx

    def read_frames(self, count: int, timeout_s: float | None = None) -> list[ReceivedFrame]:
        return list(self.frames(count, timeout_s=timeout_s))

    # ------------------------------------------------------------------ clock
    def clock_model(self, *, window: int = 200):
        """Device-tick → host-time model of the frames so far (docs/design.md §3), airtime removed."""
        from ..sync import fit_clock

        nb = np.asarray(self._nb, float)
        dev = np.asarray(self._dev)
        keep = np.concatenate([[True], np.diff(dev) > 0]) if dev.size else np.zeros(0, bool)
        return fit_clock(dev[keep], np.asarray(self._rx)[keep], nb[keep] * 10.0 / self.data_baud, window=window)

    def timestamps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(device time s, host receive time s, wire bytes) of every frame so far."""
        return np.asarray(self._dev), np.asarray(self._rx), np.asarray(self._nb)

    # ------------------------------------------------------------------
    def close(self) -> None:
        for p in (self.cli, self.data):
            try:
                p.close()
            except Exception:
                pass

    def __enter__(self) -> "RadarLink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_radar(cli: str = "auto", data: str | None = None, *, data_baud: int = DATA_BAUD, cli_baud: int = CLI_BAUD,
               stall_timeout_s: float = 2.0, ports=None) -> RadarLink:
    """Open a radar's CLI and data ports by URL/path, or ``"auto"`` to find the board by USB id.

    ``cli`` may also be ``"CLI_URL,DATA_URL"`` in one string (what ``FUSEGRASP_RADAR`` holds)."""
    if data is None and "," in cli:
        cli, data = (s.strip() for s in cli.split(",", 1))
    if cli == "auto":
        board = find_board_ports(ports)
        if not board.cli or not board.data:
            raise DeviceNotFound(f"radar board {board.describe()}: only one of its two ports is present; "
                                 f"replug the USB cable (the CP2105/XDS110 exposes two)")
        cli, data = board.cli, board.data
    if data is None:
        raise ValueError("open_radar needs the data port too: open_radar(CLI, DATA) or 'CLI,DATA' or 'auto'")
    c = open_serial(cli, baudrate=cli_baud, ports=ports)
    try:
        d = open_serial(data, baudrate=data_baud, ports=ports)
    except LinkError:
        c.close()
        raise
    return RadarLink(c, d, cli_name=cli, data_name=data, data_baud=data_baud, stall_timeout_s=stall_timeout_s)
