"""Loopback TCP taps between the host and the emulated radar: UART pacing, fault injection, replay.

The host opens ``socket://127.0.0.1:PORT`` of a tap exactly as it would a board's serial port; the
tap forwards to the device program (fgdevice) and back. The data tap passes every byte the device
sends, as the board's UART does: frames (which the faults act on) and whatever lies between them (the
16-byte ackPing that ``configDataPort <baud> 1`` makes the device send, garbage):

* **pacing**: a frame's last byte reaches the host one UART airtime (bytes × 10 / baud) after the
  UART could start it (the previous frame's end or the frame's own arrival), at the baud the device
  runs its data port at: the configuration's, then whatever ``configDataPort <baud>`` the device
  accepted (the CLI tap watches the device's replies); fgdevice itself hands over whole frames at once;
* **faults** (:class:`Faults`): constant latency, per-frame jitter, dropped / corrupted / inserted /
  duplicated bytes, a stall, a clock jump, a port that disappears for a while;
* **replay**: instead of fgdevice's frames, recorded wire bytes byte for byte, at their recorded
  spacing or as fast as the line allows, started by the ``sensorStart`` the host sends.

Loopback only: taps bind 127.0.0.1.
"""
from __future__ import annotations

import logging
import socket
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from fusegrasp.links.radar import PROMPT
from fusegrasp.wire import MAGIC, WireError, decode_frame, seal_frame

log = logging.getLogger(__name__)

__all__ = ["Faults", "CliTap", "DataTap", "split_stream", "patch_ticks"]


@dataclass
class Faults:
    """What the data tap does to the stream. Frame indices count the frames the device sent (0-based)."""
    latency_s: float = 0.0                                   # constant extra transport delay
    jitter_s: float = 0.0                                    # uniform [0, jitter_s] per frame (UART/USB)
    drop_bytes: dict = field(default_factory=dict)           # frame -> bytes cut out of its middle
    corrupt_header: dict = field(default_factory=dict)       # frame -> bytes flipped in the 40-byte header
    corrupt_payload: dict = field(default_factory=dict)      # frame -> bytes flipped in the profiles TLV
    garbage: dict = field(default_factory=dict)              # frame -> random bytes inserted before it
    duplicate: set = field(default_factory=set)              # frames sent twice
    drop_frames: set = field(default_factory=set)            # frames never sent (UART overrun upstream)
    stall: dict = field(default_factory=dict)                # frame -> seconds nothing is delivered
    clock_jump: dict = field(default_factory=dict)           # frame -> ticks added to it and every later one
    disappear: dict = field(default_factory=dict)            # frame -> seconds the port is gone
    seed: int = 0

    def describe(self) -> str:
        parts = [f"{k}={v}" for k, v in self.__dict__.items() if v and k != "seed"]
        return ", ".join(parts) or "none"


def split_stream(buf: bytearray, final: bool = False) -> list[tuple[bytes, bool]]:
    """Cut ``buf``'s front into ``(bytes, is_frame)`` pieces, in stream order: complete frames (magic +
    totalPacketLen) and the bytes between them. What may still grow into a frame (a started frame, a
    tail that could begin the magic) stays in ``buf`` unless ``final``."""
    out, other = [], bytearray()
    while True:
        i = buf.find(MAGIC)
        if i < 0:
            keep = 0 if final else next((k for k in range(len(MAGIC) - 1, 0, -1) if buf.endswith(MAGIC[:k])), 0)
            i = len(buf) - keep
        other += buf[:i]
        del buf[:i]
        if len(buf) < 16:
            break
        total = int.from_bytes(buf[12:16], "little")
        if total < 40 or total > 65536:
            other += buf[:1]                   # a magic that does not start a frame: its bytes pass as they are
            del buf[:1]
            continue
        if len(buf) < total:
            break
        if other:
            out.append((bytes(other), False))
            other.clear()
        out.append((bytes(buf[:total]), True))
        del buf[:total]
    if final:
        other += buf
        buf.clear()
    if other:
        out.append((bytes(other), False))
    return out


