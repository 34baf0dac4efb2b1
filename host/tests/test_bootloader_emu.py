"""The ROM bootloader emulator on its own: raw packets in, docs/references.md's answers out; RFC 2217 BREAK."""
import struct
import subprocess
import sys
import time
import zlib

import pytest
import serial

from fusegrasp.flash import protocol as P
from fusegrasp.emulate.bootloader import EmulatorPort, Faults, Rfc2217Server, RomEmulator
from fusegrasp.flash.fixtures import synthetic_image

# pyserial 3.5's RFC 2217 client uses Thread.setDaemon/setName
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def read_for(port, seconds=0.2):
    buf = bytearray()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        buf += port.read(64)
    return bytes(buf)


def read_n(port, n, timeout=2.0):
    buf = bytearray()
    end = time.monotonic() + timeout
    while len(buf) < n and time.monotonic() < end:
        buf += port.read(n - len(buf))
    return bytes(buf)


@pytest.fixture
def rom():
    emu = RomEmulator(Faults(leading_zeros=2))
    port = EmulatorPort(emu)
    yield emu, port
    emu.stop()


def connect(port):
    port.break_condition = True
    got = read_n(port, 7)
    port.break_condition = False
    return got


def test_silent_until_break_then_ack_with_leading_zeros(rom):
    emu, port = rom
    port.write(P.ping())
    assert read_for(port, 0.15) == b""
    assert connect(port) == b"\x00\x00" + P.ACK
    port.write(P.ping())
    assert read_n(port, 5) == P.ACK


def test_get_status_returns_the_status_frame_alone(rom):
    emu, port = rom
    connect(port)
    port.write(P.ping() + P.get_status())
    assert read_n(port, 9) == P.ACK + P.status_frame(P.STATUS_SUCCESS)
    assert read_for(port, 0.1) == b""


@pytest.mark.parametrize("bad", [
    bytes.fromhex("AA 00 03 21 20"),                 # checksum wrong
    bytes.fromhex("AA 00 02 00"),                    # LEN below 3
    bytes.fromhex("AA FF FF 00"),                    # LEN too long
    P.packet(b"\x99"),                               # unknown opcode
    P.write_block(b"x" * 10),                        # WRITE with no open file
    P.open_file(100),                                # OPEN before ERASE
])
def test_bad_packets_are_nacked(rom, bad):
    emu, port = rom
    connect(port)
    port.write(bad)
    assert read_n(port, 5) == P.NACK
    port.write(P.ping())                             # still in sync afterwards
    assert read_n(port, 5) == P.ACK


def test_garbage_before_sync_is_skipped(rom):
    emu, port = rom
    connect(port)
    port.write(b"\x00\x00\x13\x37" + P.ping())
    assert read_n(port, 5) == P.ACK


def session(port, data, *, close_arg=P.FILE_META_IMAGE1, size=None):
    port.write(P.erase())
    assert read_n(port, 5) == P.ACK
    port.write(P.open_file(len(data) if size is None else size))
    assert read_n(port, 5) == P.ACK
    for i in range(0, len(data), 240):
        port.write(P.write_block(data[i:i + 240]))
        assert read_n(port, 5) == P.ACK
    port.write(P.close_file(close_arg))
    return read_n(port, 5)


def test_keeps_the_written_file_after_a_good_close(rom):
    emu, port = rom
    img = synthetic_image(mss_size=500, bss_size=600)
    connect(port)
    assert session(port, img) == P.ACK
    assert emu.image == img and emu.close_results == [True]


def test_close_checks_the_trailing_crc32(rom):
    emu, port = rom
    img = bytearray(synthetic_image(mss_size=500, bss_size=600))
    img[-1] ^= 1
    connect(port)
    assert session(port, bytes(img)) == P.NACK
    assert emu.image is None and emu.close_results == [False]


def test_raw_non_meta_bin_is_nacked_at_close(rom):
    emu, port = rom
    raw = b"\x12" * 1000
    raw += struct.pack("<I", zlib.crc32(raw))
    connect(port)
    assert session(port, raw) == P.NACK and emu.image is None


def test_incomplete_file_is_nacked_at_close(rom):
    emu, port = rom
    img = synthetic_image(mss_size=500, bss_size=600)
    connect(port)
    assert session(port, img[:-240], size=len(img)) == P.NACK and emu.image is None


