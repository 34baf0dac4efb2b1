"""Packets of the xWR6843 ROM bootloader's UART protocol (the one UniFlash speaks).

Byte layouts from docs/references.md ("Flashing the xWR6843 over its ROM bootloader"), which cites
TI UniFlash's ``mmWaveProgFlash.py`` (read as facts) and the byte capture in TI E2E thread 915299.

Host -> device::

    AA | LEN (2 B, big-endian) | CHK | PAYLOAD        PAYLOAD = opcode + fields (big-endian)
    LEN = len(PAYLOAD) + 2,  CHK = sum(PAYLOAD) & 0xFF

Device -> host (no sync byte)::

    LEN (2 B, big-endian) | CHK | PAYLOAD
    ACK  = 00 04 CC 00 CC   (payload 00 CC)
    NACK = 00 04 33 00 33   (payload 00 33)
    status frame = 00 03 <st> <st>   (GET_STATUS answers with this frame alone)

Pure functions and a small incremental response parser; no I/O.
"""
from __future__ import annotations

import struct

__all__ = [
    "SYNC", "OP_PING", "OP_OPEN", "OP_CLOSE", "OP_GET_STATUS", "OP_WRITE_SFLASH", "OP_WRITE_RAM",
    "OP_DISCONNECT", "OP_ERASE", "OP_FILE_ERASE", "OP_GET_VERSION", "STATUS_SUCCESS",
    "STATUS_ACCESS_IN_PROGRESS", "STATUS_NONE", "STORAGE_SDRAM", "STORAGE_FLASH", "STORAGE_SFLASH",
    "STORAGE_EEPROM", "STORAGE_SRAM", "FILE_RADARSS", "FILE_CALIB", "FILE_CONFIG", "FILE_MSS",
    "FILE_META_IMAGE1", "FILE_META_IMAGE2", "FILE_META_IMAGE3", "FILE_META_IMAGE4", "MAX_WRITE_BLOCK",
    "MAX_PACKET", "ACK", "NACK", "ACK_PAYLOAD", "NACK_PAYLOAD", "checksum", "packet", "response",
    "ping", "get_status", "get_version", "erase", "open_file", "write_block", "close_file",
    "disconnect", "status_frame", "ResponseParser", "parse_packet", "OPCODE_NAMES", "STATUS_NAMES",
]

SYNC = 0xAA

OP_PING = 0x20
OP_OPEN = 0x21
OP_CLOSE = 0x22
OP_GET_STATUS = 0x23
OP_WRITE_SFLASH = 0x24
OP_WRITE_RAM = 0x26
OP_DISCONNECT = 0x27
OP_ERASE = 0x28
OP_FILE_ERASE = 0x2E
OP_GET_VERSION = 0x2F

OPCODE_NAMES = {OP_PING: "PING", OP_OPEN: "OPEN", OP_CLOSE: "CLOSE", OP_GET_STATUS: "GET_STATUS",
                OP_WRITE_SFLASH: "WRITE", OP_WRITE_RAM: "WRITE_RAM", OP_DISCONNECT: "DISCONNECT",
                OP_ERASE: "ERASE", OP_FILE_ERASE: "FILE_ERASE", OP_GET_VERSION: "GET_VERSION"}

STATUS_NONE = 0x00
STATUS_SUCCESS = 0x40
STATUS_ACCESS_IN_PROGRESS = 0x4B
STATUS_NAMES = {STATUS_NONE: "none", STATUS_SUCCESS: "SUCCESS", STATUS_ACCESS_IN_PROGRESS: "ACCESS_IN_PROGRESS"}

STORAGE_SDRAM, STORAGE_FLASH, STORAGE_SFLASH, STORAGE_EEPROM, STORAGE_SRAM = 0, 1, 2, 3, 4

FILE_RADARSS, FILE_CALIB, FILE_CONFIG, FILE_MSS = 0, 1, 2, 3
FILE_META_IMAGE1, FILE_META_IMAGE2, FILE_META_IMAGE3, FILE_META_IMAGE4 = 4, 5, 6, 7

#: largest WRITE data block (bytes); each block is ACKed
MAX_WRITE_BLOCK = 240
#: largest host packet on the wire: AA + LEN(2) + CHK + opcode + 240 data bytes
MAX_PACKET = 1 + 2 + 1 + 1 + MAX_WRITE_BLOCK

ACK_PAYLOAD = b"\x00\xcc"
NACK_PAYLOAD = b"\x00\x33"


def checksum(payload: bytes) -> int:
    """The 8-bit checksum of a payload: the sum of its bytes, modulo 256."""
    return sum(payload) & 0xFF


