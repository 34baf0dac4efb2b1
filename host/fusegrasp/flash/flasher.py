"""Flash a meta image through the xWR6843 ROM bootloader, in UniFlash's order.

Sequence (docs/references.md): BREAK held until the ROM's ACK; the image checked (``MSTR``,
< 1 MiB, here the full validation of ``metaimage.read_metaimage``); ERASE (about 30 s, allow 2 min);
OPEN -> ACK -> GET_STATUS; per 240-byte block WRITE -> ACK -> GET_STATUS; CLOSE -> ACK ->
GET_STATUS, polled while it reads ACCESS_IN_PROGRESS (up to about 20 s). Only then is it a success.

The port is any pyserial-like object (``read``, ``write``, ``in_waiting``, ``break_condition``)
opened with a short read timeout; ``flash_image`` opens one by path or URL. BREAK needs a transport
that carries it: a real UART (``/dev/ttyUSB0``, ``COM3``: pyserial's ``break_condition`` is the
TIOCSBRK ioctl / SetCommBreak) or ``rfc2217://`` (RFC 2217 SET-CONTROL BREAK-ON/OFF, which the
bootloader emulator in ``fusegrasp.emulate.bootloader`` serves). ``socket://`` and ``loop://``
drop BREAK silently, so the ROM would never answer.

Recovery rules (the protocol has no sequence numbers, so a lost answer is ambiguous):

- a NACKed packet is resent, at most ``block_retries`` times; then ``CommandRejected``;
- no answer within ``ack_timeout_s``: the host sends ``FILLER`` zero bytes, which complete any
  partial packet the ROM is waiting on (it then NACKs it) and are otherwise skipped while the ROM
  hunts for the 0xAA sync [U: assumed ROM behaviour]. A NACK then means the packet was rejected:
  resend. An ACK means it was taken. Nothing at all is ambiguous for a WRITE (was the block
  stored?): ``LinkLost``, and the whole sequence restarts from BREAK (``restarts`` times), which
  re-erases and rewrites everything. A block that was stored garbled is caught by the ROM's own
  CRC-32 check at CLOSE (a NACK: ``IntegrityCheckFailed``); success is only ever reported after
  CLOSE was ACKed and the status read SUCCESS.
"""
from __future__ import annotations

import logging
import string
import sys
import time
from dataclasses import dataclass

from ..links.errors import LinkError, LinkIOError, LinkTimeout
from . import protocol as P
from .metaimage import DEV_ID_XWR68XX, read_metaimage

log = logging.getLogger("fusegrasp.flash")

__all__ = ["FlashError", "BootloaderNotResponding", "CommandRejected", "IntegrityCheckFailed", "LinkLost",
           "FlashTimeout", "FlashReport", "Flasher", "flash_image", "check_version", "FLASHING_MODE_HELP",
           "FUNCTIONAL_MODE_HELP", "FILLER"]

#: zero bytes sent to resynchronise: more than the longest packet (245 bytes)
FILLER = 256

FLASHING_MODE_HELP = (
    "Put the board in flashing mode, SOP[2:0] = 101 (SOP2 = 1, SOP1 = 0, SOP0 = 1), then reset it:\n"
    "  - IWR6843ISK standalone: on the SOP switch block (S1) set SOP2 ON, SOP1 OFF, SOP0 ON\n"
    "    [U: check the switch labels against TI's IWR6843ISK user guide, SWRU546]\n"
    "  - on the MMWAVEICBOOST carrier: jumpers on SOP0 and SOP2, SOP1 open\n"
    "  - press the board's reset button (or unplug and replug its USB cable), then run this again.\n"
    "Also check that this is the CLI port (CP2105 'Enhanced', XDS110 'Application/User UART') and\n"
    "that no other program (UniFlash, a terminal) has it open.")