def test_write_past_the_opened_size_is_nacked(rom):
    emu, port = rom
    connect(port)
    port.write(P.erase() + P.open_file(10))
    assert read_n(port, 10) == P.ACK * 2
    port.write(P.write_block(b"y" * 11))
    assert read_n(port, 5) == P.NACK


def test_break_mid_session_discards_the_open_file(rom):
    emu, port = rom
    img = synthetic_image(mss_size=500, bss_size=600)
    connect(port)
    port.write(P.erase() + P.open_file(len(img)) + P.write_block(img[:240]))
    assert read_n(port, 15) == P.ACK * 3
    assert connect(port) == b"\x00\x00" + P.ACK
    port.write(P.close_file())
    assert read_n(port, 5) == P.NACK


def test_line_settings_other_than_115200_are_garbage(rom):
    emu, port = rom
    connect(port)
    port.baudrate = 921600
    port.write(P.ping())
    assert read_for(port, 0.15) == b""
    port.baudrate = 115200
    port.write(P.ping())
    assert read_n(port, 5) == P.ACK


def test_functional_mode_ignores_break_and_answers_version():
    emu = RomEmulator(mode="functional", version_reply="FG 1.2.3")
    port = EmulatorPort(emu)
    try:
        port.break_condition = True
        assert read_for(port, 0.15) == b""
        port.break_condition = False
        port.write(b"version\n")
        assert b"FG 1.2.3" in read_for(port, 0.2)
    finally:
        emu.stop()


def test_rfc2217_carries_break_and_data_in_order():
    with Rfc2217Server(RomEmulator(Faults(leading_zeros=1))) as srv:
        s = serial.serial_for_url(srv.url, baudrate=115200, timeout=0.05)
        try:
            s.write(P.ping())                      # before BREAK: ignored
            s.break_condition = True
            got = read_n(s, 6)
            s.break_condition = False
            assert got == b"\x00" + P.ACK
            s.write(P.get_status())
            assert read_n(s, 4) == P.status_frame(P.STATUS_NONE)
            s.write(b"\xff" + P.ping())            # 0xFF (telnet IAC) survives escaping; skipped by the ROM
            assert read_n(s, 5) == P.ACK
        finally:
            s.close()


def test_plain_socket_cannot_carry_break():
    """socket:// has no BREAK (pyserial ignores break_condition there): the ROM never answers."""
    with Rfc2217Server(RomEmulator()) as srv:
        s = serial.serial_for_url(f"socket://{srv.host}:{srv.port}", timeout=0.05)
        try:
            s.break_condition = True
            data = read_for(s, 0.3)
            s.break_condition = False
            assert P.ACK not in data and srv.emulator.breaks == 0
        finally:
            s.close()


def test_command_line_serves_and_writes_the_file(tmp_path):
    from fusegrasp.flash.flasher import flash_image

    img = synthetic_image(mss_size=400, bss_size=500)
    out, url_file = tmp_path / "got.bin", tmp_path / "url"
    proc = subprocess.Popen([sys.executable, "-m", "fusegrasp.emulate.bootloader", "--out", str(out),
                             "--url-file", str(url_file), "--leading-zeros", "3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("rfc2217://127.0.0.1:") and url_file.read_text().strip() == url
        flash_image(url, img, ack_timeout_s=1.0, break_timeout_s=1.0)
        assert out.read_bytes() == img
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_queued_client_that_gives_up_does_not_lock_the_server_up():
    """A client that connects while another is served and resets before its turn: the server drops it
    (its RFC 2217 negotiation fails on the dead socket) and the next flash still works."""
    import socket

    from fusegrasp.flash.flasher import flash_image

    img = synthetic_image(mss_size=400, bss_size=500)
    with Rfc2217Server(RomEmulator()) as srv:
        first = serial.serial_for_url(srv.url, timeout=0.05)          # being served
        queued = socket.create_connection((srv.host, srv.port))       # waits in the listen backlog
        queued.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        queued.close()                                                # gives up: RST
        first.close()
        flash_image(srv.url, img, ack_timeout_s=1.0, break_timeout_s=1.0)
        assert srv.emulator.image == img
