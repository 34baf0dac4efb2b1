"""The CLI tap across a device reset: bytes the host sends while the device is gone are lost (as a
USB-UART bridge loses them), and the host's connection keeps forwarding to the next device."""
from __future__ import annotations

import socket
import time

from fusegrasp.emulate.tap import CliTap


def _device():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    return s


def _recv_until(sock: socket.socket, want: bytes, timeout_s: float = 3.0) -> bytes:
    sock.settimeout(0.1)
    got, deadline = b"", time.monotonic() + timeout_s
    while want not in got and time.monotonic() < deadline:
        try:
            got += sock.recv(4096)
        except socket.timeout:
            pass
    return got


def test_cli_tap_forwards_to_the_next_device_after_a_send_during_the_reset():
    old_dev = _device()
    tap = CliTap(old_dev.getsockname())
    try:
        old_conn, _ = old_dev.accept()
        host = socket.create_connection(("127.0.0.1", tap.port))
        host.sendall(b"sensorStop\r\n")
        assert b"sensorStop" in _recv_until(old_conn, b"sensorStop")
        old_conn.close()                       # the board resets: its end of the line goes away
        old_dev.close()
        time.sleep(0.1)
        tap._up.shutdown(socket.SHUT_RDWR)     # the tap's upstream is dead before it is retargeted
        host.sendall(b"lost while resetting\r\n")
        time.sleep(0.2)
        new_dev = _device()
        tap.retarget(new_dev.getsockname())
        new_conn, _ = new_dev.accept()
        host.sendall(b"%sync 1\r\n")
        got = _recv_until(new_conn, b"%sync 1")
        assert b"%sync 1" in got and b"lost" not in got
        new_conn.sendall(b"%sync 1\r\nSkipped\r\nmmwDemo:/>")
        assert b"Skipped" in _recv_until(host, b"mmwDemo:/>")
        assert tap.lines[-1] == "%sync 1"
        host.close(), new_conn.close(), new_dev.close()
    finally:
        tap.close()