FUNCTIONAL_MODE_HELP = (
    "Now switch the board back to functional mode, SOP[2:0] = 001 (only SOP0 = 1): ISK: SOP2 OFF, "
    "SOP1 OFF, SOP0 ON [U]; MMWAVEICBOOST: remove the SOP2 jumper, keep SOP0. Then press reset: the "
    "new firmware boots from flash.")


class FlashError(LinkError):
    """Root of flashing failures."""


class BootloaderNotResponding(FlashError, LinkTimeout):
    """The ROM did not ACK the BREAK: the board is not in flashing mode (or wrong port)."""


class CommandRejected(FlashError, LinkIOError):
    """The ROM kept NACKing a command, or reported a failure status."""


class IntegrityCheckFailed(CommandRejected):
    """CLOSE was NACKed: the ROM's integrity check of the written image failed."""


class LinkLost(FlashError, LinkIOError):
    """The ROM stopped answering mid-transfer, or its answers were lost (ambiguous state)."""


class FlashTimeout(FlashError, LinkTimeout):
    """ERASE or the CLOSE status poll took longer than allowed."""


@dataclass
class FlashReport:
    size: int = 0
    blocks: int = 0
    nacks: int = 0
    resyncs: int = 0
    restarts: int = 0
    seconds: float = 0.0
    close_polls: int = 0

    def summary(self) -> str:
        return (f"flashed {self.size} bytes in {self.blocks} blocks, {self.seconds:.1f} s "
                f"({self.nacks} NACKs retried, {self.resyncs} resyncs, {self.restarts} restarts)")


def _printable(data: bytes) -> str:
    text = "".join(chr(b) if chr(b) in string.printable and b not in (0x0B, 0x0C) else "" for b in data)
    return " ".join(text.split())


