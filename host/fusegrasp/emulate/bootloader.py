"""Emulator of the xWR6843 ROM bootloader's UART side, with fault injection.

It implements the device side of docs/references.md ("Flashing the xWR6843 over its ROM bootloader"):
a BREAK is answered with ACK (optionally after CP2105-style leading zeros); host packets
``AA | LEN | CHK | PAYLOAD`` are checked for sync, length and checksum and NACKed when bad; ERASE,
OPEN, WRITE (0x24), CLOSE, GET_STATUS, PING, GET_VERSION, DISCONNECT are served; the written file is
kept, and CLOSE of a meta image checks it starts with ``MSTR`` and ends with the CRC-32 of the rest
(NACK on mismatch, as TI staff describe the ROM in E2E 853175). Only a CLOSE that passes commits the
file (``RomEmulator.committed``).

Modelling choices that docs/references.md does not settle, so they are the emulator's, not the silicon's [U]:
bytes before a sync byte are skipped; a LEN outside 3..0x100 is NACKed at once; a BREAK at any time
restarts the session (open file discarded, ACK sent); OPEN before ERASE is NACKed (the flasher must
follow UniFlash's order); after a NACK the status reads 0x00; GET_VERSION answers ACK and a 4-byte
version frame. The ROM understands only 115200 8N1: at other line settings it sees garbage.

Two transports, one model:

- ``EmulatorPort``: an in-process pyserial-like object (``read``/``write``/``in_waiting``/
  ``break_condition``), for fast tests;
- ``Rfc2217Server``: a TCP server speaking RFC 2217 (via pyserial's ``serial.rfc2217.PortManager``),
  so the flasher opens ``rfc2217://127.0.0.1:PORT`` exactly like a remote serial port. RFC 2217
  carries BREAK in-band (SET-CONTROL BREAK-ON = 5 / BREAK-OFF = 6), in order with the data: this is
  how the emulator recognises BREAK over a socket. A plain ``socket://`` connection cannot carry
  BREAK (pyserial ignores ``break_condition`` there), and a pty pair cannot either (the Linux pty
  driver has no break_ctl), so neither is offered.

Command line: ``python -m fusegrasp.emulate.bootloader --out got.bin`` prints the URL to flash to.
"""
from __future__ import annotations

import argparse
import logging
import queue
import socket
import struct
import sys
import threading
import time
import zlib
from dataclasses import dataclass, field
from types import SimpleNamespace

from fusegrasp.flash import protocol as P

log = logging.getLogger("fusegrasp.emulate.bootloader")

__all__ = ["Faults", "RomEmulator", "EmulatorPort", "Rfc2217Server", "main"]

MAX_LEN = 0x100
VERSION_PAYLOAD = b"\x00\x00\x00\x01"  # [U] invented content: the real ROM's version frame is not documented here


@dataclass
class Faults:
    """What to break. WRITE ordinals count every WRITE packet the ROM parses (retries included), from 0.

    - ``leading_zeros``: 0x00 bytes sent before the BREAK ACK (as CP2105 bridges deliver).
    - ``drop_write_byte``: {WRITE ordinal: packet offset >= 5}: that host byte never arrives.
    - ``corrupt_write_byte``: {WRITE ordinal: packet offset >= 5}: that byte arrives with bit 0 flipped.
    - ``nack_writes``: (first ordinal, count): a NACK storm on valid WRITE packets (data discarded).
    - ``drop_ack_byte``: {WRITE ordinal: response offset}: a byte of the ROM's answer to it is lost.
    - ``reset_after_blocks``: the ROM resets on receiving the WRITE after this many accepted blocks
      (``reset_times`` times in all): the packet is lost, it ignores everything until a BREAK.
    - ``erase_s``: seconds ERASE takes before its ACK.
    - ``close_busy_polls``: GET_STATUS polls answered ACCESS_IN_PROGRESS after CLOSE (-1: forever).
    - ``corrupt_stored``: file offset whose stored byte is flipped although the packet was fine
      (a block taken garbled): the CRC-32 check at CLOSE must catch it.
    """

    leading_zeros: int = 0
    drop_write_byte: dict = field(default_factory=dict)
    corrupt_write_byte: dict = field(default_factory=dict)
    nack_writes: tuple | None = None
    drop_ack_byte: dict = field(default_factory=dict)
    reset_after_blocks: int | None = None
    reset_times: int = 1
    erase_s: float = 0.0
    close_busy_polls: int = 0
    corrupt_stored: int | None = None