def packet(payload: bytes) -> bytes:
    """Frame a host -> device payload: ``AA | LEN | CHK | PAYLOAD``."""
    if not payload:
        raise ValueError("empty payload")
    if len(payload) + 2 > 0xFFFF:
        raise ValueError(f"payload of {len(payload)} bytes does not fit a 16-bit LEN")
    return bytes([SYNC]) + struct.pack(">HB", len(payload) + 2, checksum(payload)) + payload


def response(payload: bytes) -> bytes:
    """Frame a device -> host payload: ``LEN | CHK | PAYLOAD`` (what the ROM sends)."""
    return struct.pack(">HB", len(payload) + 2, checksum(payload)) + payload


ACK = response(ACK_PAYLOAD)
NACK = response(NACK_PAYLOAD)


def status_frame(status: int) -> bytes:
    """The ROM's answer to GET_STATUS: ``00 03 <st> <st>``."""
    return response(bytes([status]))


def _cmd(op: int, *words: int) -> bytes:
    for w in words:
        if not 0 <= w <= 0xFFFFFFFF:
            raise ValueError(f"field {w} does not fit 32 bits")
    return packet(bytes([op]) + b"".join(struct.pack(">I", w) for w in words))


def ping() -> bytes:
    return _cmd(OP_PING)


def get_status() -> bytes:
    return _cmd(OP_GET_STATUS)


def get_version() -> bytes:
    return _cmd(OP_GET_VERSION)


def disconnect() -> bytes:
    return _cmd(OP_DISCONNECT)


def erase(storage: int = STORAGE_SFLASH, offset: int = 0, capacity: int = 0) -> bytes:
    """ERASE (0x28): storage type, offset, capacity; UniFlash sends SFLASH, 0, 0 (whole flash)."""
    return _cmd(OP_ERASE, storage, offset, capacity)


def open_file(size: int, storage: int = STORAGE_SFLASH, file_type: int = FILE_META_IMAGE1) -> bytes:
    """OPEN (0x21): file size (the whole ``.bin`` including its trailing CRC-32), storage, file type, 0."""
    return _cmd(OP_OPEN, size, storage, file_type, 0)


def write_block(data: bytes, storage: int = STORAGE_SFLASH) -> bytes:
    """WRITE: opcode 0x24 to serial flash (0x26 to RAM) + up to 240 data bytes."""
    if not 0 < len(data) <= MAX_WRITE_BLOCK:
        raise ValueError(f"a WRITE block holds 1..{MAX_WRITE_BLOCK} bytes, not {len(data)}")
    op = OP_WRITE_SFLASH if storage in (STORAGE_SFLASH, STORAGE_FLASH) else OP_WRITE_RAM
    return packet(bytes([op]) + bytes(data))


def close_file(arg: int = FILE_META_IMAGE1) -> bytes:
    """CLOSE (0x22): UniFlash sends the file type as its argument (other tools the storage type 2)."""
    return _cmd(OP_CLOSE, arg)


def parse_packet(data: bytes) -> tuple[int, bytes]:
    """Check one complete host packet and return ``(opcode, fields)``; ``ValueError`` if malformed."""
    if len(data) < 5 or data[0] != SYNC:
        raise ValueError("not a packet (no AA sync or too short)")
    n, chk = struct.unpack(">HB", data[1:4])
    payload = data[4:]
    if n != len(payload) + 2:
        raise ValueError(f"LEN {n} does not match a payload of {len(payload)} bytes")
    if checksum(payload) != chk:
        raise ValueError(f"checksum {chk:#04x} != {checksum(payload):#04x}")
    return payload[0], payload[1:]


class ResponseParser:
    """Incremental parser of device -> host frames.

    Bytes that cannot start a valid frame are skipped one at a time: this drops the leading 0x00
    bytes CP2105 bridges deliver around a BREAK, and any other noise. ``max_len`` bounds LEN so that
    a frame with a lost byte is not read as a long frame (ACK, NACK and status frames have LEN <= 4).
    """

    def __init__(self, max_len: int = 4):
        self.max_len = max_len
        self.buf = bytearray()
        self.skipped = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        """Add received bytes; return the payloads of the frames now complete."""
        self.buf += data
        out = []
        while len(self.buf) >= 3:
            n = (self.buf[0] << 8) | self.buf[1]
            if not 3 <= n <= self.max_len:
                self.skipped.append(self.buf.pop(0))
                continue
            if len(self.buf) < n + 1:
                break
            payload = bytes(self.buf[3:n + 1])
            if checksum(payload) != self.buf[2]:
                self.skipped.append(self.buf.pop(0))
                continue
            del self.buf[:n + 1]
            out.append(payload)
        return out