class Flasher:
    """The host side of the ROM bootloader protocol over one open port.

    Parameters (seconds): ``ack_timeout_s`` per command, ``break_timeout_s`` per BREAK attempt
    (``break_attempts`` of them), ``erase_timeout_s`` for the ERASE ACK, ``close_timeout_s`` for the
    post-CLOSE status poll (every ``status_poll_s``), ``settle_s`` quiet time ending a resync;
    ``block_retries`` resends of a NACKed packet; ``restarts`` of the whole sequence after a lost link;
    ``close_arg``: ``"file-type"`` (UniFlash) or ``"storage"`` (other tools) as CLOSE's argument.
    """

    def __init__(self, port, *, ack_timeout_s: float = 3.0, break_timeout_s: float = 2.0, break_attempts: int = 3,
                 erase_timeout_s: float = 120.0, close_timeout_s: float = 20.0, status_poll_s: float = 0.1,
                 settle_s: float = 0.2, block_retries: int = 3, restarts: int = 1, close_arg: str = "file-type",
                 progress: bool = False, name: str | None = None):
        if close_arg not in ("file-type", "storage"):
            raise ValueError(f"close_arg must be 'file-type' or 'storage', not {close_arg!r}")
        for k, v in (("ack_timeout_s", ack_timeout_s), ("break_timeout_s", break_timeout_s),
                     ("erase_timeout_s", erase_timeout_s), ("close_timeout_s", close_timeout_s)):
            if not v > 0:
                raise ValueError(f"{k} must be > 0")
        if block_retries < 0 or restarts < 0 or break_attempts < 1:
            raise ValueError("block_retries and restarts must be >= 0, break_attempts >= 1")
        self.port = port
        self.name = name or getattr(port, "name", None) or getattr(port, "port", None) or "port"
        self.ack_timeout_s, self.break_timeout_s, self.break_attempts = ack_timeout_s, break_timeout_s, break_attempts
        self.erase_timeout_s, self.close_timeout_s, self.status_poll_s = erase_timeout_s, close_timeout_s, status_poll_s
        self.settle_s, self.block_retries, self.restarts = settle_s, block_retries, restarts
        self.close_arg, self.progress = close_arg, progress
        self.report = FlashReport()
        self._parser = P.ResponseParser(max_len=4)

    # ------------------------------------------------------------------ byte level

    def _send(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except Exception as exc:  # noqa: BLE001 - pyserial raises SerialException (an OSError) and others
            if isinstance(exc, LinkError):
                raise
            raise LinkLost(f"writing to {self.name} failed: {exc}") from exc

    def _recv(self) -> bytes:
        try:
            n = self.port.in_waiting
            return self.port.read(n if n else 1)
        except Exception as exc:  # noqa: BLE001
            if isinstance(exc, LinkError):
                raise
            raise LinkLost(f"reading from {self.name} failed (unplugged?): {exc}") from exc

    def _frames(self, timeout_s: float, *, stop_at_first: bool = True, settle_s: float | None = None) -> list[bytes]:
        """Frames received within ``timeout_s``; by default return as soon as one is complete."""
        frames: list[bytes] = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            data = self._recv()
            if data:
                got = self._parser.feed(data)
                if got:
                    frames += got
                    if stop_at_first:
                        return frames
                    if settle_s is not None:
                        deadline = min(deadline, time.monotonic() + settle_s)
        return frames

    @staticmethod
    def _kind(payload: bytes) -> str:
        if payload == P.ACK_PAYLOAD:
            return "ack"
        if payload == P.NACK_PAYLOAD:
            return "nack"
        if len(payload) == 1:
            return f"status:{payload[0]:02x}"
        return "other"

    def _expect_ack(self, timeout_s: float) -> str | None:
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            for f in self._frames(left):
                k = self._kind(f)
                if k in ("ack", "nack"):
                    return k
                log.debug("ignoring unexpected frame %s while waiting for an ACK", f.hex())

    def _resync(self) -> list[str]:
        """Send filler zeros to complete any partial packet; return the kinds of frames that follow."""
        self.report.resyncs += 1
        self._parser = P.ResponseParser(max_len=4)   # a partial frame left over is garbage: drop it
        self._send(bytes(FILLER))
        kinds = [self._kind(f) for f in self._frames(self.ack_timeout_s, stop_at_first=False, settle_s=self.settle_s)]
        self._parser = P.ResponseParser(max_len=4)
        log.debug("resync: %s", kinds or "silence")
        return kinds

    # ------------------------------------------------------------------ command level

    def _transact(self, pkt: bytes, what: str, *, timeout_s: float | None = None) -> None:
        """Send a non-idempotent command until ACKed (bounded); see the module's recovery rules."""
        timeout_s = self.ack_timeout_s if timeout_s is None else timeout_s
        nacks = 0
        while True:
            self._send(pkt)
            r = self._expect_ack(timeout_s)
            if r == "ack":
                return
            if r is None:
                kinds = self._resync()
                if "nack" in kinds and "ack" not in kinds:
                    r = "nack"
                elif "ack" in kinds and "nack" not in kinds:
                    return
                else:
                    raise LinkLost(f"{what}: no answer from the ROM within {timeout_s:g} s "
                                   f"({'answers after resync: ' + ', '.join(kinds) if kinds else 'silence after resync'}); "
                                   "the board may have been reset or unplugged")
            nacks += 1
            self.report.nacks += 1
            log.info("%s NACKed (%d/%d), resending", what, nacks, self.block_retries)
            if nacks > self.block_retries:
                raise CommandRejected(f"{what} NACKed {nacks} times by the ROM bootloader; giving up")

    def _query_status(self, what: str) -> int:
        """GET_STATUS (idempotent: resent after a NACK or silence, at most ``block_retries`` times)."""
        for _ in range(self.block_retries + 1):
            self._send(P.get_status())
            frames = self._frames(self.ack_timeout_s)
            if not frames:
                frames_k = self._resync()
            else:
                frames_k = [self._kind(f) for f in frames]
            for k in frames_k:
                if k.startswith("status:"):
                    return int(k[7:], 16)
            self.report.nacks += "nack" in frames_k
        raise LinkLost(f"GET_STATUS after {what}: no status frame from the ROM after "
                       f"{self.block_retries + 1} tries; the board may have been reset or unplugged")

    def _expect_success(self, what: str) -> None:
        st = self._query_status(what)
        if st != P.STATUS_SUCCESS:
            raise CommandRejected(f"ROM status after {what} is {st:#04x} "
                                  f"({P.STATUS_NAMES.get(st, 'unknown')}), not SUCCESS")

    # ------------------------------------------------------------------ steps

    def connect(self) -> None:
        """Hold BREAK until the ROM ACKs (skipping CP2105's leading zeros), then release it."""
        try:
            self.port.reset_input_buffer()
        except Exception:  # noqa: BLE001 - not every port object has it; nothing to drain then
            pass
        seen = bytearray()
        for attempt in range(self.break_attempts):
            parser = P.ResponseParser(max_len=4)
            got = False
            self.port.break_condition = True
            try:
                deadline = time.monotonic() + self.break_timeout_s
                while time.monotonic() < deadline and not got:
                    data = self._recv()
                    seen += data
                    got = any(self._kind(f) == "ack" for f in parser.feed(data))
            finally:
                self.port.break_condition = False
            if got:
                self._parser = P.ResponseParser(max_len=4)
                log.debug("ROM ACKed the BREAK (attempt %d, %d bytes skipped)", attempt + 1, len(parser.skipped))
                return
            time.sleep(0.05)
        text = _printable(bytes(seen))
        hint = (f"\nThe port printed text instead ({text[:80]!r}): the firmware is running, so the board "
                "is in functional mode." if len(text) >= 3 else "")
        raise BootloaderNotResponding(
            f"no answer from the ROM bootloader on {self.name} after {self.break_attempts} BREAKs of "
            f"{self.break_timeout_s:g} s: the board is not in flashing mode.{hint}\n{FLASHING_MODE_HELP}")

    def _session(self, image: bytes, file_type: int, storage: int) -> None:
        self.connect()
        self._send(P.erase(storage, 0, 0))
        r = self._expect_ack(self.erase_timeout_s)
        if r != "ack":
            if r == "nack":
                raise CommandRejected("the ROM NACKed ERASE of the serial flash")
            raise FlashTimeout(f"ERASE not acknowledged within {self.erase_timeout_s:g} s (erasing the "
                               "serial flash takes about 30 s; allow 2 minutes with --erase-timeout)")
        self._transact(P.open_file(len(image), storage, file_type), "OPEN")
        self._expect_success("OPEN")
        nblocks = (len(image) + P.MAX_WRITE_BLOCK - 1) // P.MAX_WRITE_BLOCK
        bar = _progress(len(image), self.progress)
        try:
            for i in range(nblocks):
                chunk = image[i * P.MAX_WRITE_BLOCK:(i + 1) * P.MAX_WRITE_BLOCK]
                what = f"WRITE block {i + 1}/{nblocks}"
                self._transact(P.write_block(chunk, storage), what)
                self._expect_success(what)
                bar.update(len(chunk))
        finally:
            bar.close()
        self.report.blocks = nblocks
        arg = file_type if self.close_arg == "file-type" else storage
        try:
            self._transact(P.close_file(arg), "CLOSE")
        except CommandRejected as exc:
            raise IntegrityCheckFailed(
                "the ROM NACKed CLOSE: its integrity check of the written image failed (an SFLASH meta "
                "image must end with the CRC-32 of the whole image). The image was validated here before "
                "sending, so bytes were corrupted on the way: power-cycle the board (still in flashing "
                f"mode) and flash again. ({exc})") from exc
        deadline = time.monotonic() + self.close_timeout_s
        while True:
            st = self._query_status("CLOSE")
            self.report.close_polls += 1
            if st == P.STATUS_SUCCESS:
                return
            if st != P.STATUS_ACCESS_IN_PROGRESS:
                raise CommandRejected(f"ROM status after CLOSE is {st:#04x} ({P.STATUS_NAMES.get(st, 'unknown')})")
            if time.monotonic() > deadline:
                raise FlashTimeout(f"the ROM still reports ACCESS_IN_PROGRESS {self.close_timeout_s:g} s after CLOSE")
            time.sleep(self.status_poll_s)

    def flash(self, image: bytes, *, file_type: int = P.FILE_META_IMAGE1, storage: int = P.STORAGE_SFLASH,
              validate: bool = True, expected_dev_id: int | None = DEV_ID_XWR68XX) -> FlashReport:
        """Write ``image`` (a meta image ``.bin``); returns a report, or raises a ``FlashError``."""
        image = bytes(image)
        if validate:
            read_metaimage(image, expected_dev_id=expected_dev_id)
        t0 = time.monotonic()
        self.report = FlashReport(size=len(image))
        lost: LinkLost | None = None
        while True:
            try:
                self._session(image, file_type, storage)
                break
            except BootloaderNotResponding as bnr:
                if lost is None:
                    raise
                raise LinkLost(f"{lost}; a new BREAK got no answer either: power-cycle the board (keep it in "
                               "flashing mode) and run the command again") from bnr
            except LinkLost as exc:
                if self.report.restarts >= self.restarts:
                    raise
                lost = exc
                self.report.restarts += 1
                log.warning("%s; restarting from BREAK (%d/%d)", exc, self.report.restarts, self.restarts)
                time.sleep(self.settle_s)
        self.report.seconds = time.monotonic() - t0
        return self.report


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="B", unit_scale=True, desc="flash", disable=not enabled, file=sys.stderr,
                leave=True)