def patch_ticks(wire: bytes, delta_ticks: int) -> bytes:
    """The frame with ``delta_ticks`` added to its frame-start ticks (header low word and timing TLV) and its
    CRC recomputed: a device whose clock jumped sends such frames intact."""
    b = bytearray(wire)
    t64 = None
    off, ntlv = 40, int.from_bytes(b[32:36], "little")
    for _ in range(ntlv):
        typ, ln = struct.unpack_from("<2I", b, off)
        if typ == 2002:
            t64 = struct.unpack_from("<Q", b, off + 8)[0] + delta_ticks
            struct.pack_into("<Q", b, off + 8, t64 & (2 ** 64 - 1))
        off += 8 + ln
    if t64 is None:
        return bytes(b)
    struct.pack_into("<I", b, 24, t64 & 0xFFFFFFFF)
    return seal_frame(bytes(b))


def _listen() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("127.0.0.1", 0))
    s.listen(2)
    return s


class _Tap:
    """One listening port, one host client at a time (a new one replaces the old)."""

    def __init__(self, name: str):
        self.name = name
        self._ls = _listen()
        self.port = self._ls.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self.client: socket.socket | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._gone_until = 0.0
        self.connects = 0
        self._up: socket.socket | None = None     # the device's end (retarget)
        threading.Thread(target=self._accept_loop, daemon=True, name=f"{name}-accept").start()

    def _accept_loop(self) -> None:
        self._ls.settimeout(0.1)
        while not self._stop.is_set():
            try:
                c, _ = self._ls.accept()
            except (socket.timeout, OSError):
                continue
            if time.monotonic() < self._gone_until:
                c.close()           # the port is gone: refuse
                continue
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                if self.client is not None:      # shut down first: a close alone does not end a recv()
                    try:                         # blocked on it in another thread, so no EOF would reach
                        self.client.shutdown(socket.SHUT_RDWR)   # the client it replaces
                    except OSError:
                        pass
                    self.client.close()
                self.client = c
                self.connects += 1
            self._on_client(c)

    def _on_client(self, c: socket.socket) -> None:
        pass

    def retarget(self, upstream: tuple[str, int]) -> None:
        """Connect to a (new) device: a board reset keeps the USB port, so the host's connection stays."""
        old, self._up = self._up, socket.create_connection(upstream, timeout=5)
        if old is not None:
            old.close()
        self._up.settimeout(None)
        threading.Thread(target=self._from_device, args=(self._up,), daemon=True,
                         name=f"{self.name}-from-device").start()

    def _from_device(self, up: socket.socket) -> None:
        """What the device sends, until its connection ends."""
        raise NotImplementedError

    def send(self, data: bytes) -> bool:
        with self._lock:
            c = self.client
        if c is None:
            return False
        try:
            c.sendall(data)
            return True
        except OSError:
            self.drop_client()
            return False

    def drop_client(self) -> None:
        with self._lock:
            if self.client is not None:
                try:
                    self.client.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                self.client.close()
                self.client = None

    def disappear(self, seconds: float) -> None:
        """The port vanishes (USB unplugged): the host's connection drops, reconnects are refused."""
        self._gone_until = time.monotonic() + seconds
        self.drop_client()

    def close(self) -> None:
        self._stop.set()
        self.drop_client()
        self._ls.close()
        if self._up is not None:
            self._up.close()


