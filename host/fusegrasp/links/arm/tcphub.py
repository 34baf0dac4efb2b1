"""python-can interface ``tcp_hub``: a member of a CAN bus shared by the processes of one host.

The bus itself is a small TCP hub (``fusegrasp.emulate.canhub.CanHub``, what ``fusegrasp emulate``
serves its simulated arm on) bound to loopback. python-can's ``virtual`` bus does not leave its process;
``udp_multicast`` does, but binds every address, so anyone on the LAN could command the arm::

    bus = TcpHubBus("127.0.0.1:PORT")                 # or open_arm("tcp_hub:127.0.0.1:PORT")

:func:`fusegrasp.links.arm.open_arm` builds this class itself, so ``tcp_hub`` works without the package
being installed; installed, it is also python-can's ``can.Bus(interface="tcp_hub", channel=...)``
(the ``can.interface`` entry point in pyproject.toml).

On the socket a frame is a 2-byte big-endian length and the message packed as python-can's
``udp_multicast`` packs it (msgpack). Every frame a member sends reaches every other member (not itself),
in order.
"""
from __future__ import annotations

import ipaddress
import select
import socket
import struct
import threading
import time
from collections import deque

import can
from can.interfaces.udp_multicast.utils import pack_message, unpack_message

__all__ = ["INTERFACE", "LENGTH", "TcpHubBus", "cut_frames", "is_loopback", "split_channel"]

INTERFACE = "tcp_hub"
LENGTH = struct.Struct(">H")


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (a name, or "" for every address, is not known to be)."""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def split_channel(channel) -> tuple[str, int]:
    """``"HOST:PORT"`` → (host, port); ``ValueError`` naming the channel otherwise."""
    host, sep, port = str(channel).rpartition(":")
    if not sep or not host or not port.isdigit() or int(port) > 65535:
        raise ValueError(f"{INTERFACE} channel must be HOST:PORT (e.g. 127.0.0.1:5000), not {channel!r}")
    return host, int(port)


def cut_frames(buf: bytearray) -> list[bytes]:
    """Cut the complete length-prefixed frames (prefix included) off the front of ``buf``."""
    out = []
    while len(buf) >= LENGTH.size and len(buf) >= LENGTH.size + LENGTH.unpack_from(buf)[0]:
        n = LENGTH.size + LENGTH.unpack_from(buf)[0]
        out.append(bytes(buf[:n]))
        del buf[:n]
    return out


class TcpHubBus(can.BusABC):
    """A member of the hub at ``channel`` (``HOST:PORT``). Received messages carry their receive time
    (``time.time()``), as a CAN adapter stamps them."""

    def __init__(self, channel, can_filters=None, **kwargs):
        try:
            host, port = split_channel(channel)
            self._sock = socket.create_connection((host, port), timeout=5)
        except (ValueError, OSError) as exc:
            raise can.CanInitializationError(f"cannot join the CAN hub at {channel}: {exc}") from exc
        self._sock.settimeout(None)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._buf = bytearray()
        self._pending: deque = deque()
        self._send_lock = threading.Lock()
        self.channel = str(channel)
        self.channel_info = f"{INTERFACE} {channel}"
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        blob = pack_message(msg)
        try:
            with self._send_lock:
                self._sock.sendall(LENGTH.pack(len(blob)) + blob)
        except OSError as exc:
            raise can.CanOperationError(f"{self.channel_info}: send failed: {exc}") from exc

    def _recv_internal(self, timeout: float | None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._pending:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            if not select.select([self._sock], [], [], left)[0]:
                return None, False
            try:
                data = self._sock.recv(65536)
            except OSError as exc:
                raise can.CanOperationError(f"{self.channel_info}: receive failed: {exc}") from exc
            if not data:
                raise can.CanOperationError(f"{self.channel_info}: the hub closed the connection")
            self._buf += data
            stamp = {"timestamp": time.time(), "channel": self.channel, "is_rx": True}
            for f in cut_frames(self._buf):
                try:
                    self._pending.append(unpack_message(f[LENGTH.size:], replace=stamp, check=True))
                except Exception as exc:   # noqa: BLE001 — msgpack and Message raise several types
                    raise can.CanOperationError(f"{self.channel_info}: undecodable frame ({exc})") from exc
        return self._pending.popleft(), False

    def shutdown(self) -> None:
        super().shutdown()
        self._sock.close()
