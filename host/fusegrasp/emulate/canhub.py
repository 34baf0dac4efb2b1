"""A CAN bus shared by the processes of this host: a small TCP hub on loopback, joined through the
python-can interface ``tcp_hub`` (:mod:`fusegrasp.links.arm.tcphub`, which also defines the framing).

The emulator serves its simulated arm on it. python-can's ``virtual`` bus does not leave its process;
``udp_multicast`` does, but binds every address, so anyone on the LAN could command the arm. The hub
binds 127.0.0.1 (a non-loopback address is refused unless ``allow_network=True``)::

    hub = CanHub().start()                                       # 127.0.0.1, a free port
    arm = open_arm(f"tcp_hub:{hub.channel}", config=cfg)       # "127.0.0.1:PORT", from any process

(or ``fusegrasp record --arm tcp_hub:127.0.0.1:PORT``). Every frame a member sends reaches every other
member (not itself), in order. A member that stops reading loses its connection once ``MAX_BACKLOG``
bytes wait for it, so a stalled listener cannot hold up the commands the others send to the arm.
"""
from __future__ import annotations

import logging
import selectors
import socket
import threading

from fusegrasp.links.arm.tcphub import INTERFACE, TcpHubBus, cut_frames, is_loopback, split_channel

log = logging.getLogger(__name__)

__all__ = ["CanHub", "TcpHubBus", "INTERFACE", "is_loopback", "split_channel"]


class CanHub:
    """The hub: relays every frame a member sends to all the other members."""

    MAX_BACKLOG = 1 << 20

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, allow_network: bool = False):
        if not is_loopback(host) and not allow_network:
            raise ValueError(f"CAN hub on {host!r}: binding a non-loopback address would put the bus on the "
                             f"network; pass allow_network=True to do so on purpose")
        try:
            self._ls = socket.create_server((host, port))
        except OSError as exc:            # port taken, address not on this host, a name that does not resolve
            raise ValueError(f"CAN hub: cannot listen on {host}:{port}: {exc}") from None
        self._ls.setblocking(False)
        self.host, self.port = self._ls.getsockname()[:2]
        self._sel = selectors.DefaultSelector()
        self._rx: dict[socket.socket, bytearray] = {}
        self._tx: dict[socket.socket, bytearray] = {}
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def channel(self) -> str:
        return f"{self.host}:{self.port}"

    @property
    def members(self) -> int:
        return len(self._rx)

    def start(self) -> "CanHub":
        self._sel.register(self._ls, selectors.EVENT_READ)
        self._sel.register(self._wake_r, selectors.EVENT_READ)
        self._thread = threading.Thread(target=self._run, daemon=True, name="can-hub")
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._wake_w.send(b"x")
        if self._thread is not None:
            self._thread.join(5)
        for s in [*self._rx, self._ls, self._wake_r, self._wake_w]:
            s.close()
        self._sel.close()

    def __enter__(self) -> "CanHub":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            for key, events in self._sel.select(0.5):
                s = key.fileobj
                if s is self._ls:
                    self._accept()
                elif s in self._rx:        # a member (not the wake-up socket, nor one dropped in this round)
                    if events & selectors.EVENT_READ:
                        self._read(s)
                    if events & selectors.EVENT_WRITE and s in self._tx:
                        self._flush(s)

    def _accept(self) -> None:
        try:
            c, _ = self._ls.accept()
        except OSError:
            return
        c.setblocking(False)
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._rx[c], self._tx[c] = bytearray(), bytearray()
        self._sel.register(c, selectors.EVENT_READ)

    def _drop(self, s: socket.socket, why: str) -> None:
        log.info("CAN hub %s: member dropped (%s)", self.channel, why)
        self._sel.unregister(s)
        del self._rx[s], self._tx[s]
        s.close()

    def _read(self, s: socket.socket) -> None:
        try:
            data = s.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            return self._drop(s, str(exc))
        if not data:
            return self._drop(s, "disconnected")
        self._rx[s] += data
        frames = b"".join(cut_frames(self._rx[s]))
        if frames:
            for other in [m for m in self._tx if m is not s]:
                self._tx[other] += frames
                self._flush(other)

    def _flush(self, s: socket.socket) -> None:
        tx = self._tx[s]
        try:
            del tx[:s.send(tx)]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError as exc:
            return self._drop(s, str(exc))
        if len(tx) > self.MAX_BACKLOG:
            return self._drop(s, f"{len(tx)} bytes waiting: it stopped reading")
        self._sel.modify(s, selectors.EVENT_READ | (selectors.EVENT_WRITE if tx else 0))