class CliTap(_Tap):
    """Forwards the CLI both ways; ``on_line(line)`` sees every line the host sends. A ``configDataPort
    <baud>`` the device accepts (its echo followed by ``Done``) sets ``data_tap``'s baud, as the board
    switches its data UART."""

    def __init__(self, upstream: tuple[str, int], on_line=None, data_tap: "DataTap | None" = None):
        self.on_line = on_line
        self.data_tap = data_tap
        self.lines: list[str] = []
        #: drop what the device sends up to its first prompt (a device swapped in silently, whose
        #: banner the host must not take for the reply to the command it is waiting on)
        self.swallow_banner = False
        super().__init__("cli")
        self.retarget(upstream)

    def _from_device(self, up: socket.socket) -> None:
        replies, command = b"", ""
        while not self._stop.is_set():
            try:
                d = up.recv(4096)
            except OSError:
                return
            if not d:
                return
            if self.swallow_banner:
                banner = replies + d
                if PROMPT not in banner:
                    replies = banner
                    continue
                self.swallow_banner = False
                d, replies = banner.split(PROMPT, 1)[1], b""
                if not d:
                    continue
            self.send(d)
            *lines, replies = (replies + d).split(b"\n")
            for raw in lines:
                line = raw.rpartition(PROMPT)[2].decode(errors="replace").strip()
                if line == "Done":
                    self._accepted(command)
                elif line:
                    command = line

    def _accepted(self, command: str) -> None:
        args = command.split()
        if args[:1] == ["configDataPort"] and len(args) > 1 and self.data_tap is not None:
            self.data_tap.baud = int(float(args[1]))
            log.info("data tap: %d baud (device accepted %r)", self.data_tap.baud, command)

    def _on_client(self, c: socket.socket) -> None:
        threading.Thread(target=self._from_host, args=(c,), daemon=True, name="cli-from-host").start()

    def _from_host(self, c: socket.socket) -> None:
        pending = bytearray()
        while not self._stop.is_set():
            try:
                d = c.recv(4096)
            except OSError:
                return
            if not d:
                return
            pending += d
            while True:
                idx = min([i for i in (pending.find(b"\n"), pending.find(b"\r")) if i >= 0], default=-1)
                if idx < 0:
                    break
                line = pending[:idx].decode(errors="replace").strip()
                del pending[:idx + 1]
                if line:
                    self.lines.append(line)
                    if self.on_line:
                        self.on_line(line)
            try:
                self._up.sendall(d)
            except OSError:       # the device is resetting (retarget comes next): the bytes are lost,
                continue          # as a USB-UART bridge loses them, but the port stays up