class _Break(Exception):
    pass


class _Stop(Exception):
    pass


@dataclass
class _OpenFile:
    size: int
    storage: int
    file_type: int
    data: bytearray = field(default_factory=bytearray)


class RomEmulator:
    """The ROM bootloader model; runs in its own thread once ``start()``ed.

    ``mode``: ``"flashing"`` (SOP 101: answers BREAK) or ``"functional"`` (runs "firmware": ignores
    BREAK, answers the CLI line ``version`` with ``version_reply`` and ``Done``).
    """

    def __init__(self, faults: Faults | None = None, *, mode: str = "flashing", version_reply: str =
                 "FuseGrasp edge firmware (emulated)", require_erase: bool = True, on_commit=None):
        if mode not in ("flashing", "functional"):
            raise ValueError(f"mode must be 'flashing' or 'functional', not {mode!r}")
        self.faults = faults or Faults()
        self.mode = mode
        self.version_reply = version_reply
        self.require_erase = require_erase
        self.on_commit = on_commit
        self.line = SimpleNamespace(baudrate=115200, bytesize=8, parity="N", stopbits=1)
        self.sink = None                      # callable(bytes) -> None: the wire towards the host
        self.committed: dict[int, bytes] = {}  # file type -> bytes, only after a CLOSE that passed
        self.events: list[str] = []
        self.received = 0                     # host bytes seen (post line-settings check)
        self.breaks = 0
        self.write_ordinal = 0
        self.resets = 0
        self.nacks_sent = 0
        self.close_results: list[bool] = []
        self._q: queue.Queue = queue.Queue()
        self._rx = bytearray()
        self._synced = False
        self._open: _OpenFile | None = None
        self._erased = False
        self._status = P.STATUS_NONE
        self._busy = 0
        self._blocks = 0
        self._pending_drop_tx: int | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ wiring

    def start(self) -> "RomEmulator":
        self._thread = threading.Thread(target=self._run, name="rom-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopping.set()
        self._q.put(None)
        if self._thread:
            self._thread.join(5)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def feed(self, data: bytes) -> None:
        """Bytes from the host (the UART RX line)."""
        if data:
            self._q.put(bytes(data))

    def set_break(self, on: bool) -> None:
        """The host changed the BREAK state of the line."""
        self._q.put(("break", bool(on)))

    @property
    def image(self) -> bytes | None:
        """The committed META_IMAGE1 file, if a CLOSE passed."""
        return self.committed.get(P.FILE_META_IMAGE1)

    def _event(self, text: str) -> None:
        log.debug("rom: %s", text)
        self.events.append(text)

    def _line_ok(self) -> bool:
        ln = self.line
        return (ln.baudrate, ln.bytesize, ln.parity, ln.stopbits) == (115200, 8, "N", 1)

    def _send(self, data: bytes) -> None:
        if self._pending_drop_tx is not None and self._pending_drop_tx < len(data):
            i = self._pending_drop_tx
            data = data[:i] + data[i + 1:]
            self._event(f"fault: dropped response byte {i}")
        self._pending_drop_tx = None
        sink = self.sink
        if sink is not None:
            try:
                sink(bytes(data))
            except OSError:
                pass

    def _ack(self):
        self._send(P.ACK)

    def _nack(self, why: str):
        self.nacks_sent += 1
        self._status = P.STATUS_NONE
        self._event(f"NACK: {why}")
        self._send(P.NACK)

    # ------------------------------------------------------------------ input

    def _get_item(self):
        item = self._q.get()
        if item is None or self._stopping.is_set():
            raise _Stop
        return item

    def _next_byte(self) -> int:
        while not self._rx:
            item = self._get_item()
            if isinstance(item, tuple):
                if item[1]:
                    raise _Break
                continue
            if not self._line_ok():
                self._event(f"garbage: {len(item)} bytes at {self.line.baudrate} baud")
                continue
            self.received += len(item)
            self._rx += item
        return self._rx.pop(0)

    # ------------------------------------------------------------------ main loop

    def _run(self) -> None:
        try:
            while True:
                try:
                    if self._synced:
                        self._serve_packet()
                    else:
                        self._idle()
                except _Break:
                    self._on_break()
        except _Stop:
            return

    def _idle(self) -> None:
        """Not synced: flashing mode waits for BREAK; functional mode runs a tiny CLI."""
        line = bytearray()
        while True:
            try:
                b = self._next_byte()
            except _Break:
                if self.mode == "flashing":
                    raise
                self._event("BREAK ignored (functional mode)")
                continue
            if self.mode != "functional":
                continue
            if b in (0x0A, 0x0D):
                cmd = line.decode("ascii", "replace").strip()
                line.clear()
                if cmd == "version":
                    self._send(f"{self.version_reply}\r\nDone\r\nmmwDemo:/>".encode())
                elif cmd:
                    self._send(f"'{cmd}' is not recognized as a CLI command\r\nmmwDemo:/>".encode())
            else:
                line.append(b)

    def _on_break(self) -> None:
        self.breaks += 1
        if self.mode != "flashing":
            return
        self._event("BREAK: sync")
        self._open = None
        self._erased = False
        self._status = P.STATUS_NONE
        self._busy = 0
        self._blocks = 0
        self._rx.clear()
        self._send(bytes(self.faults.leading_zeros) + P.ACK)
        self._synced = True

    def _serve_packet(self) -> None:
        b = self._next_byte()
        if b != P.SYNC:
            return  # hunting for the sync byte
        n = (self._next_byte() << 8) | self._next_byte()
        chk = self._next_byte()
        if not 3 <= n <= MAX_LEN:
            self._nack(f"bad LEN {n}")
            return
        payload = bytearray()
        drop = corrupt = None
        for j in range(n - 2):
            byte = self._next_byte()
            if j == 0 and byte == P.OP_WRITE_SFLASH:
                drop = self.faults.drop_write_byte.get(self.write_ordinal)
                corrupt = self.faults.corrupt_write_byte.get(self.write_ordinal)
            if drop is not None and j == drop - 4 and j > 0:
                self._event(f"fault: host byte {drop} of WRITE #{self.write_ordinal} dropped")
                byte = self._next_byte()
            if corrupt is not None and j == corrupt - 4 and j > 0:
                self._event(f"fault: host byte {corrupt} of WRITE #{self.write_ordinal} corrupted")
                byte ^= 0x01
            payload.append(byte)
        op, fields = payload[0], bytes(payload[1:])
        ordinal = None
        if op == P.OP_WRITE_SFLASH:
            ordinal = self.write_ordinal
            self.write_ordinal += 1
            if ordinal in self.faults.drop_ack_byte:
                self._pending_drop_tx = self.faults.drop_ack_byte[ordinal]
        if P.checksum(payload) != chk:
            self._nack(f"checksum {chk:#04x} != {P.checksum(payload):#04x} ({P.OPCODE_NAMES.get(op, hex(op))})")
            return
        self._dispatch(op, fields, ordinal)

    # ------------------------------------------------------------------ commands

    def _dispatch(self, op: int, fields: bytes, ordinal: int | None) -> None:
        name = P.OPCODE_NAMES.get(op, f"{op:#04x}")
        if op == P.OP_GET_STATUS:
            st = self._status
            if self._busy:
                st = P.STATUS_ACCESS_IN_PROGRESS
                self._busy -= 1 if self._busy > 0 else 0
            self._send(P.status_frame(st))
            return
        if op == P.OP_PING:
            self._status = P.STATUS_SUCCESS
            self._ack()
        elif op == P.OP_GET_VERSION:
            self._status = P.STATUS_SUCCESS
            self._ack()
            self._send(P.response(VERSION_PAYLOAD))
        elif op == P.OP_ERASE:
            if len(fields) != 12:
                return self._nack(f"ERASE with {len(fields)} field bytes")
            storage, offset, capacity = struct.unpack(">3I", fields)
            self._event(f"ERASE storage {storage} offset {offset} capacity {capacity}")
            if self._stopping.wait(self.faults.erase_s):
                raise _Stop
            if storage == P.STORAGE_SFLASH:
                self.committed.clear()
            self._erased = True
            self._status = P.STATUS_SUCCESS
            self._ack()
        elif op == P.OP_FILE_ERASE:
            self._status = P.STATUS_SUCCESS
            self._ack()
        elif op == P.OP_OPEN:
            self._cmd_open(fields)
        elif op == P.OP_WRITE_SFLASH:
            self._cmd_write(fields, ordinal)
        elif op == P.OP_CLOSE:
            self._cmd_close(fields)
        elif op == P.OP_DISCONNECT:
            self._ack()
            self._synced = False
        else:
            self._nack(f"unsupported opcode {name}")

    def _cmd_open(self, fields: bytes) -> None:
        if len(fields) != 16:
            return self._nack(f"OPEN with {len(fields)} field bytes")
        size, storage, ftype, _ = struct.unpack(">4I", fields)
        if self.require_erase and not self._erased:
            return self._nack("OPEN before ERASE")
        if storage != P.STORAGE_SFLASH:
            return self._nack(f"OPEN to storage {storage} (only SFLASH emulated)")
        if not 0 < size < (1 << 20):
            return self._nack(f"OPEN of {size} bytes")
        if ftype > P.FILE_META_IMAGE4:
            return self._nack(f"OPEN of file type {ftype}")
        self._open = _OpenFile(size, storage, ftype)
        self._event(f"OPEN {size} bytes, storage {storage}, file type {ftype}")
        self._status = P.STATUS_SUCCESS
        self._ack()

    def _cmd_write(self, data: bytes, ordinal: int) -> None:
        f = self._open
        fl = self.faults
        if fl.reset_after_blocks is not None and self._blocks == fl.reset_after_blocks and self.resets < fl.reset_times:
            self.resets += 1
            self._event(f"fault: reset after {self._blocks} blocks")
            self._synced = False
            self._open = None
            self._erased = False
            self._pending_drop_tx = None
            return
        if fl.nack_writes is not None and fl.nack_writes[0] <= ordinal < fl.nack_writes[0] + fl.nack_writes[1]:
            return self._nack(f"fault: NACK storm (WRITE #{ordinal})")
        if f is None:
            return self._nack("WRITE with no open file")
        if not 0 < len(data) <= P.MAX_WRITE_BLOCK:
            return self._nack(f"WRITE of {len(data)} bytes")
        if len(f.data) + len(data) > f.size:
            return self._nack(f"WRITE past the OPENed size ({len(f.data)} + {len(data)} > {f.size})")
        start = len(f.data)
        f.data += data
        if fl.corrupt_stored is not None and start <= fl.corrupt_stored < len(f.data):
            f.data[fl.corrupt_stored] ^= 0x01
            self._event(f"fault: stored byte {fl.corrupt_stored} corrupted")
        self._blocks += 1
        self._status = P.STATUS_SUCCESS
        self._ack()

    def _cmd_close(self, fields: bytes) -> None:
        f = self._open
        if len(fields) != 4:
            return self._nack(f"CLOSE with {len(fields)} field bytes")
        (arg,) = struct.unpack(">I", fields)
        if f is None:
            return self._nack("CLOSE with no open file")
        if arg not in (f.file_type, f.storage):
            return self._nack(f"CLOSE argument {arg} is neither the file type {f.file_type} nor the storage {f.storage}")
        self._open = None
        data = bytes(f.data)
        ok, why = True, ""
        if len(data) != f.size:
            ok, why = False, f"incomplete file: {len(data)} of {f.size} bytes"
        elif P.FILE_META_IMAGE1 <= f.file_type <= P.FILE_META_IMAGE4:
            if data[:4] != b"MSTR":
                ok, why = False, "not a meta image (no MSTR)"
            elif len(data) < 8 or zlib.crc32(data[:-4]) & 0xFFFFFFFF != struct.unpack("<I", data[-4:])[0]:
                ok, why = False, "trailing CRC-32 mismatch"
        self.close_results.append(ok)
        if not ok:
            return self._nack(f"CLOSE: integrity check failed: {why}")
        self.committed[f.file_type] = data
        self._event(f"CLOSE: committed {len(data)} bytes as file type {f.file_type}")
        self._busy = self.faults.close_busy_polls
        self._status = P.STATUS_SUCCESS
        self._ack()
        if self.on_commit:
            self.on_commit(f.file_type, data)


class EmulatorPort:
    """In-process pyserial-like port wired to a ``RomEmulator`` (starts it if needed)."""

    def __init__(self, emulator: RomEmulator, *, timeout: float = 0.05, baudrate: int = 115200):
        self.emulator = emulator
        self.timeout = timeout
        self.name = "emulator"
        self.is_open = True
        self._buf = bytearray()
        self._cv = threading.Condition()
        self._break = False
        self.bytes_written = 0
        self.break_calls = 0
        emulator.sink = self._deliver
        emulator.line.baudrate = baudrate
        if emulator._thread is None:
            emulator.start()

    def _deliver(self, data: bytes) -> None:
        with self._cv:
            self._buf += data
            self._cv.notify_all()

    @property
    def baudrate(self) -> int:
        return self.emulator.line.baudrate

    @baudrate.setter
    def baudrate(self, value: int) -> None:
        self.emulator.line.baudrate = value

    @property
    def break_condition(self) -> bool:
        return self._break

    @break_condition.setter
    def break_condition(self, on: bool) -> None:
        self._break = bool(on)
        self.break_calls += 1
        self.emulator.set_break(on)

    @property
    def in_waiting(self) -> int:
        with self._cv:
            return len(self._buf)

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise OSError("port closed")
        self.bytes_written += len(data)
        self.emulator.feed(data)
        return len(data)

    def read(self, n: int = 1) -> bytes:
        with self._cv:      # pyserial semantics: timeout None blocks for a byte, 0 never waits
            if self.timeout is None:
                self._cv.wait_for(lambda: self._buf or not self.is_open)
            elif not self._buf and self.timeout > 0:
                self._cv.wait(self.timeout)
            out = bytes(self._buf[:n])
            del self._buf[:n]
            return out

    def reset_input_buffer(self) -> None:
        with self._cv:
            self._buf.clear()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.is_open = False


class _LineState:
    """The "serial port" pyserial's RFC 2217 PortManager drives: line settings and BREAK -> emulator."""

    def __init__(self, emulator: RomEmulator, flush_pending):
        self._emu = emulator
        self._flush = flush_pending
        self.xonxoff = self.rtscts = False
        self.dtr = self.rts = True
        self.cts = self.dsr = self.ri = self.cd = False
        self._break = False

    def __getattr__(self, name):
        if name in ("baudrate", "bytesize", "parity", "stopbits"):
            return getattr(self._emu.line, name)
        raise AttributeError(name)

    def __setattr__(self, name, value):
        if name in ("baudrate", "bytesize", "parity", "stopbits"):
            setattr(self._emu.line, name, value)
        else:
            object.__setattr__(self, name, value)

    @property
    def break_condition(self):
        return self._break

    @break_condition.setter
    def break_condition(self, on):
        self._flush()   # data received before the BREAK goes first
        self._break = bool(on)
        self._emu.set_break(on)

    def reset_input_buffer(self):
        pass

    def reset_output_buffer(self):
        pass


class Rfc2217Server:
    """Serve one ``RomEmulator`` on ``rfc2217://host:port`` (one client at a time; the board's state
    survives reconnects, like a real board when the host reopens its port)."""

    def __init__(self, emulator: RomEmulator, host: str = "127.0.0.1", port: int = 0):
        import serial.rfc2217  # noqa: F401 - fail early if pyserial lacks it

        self.emulator = emulator
        self._srv = socket.create_server((host, port))
        self.host, self.port = self._srv.getsockname()[:2]
        self._conn: socket.socket | None = None
        self._wlock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._closing = False

    @property
    def url(self) -> str:
        return f"rfc2217://{self.host}:{self.port}"

    def start(self) -> "Rfc2217Server":
        if self.emulator._thread is None:
            self.emulator.start()
        self._thread = threading.Thread(target=self._serve, name="rfc2217-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._closing = True
        for s in (self._conn, self._srv):
            if s is not None:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()
        if self._thread:
            self._thread.join(5)
        self.emulator.stop()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _serve(self) -> None:
        while not self._closing:
            try:
                conn, _ = self._srv.accept()
            except OSError:
                return
            try:
                self._serve_client(conn)
            except OSError as exc:      # the client gave up (reset, broken pipe): wait for the next one
                log.info("rfc2217 client dropped: %s", exc)
            finally:
                self.emulator.sink = None
                conn.close()
                self._conn = None

    def _serve_client(self, conn: socket.socket) -> None:
        """One client until it disconnects; any socket error (even while RFC 2217 is still being
        negotiated, e.g. a client that gave up while queued) ends only this client."""
        from serial.rfc2217 import PortManager

        self._conn = conn
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        pending = bytearray()

        def flush():
            if pending:
                self.emulator.feed(bytes(pending))
                pending.clear()

        def raw_write(data):
            with self._wlock:
                conn.sendall(data)

        pm = PortManager(_LineState(self.emulator, flush), SimpleNamespace(write=raw_write))
        self.emulator.sink = lambda data: raw_write(b"".join(pm.escape(data)))
        while data := conn.recv(4096):
            for b in pm.filter(data):
                pending += b
            flush()


def _pair(text: str) -> tuple[int, int]:
    a, _, b = text.partition(":")
    return int(a), int(b)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fusegrasp.emulate.bootloader",
                                 description="Emulated xWR6843 ROM bootloader on rfc2217://HOST:PORT")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=0, help="TCP port (0: any free one; the URL is printed)")
    ap.add_argument("--out", help="write each committed META_IMAGE1 file here")
    ap.add_argument("--url-file", help="also write the URL to this file (for scripts)")
    ap.add_argument("--mode", choices=("flashing", "functional"), default="flashing",
                    help="flashing: SOP 101, answers BREAK; functional: runs firmware, answers `version`")
    ap.add_argument("--leading-zeros", type=int, default=0, help="0x00 bytes before the BREAK ACK")
    ap.add_argument("--erase-s", type=float, default=0.0, help="seconds ERASE takes")
    ap.add_argument("--close-busy-polls", type=int, default=0, help="ACCESS_IN_PROGRESS answers after CLOSE")
    ap.add_argument("--nack-writes", type=_pair, metavar="FIRST:COUNT", help="NACK storm on WRITE packets")
    ap.add_argument("--drop-write-byte", type=_pair, action="append", default=[], metavar="WRITE:OFFSET")
    ap.add_argument("--corrupt-write-byte", type=_pair, action="append", default=[], metavar="WRITE:OFFSET")
    ap.add_argument("--drop-ack-byte", type=_pair, action="append", default=[], metavar="WRITE:OFFSET")
    ap.add_argument("--reset-after-blocks", type=int, help="reset mid-transfer after this many blocks")
    ap.add_argument("--corrupt-stored", type=int, metavar="OFFSET", help="store this file byte flipped")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    faults = Faults(leading_zeros=args.leading_zeros, erase_s=args.erase_s, close_busy_polls=args.close_busy_polls,
                    nack_writes=args.nack_writes, drop_write_byte=dict(args.drop_write_byte),
                    corrupt_write_byte=dict(args.corrupt_write_byte), drop_ack_byte=dict(args.drop_ack_byte),
                    reset_after_blocks=args.reset_after_blocks, corrupt_stored=args.corrupt_stored)

    def commit(ftype, data):
        log.info("committed %d bytes (file type %d)", len(data), ftype)
        if args.out and ftype == P.FILE_META_IMAGE1:
            with open(args.out, "wb") as fh:
                fh.write(data)

    emu = RomEmulator(faults, mode=args.mode, on_commit=commit)
    server = Rfc2217Server(emu, args.host, args.port).start()
    if args.url_file:
        with open(args.url_file, "w") as fh:
            fh.write(server.url + "\n")
    print(server.url, flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
