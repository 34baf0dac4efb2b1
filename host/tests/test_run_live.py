"""`fusegrasp run --live`: the run session's channels served live to Foxglove on loopback.

A client speaks Foxglove's WebSocket protocol (``foxglove.sdk.v1``) by hand here — a handshake, the
server's text frames, one masked ``subscribe`` — so the test needs nothing beyond the standard library."""
from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time

import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.run.session import RunSession
from fusegrasp.session import open_session


class _Client:
    def __init__(self, port: int):
        self.s = socket.create_connection(("127.0.0.1", port), timeout=5)
        key = base64.b64encode(os.urandom(16)).decode()
        self.s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                        f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                        "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            buf += self.s.recv(4096)
        head, self.buf = buf.split(b"\r\n\r\n", 1)
        self.status = head.decode().splitlines()[0]

    def send_text(self, obj: dict) -> None:
        data = json.dumps(obj).encode()
        mask = os.urandom(4)
        assert len(data) < 126
        self.s.sendall(bytes([0x81, 0x80 | len(data)]) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def frames(self, until, timeout_s: float = 5.0) -> list:
        """Frames (opcode, payload) until ``until(frames)`` holds or the time is up."""
        out, t_end = [], time.time() + timeout_s
        while time.time() < t_end and not until(out):
            while len(self.buf) >= 2:
                n, off = self.buf[1] & 0x7F, 2
                if n == 126:
                    n, off = struct.unpack(">H", self.buf[2:4])[0], 4
                elif n == 127:
                    n, off = struct.unpack(">Q", self.buf[2:10])[0], 10
                if len(self.buf) < off + n:
                    break
                out.append((self.buf[0] & 0x0F, self.buf[off:off + n]))
                self.buf = self.buf[off + n:]
            try:
                self.s.settimeout(0.1)
                self.buf += self.s.recv(65536)
            except socket.timeout:
                pass
        return out


def _advertised(frames) -> dict:
    return {c["topic"]: c for op, p in frames if op == 1 for m in [json.loads(p)] if m["op"] == "advertise"
            for c in m["channels"]}


def test_the_live_view_serves_the_sessions_channels_on_loopback(tmp_path):
    with RunSession(tmp_path / "run.mcap", default_config(), live_port=0) as rs:
        assert rs.live_url.startswith("ws://127.0.0.1:")
        c = _Client(rs.live.port)
        assert "101" in c.status
        img = np.arange(48, dtype=np.uint8).reshape(4, 4, 3)
        rs.image("/run/camera/color", img, 1.0)
        rs.write_json("/run/events", {"stage": "capture"}, 1.0)
        ads = _advertised(c.frames(lambda f: {"/run/camera/color", "/run/events"} <= set(_advertised(f))))
        # the image on Foxglove's published schema, the events as JSON
        assert ads["/run/camera/color"]["schemaName"] == "foxglove.RawImage"
        assert ads["/run/camera/color"]["encoding"] == "protobuf" and ads["/run/events"]["encoding"] == "json"
        c.send_text({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ads["/run/events"]["id"]}]})
        time.sleep(0.3)
        rs.write_json("/run/events", {"stage": "scan"}, 2.0)
        got = [p for op, p in c.frames(lambda f: any(op == 2 for op, _ in f)) if op == 2]
        # a binary message-data frame: opcode 1, the subscription id, the log time, the message
        assert got and got[0][0] == 1 and struct.unpack("<I", got[0][1:5])[0] == 7
        assert struct.unpack("<Q", got[0][5:13])[0] == 2_000_000_000
        assert json.loads(got[0][13:]) == {"stage": "scan"}
    # the file holds the same, and the server is gone with the session
    s = open_session(tmp_path / "run.mcap")
    assert {"/run/camera/color", "/run/events"} <= set(s.topics)
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", c.s.getpeername()[1]), timeout=1)


def test_a_live_port_that_is_taken_is_one_clear_error(tmp_path):
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen(1)
    port = blocker.getsockname()[1]
    try:
        with pytest.raises(ValueError, match=f"--live {port}: cannot serve the live view on 127.0.0.1"):
            RunSession(tmp_path / "run.mcap", default_config(), live_port=port)
    finally:
        blocker.close()