def flash_image(port, image: bytes, *, expected_dev_id: int | None = DEV_ID_XWR68XX, open_timeout_s: float = 0.05,
                **flasher_kwargs) -> FlashReport:
    """Validate ``image``, then open ``port`` (path/URL, or an open port object) and flash it.

    The image is validated before the port is opened: a corrupt, truncated or wrong-device image
    never sends a byte.
    """
    image = bytes(image)
    read_metaimage(image, expected_dev_id=expected_dev_id)
    own = isinstance(port, str)
    if own:
        from ..links.discovery import open_serial

        if port.startswith(("socket://", "loop://")):
            log.warning("%s cannot carry a UART BREAK, so the ROM will not answer; use a serial device or "
                        "rfc2217:// (the bootloader emulator serves rfc2217://)", port)
        name = port
        port = open_serial(port, baudrate=115200, timeout=open_timeout_s)
        flasher_kwargs.setdefault("name", name)
    try:
        return Flasher(port, **flasher_kwargs).flash(image, validate=False)
    finally:
        if own:
            port.close()


def check_version(port, *, timeout_s: float = 2.0, command: bytes = b"version\n") -> str:
    """Send the firmware CLI's ``version`` command (functional mode, 115200 baud); return its reply.

    Raises ``LinkTimeout`` if nothing comes back within ``timeout_s``.
    """
    own = isinstance(port, str)
    if own:
        from ..links.discovery import open_serial

        port = open_serial(port, baudrate=115200, timeout=0.05)
    try:
        try:
            port.reset_input_buffer()
        except Exception:  # noqa: BLE001
            pass
        port.write(command)
        buf = bytearray()
        deadline = time.monotonic() + timeout_s
        quiet = None
        while time.monotonic() < deadline:
            n = port.in_waiting
            data = port.read(n if n else 1)
            if data:
                buf += data
                quiet = time.monotonic() + 0.2
                if b"Done" in buf:
                    break
            elif quiet is not None and time.monotonic() > quiet:
                break
        text = buf.decode("ascii", "replace").strip()
        if not text:
            raise LinkTimeout(f"no reply to `version` within {timeout_s:g} s: is the board in functional mode "
                              "and was it reset after flashing?")
        return text
    finally:
        if own:
            port.close()