class DataTap(_Tap):
    """The data port: every byte from the device (or a replay), paced at the baud rate, faults applied
    to the frames."""

    IDLE_S = 0.05      # how long a tail that could begin a frame waits for the device's next bytes

    def __init__(self, upstream: tuple[str, int] | None, *, baud: int = 921600, faults: Faults | None = None,
                 on_frame=None):
        self.baud = int(baud)
        self.faults = faults or Faults()
        self.on_frame = on_frame               # (index, arrival_monotonic, wire) for every device frame
        self.rng = np.random.default_rng(self.faults.seed)
        self.n_in = 0                          # frames from the device
        self.n_out = 0                         # frames handed to the host
        self.log: list[tuple[int, str]] = []   # (frame, what was done)
        self._q: deque = deque()
        self._cv = threading.Condition()
        self._uart_end = 0.0
        self._deliver_last = 0.0
        self._hold_until = 0.0
        self._jump = 0
        super().__init__("data")
        threading.Thread(target=self._send_loop, daemon=True, name="data-send").start()
        if upstream is not None:
            self.retarget(upstream)

    def _from_device(self, up: socket.socket) -> None:
        """Every byte the device sends: frames, and the bytes between them; a tail that could begin a
        frame waits for the next bytes (up to ``IDLE_S``), what is left when the device hangs up goes too."""
        buf = bytearray()
        up.settimeout(self.IDLE_S)
        while not self._stop.is_set():
            try:
                d = up.recv(65536)
            except socket.timeout:
                d = None
            except OSError:
                d = b""
            t = time.monotonic()
            if d:
                buf += d
            for data, is_frame in split_stream(buf, final=d == b"" or (d is None and not buf.startswith(MAGIC))):
                self.offer(data, t, is_frame=is_frame)
            if d == b"":
                return

    # ------------------------------------------------------------------ faults, pacing
    def offer(self, wire: bytes, t_arrival: float, is_frame: bool = True) -> None:
        """One frame (or, not ``is_frame``, other bytes) from the device at ``t_arrival`` (monotonic):
        apply the faults to a frame, schedule it."""
        if not is_frame:
            self._schedule(wire, t_arrival, "bytes")
            return
        k, f = self.n_in, self.faults
        self.n_in += 1
        if self.on_frame:
            self.on_frame(k, t_arrival, wire)
        if k in f.clock_jump:
            self._jump += int(f.clock_jump[k])
            self.log.append((k, f"clock jump {f.clock_jump[k]:+d} ticks from here on"))
        if self._jump:
            wire = patch_ticks(wire, self._jump)
        if k in f.drop_frames:
            self.log.append((k, "frame dropped before the UART"))
            return
        out = bytearray(wire)
        if k in f.drop_bytes:
            n = int(f.drop_bytes[k])
            mid = len(out) // 2
            del out[mid:mid + n]
            self.log.append((k, f"{n} bytes cut out"))
        if k in f.corrupt_header:
            for i in self.rng.choice(np.arange(8, 16), int(f.corrupt_header[k]), replace=False):
                out[i] ^= 0xFF
            self.log.append((k, f"{f.corrupt_header[k]} header bytes flipped"))
        if k in f.corrupt_payload:
            for i in self.rng.choice(np.arange(56, 56 + 64), int(f.corrupt_payload[k]), replace=False):
                out[i] ^= 0x5A
            self.log.append((k, f"{f.corrupt_payload[k]} profile bytes flipped"))
        if k in f.garbage:
            out[:0] = self.rng.integers(0, 256, int(f.garbage[k]), dtype=np.uint8).tobytes()
            self.log.append((k, f"{f.garbage[k]} random bytes inserted before it"))
        chunks = [bytes(out)] * (2 if k in f.duplicate else 1)
        if k in f.duplicate:
            self.log.append((k, "sent twice"))
        if k in f.stall:
            self._hold_until = t_arrival + float(f.stall[k])
            self.log.append((k, f"stall {f.stall[k]} s"))
        for c in chunks:
            self._schedule(c, t_arrival, "frame")
        if k in f.disappear:
            self._queue(self._deliver_last, "disappear", float(f.disappear[k]))
            self.log.append((k, f"port gone for {f.disappear[k]} s"))

    def _schedule(self, data: bytes, t_arrival: float, kind: str) -> None:
        """Deliver ``data`` when the UART has sent its last byte (at the current baud), plus the
        transport's latency and jitter, never before what was scheduled earlier or during a stall."""
        f = self.faults
        self._uart_end = max(t_arrival, self._uart_end) + len(data) * 10.0 / self.baud
        t = self._uart_end + f.latency_s + (self.rng.uniform(0, f.jitter_s) if f.jitter_s else 0.0)
        t = max(t, self._deliver_last, self._hold_until)
        self._deliver_last = t
        self._queue(t, kind, data)

    def _queue(self, t: float, kind: str, item) -> None:
        with self._cv:
            self._q.append((t, kind, item))
            self._cv.notify()

    def _send_loop(self) -> None:
        while not self._stop.is_set():
            with self._cv:
                while not self._q and not self._stop.is_set():
                    self._cv.wait(0.1)
                if self._stop.is_set():
                    return
                t, kind, item = self._q[0]
            dt = t - time.monotonic()
            if dt > 0:
                time.sleep(min(dt, 0.05))
                if dt > 0.05:
                    continue
            with self._cv:
                self._q.popleft()
            if kind == "disappear":
                self.disappear(item)
            elif self.send(item) and kind == "frame":
                self.n_out += 1

    def idle(self) -> bool:
        return not self._q


def frame_ticks(wire: bytes) -> tuple[int, int] | None:
    """(frame-start ticks, tick rate) of a wire frame, or None."""
    try:
        f = decode_frame(wire)
    except WireError:
        return None
    if f.frame_start_ticks is None:
        return None
    return int(f.frame_start_ticks), int(f.tick_rate_hz)
