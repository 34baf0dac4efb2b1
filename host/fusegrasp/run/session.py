"""One MCAP session per run: the recorded channels of every scan and capture (docs/session-format.md,
copied in as they were recorded) and each stage's products on Foxglove's published schemas
(``foxglove-sdk``'s protobuf messages: Foxglove shows them as they are), plus the run's events as JSON.

=====================  ==========================  =====================================================
topic                  schema (protobuf)           what
=====================  ==========================  =====================================================
/run/camera/color      foxglove.RawImage (rgb8)    the capture the stages read (320 × 240, the networks' view)
/run/radar/image       foxglove.RawImage (mono8)   radar evidence in the camera view (peak over the z-stack)
/run/depth/completed   foxglove.RawImage (32FC1)   the completed depth (m)
/run/depth/raw         foxglove.RawImage (32FC1)   the camera's raw depth (m, 0 = none)
/run/materials         foxglove.SceneUpdate        each object: a box at its place, its class, confidence, force
/run/grasps            foxglove.SceneUpdate        grasp candidates (arrows) and the chosen one (the jaws)
/tf                    foxglove.FrameTransforms    world → tool (the arm's pose), tool → camera (the mount)
/run/log               foxglove.Log                the run's log lines
/run/arm/commands      json                        every arm and gripper command and its reply
/run/events            json                        stages, decisions, faults, outcomes
/run/summary           json                        the summary (`fusegrasp run --json`)
=====================  ==========================  =====================================================

The session's writer flushes after each stage, so a run that ends early (Ctrl-C, a fault) keeps
everything before it readable (the reader's linear scan, docs/session-format.md).

Live view (``live_port``): the same Foxglove channels and the JSON ones go, as they are written, to a
``foxglove-sdk`` WebSocket server on loopback (Foxglove: open connection, ``ws://127.0.0.1:PORT``); the
file is written the same either way.
"""
from __future__ import annotations

import json
import time

import numpy as np

from ..session import SessionWriter
from ..session.mcap_session import _ns

__all__ = ["RunSession", "FOXGLOVE_TOPICS"]

FOXGLOVE_TOPICS = {"/run/camera/color": "RawImage", "/run/radar/image": "RawImage", "/run/depth/completed": "RawImage",
                   "/run/depth/raw": "RawImage", "/run/materials": "SceneUpdate", "/run/grasps": "SceneUpdate",
                   "/tf": "FrameTransforms", "/run/log": "Log"}
_COLOURS = {"glass": (0.0, 0.75, 1.0), "plastic": (1.0, 0.6, 0.0), "opaque": (0.7, 0.7, 0.7)}


def _m():
    import foxglove.messages as m

    return m


def _stamp(t_s: float):
    ns = _ns(t_s)
    return _m().Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _pose(xyz, quat_xyzw=(0.0, 0.0, 0.0, 1.0)):
    m = _m()
    x, y, z, w = (float(v) for v in quat_xyzw)
    return m.Pose(position=m.Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
                  orientation=m.Quaternion(x=x, y=y, z=z, w=w))


def _yaw_quat_xyzw(yaw_rad: float) -> tuple:
    return (0.0, 0.0, float(np.sin(yaw_rad / 2)), float(np.cos(yaw_rad / 2)))


class RunSession(SessionWriter):
    """A :class:`~fusegrasp.session.SessionWriter` with Foxglove channels (module docstring)."""

    def __init__(self, path, config, *, metadata=None, live_port: int | None = None):
        super().__init__(path, config, metadata=metadata)
        self._schemas: dict[str, int] = {}
        self.copied: set[str] = set()
        self.live = None
        self._live_channels: dict = {}
        if live_port is not None:
            import foxglove

            self._ctx = foxglove.Context()
            try:
                # loopback only: the live view is for the operator's machine, never the robot's network
                self.live = foxglove.start_server(name="fusegrasp run", host="127.0.0.1", port=int(live_port),
                                                  context=self._ctx)
            except Exception as exc:                     # noqa: BLE001  (the SDK raises its own error types)
                super().close()
                raise ValueError(f"--live {live_port}: cannot serve the live view on 127.0.0.1 ({exc})") from None

    @property
    def live_url(self) -> str | None:
        return None if self.live is None else f"ws://127.0.0.1:{self.live.port}"

    def _live_log(self, topic: str, data: bytes, log_ns: int, schema=None) -> None:
        import foxglove

        ch = self._live_channels.get(topic)
        if ch is None:
            if schema is None:
                ch = foxglove.Channel(topic, message_encoding="json", context=self._ctx)
            else:
                ch = foxglove.Channel(topic, message_encoding="protobuf", context=self._ctx,
                                      schema=foxglove.Schema(name=schema.name, encoding=schema.encoding,
                                                             data=bytes(schema.data)))
            self._live_channels[topic] = ch
        ch.log(data, log_time=max(int(log_ns), 0))

    def write_json(self, topic: str, obj: dict, log_time_s: float = 0.0) -> None:
        super().write_json(topic, obj, log_time_s)
        if self.live is not None and topic.startswith("/run/"):
            from ..session.mcap_session import _json_default

            self._live_log(topic, json.dumps(obj, default=_json_default).encode(), _ns(log_time_s))

    def close(self) -> None:
        super().close()
        if self.live is not None:
            self.live.stop()
            self.live = None

    # ------------------------------------------------------------------ Foxglove channels
    def _fox_channel(self, topic: str, msg) -> None:
        if topic in self._channels:
            return
        s = type(msg).get_schema()
        if s.name not in self._schemas:
            self._schemas[s.name] = self._w.register_schema(name=s.name, encoding=s.encoding, data=bytes(s.data))
        self._channels[topic] = self._w.register_channel(topic, "protobuf", self._schemas[s.name])

    def write_foxglove(self, topic: str, msg, t_s: float) -> None:
        self._fox_channel(topic, msg)
        data = msg.encode()
        self._write(topic, data, _ns(t_s), _ns(t_s))
        if self.live is not None:
            self._live_log(topic, data, _ns(t_s), type(msg).get_schema())

    def image(self, topic: str, a: np.ndarray, t_s: float, frame_id: str = "camera") -> None:
        a = np.ascontiguousarray(a)
        if a.ndim == 3 and a.dtype == np.uint8:
            enc, step = "rgb8", a.shape[1] * 3
        elif a.dtype == np.uint8:
            enc, step = "mono8", a.shape[1]
        else:
            a = np.ascontiguousarray(a, dtype="<f4")
            enc, step = "32FC1", a.shape[1] * 4
        self.write_foxglove(topic, _m().RawImage(timestamp=_stamp(t_s), frame_id=frame_id, width=int(a.shape[1]),
                                                 height=int(a.shape[0]), encoding=enc, step=int(step),
                                                 data=a.tobytes()), t_s)

    def transforms(self, t_s: float, tool_xyz, tool_quat_wxyz, mount_xyz=None, mount_quat_wxyz=None) -> None:
        m = _m()
        w, x, y, z = (float(v) for v in tool_quat_wxyz)
        tfs = [m.FrameTransform(timestamp=_stamp(t_s), parent_frame_id="world", child_frame_id="tool",
                                translation=m.Vector3(x=float(tool_xyz[0]), y=float(tool_xyz[1]), z=float(tool_xyz[2])),
                                rotation=m.Quaternion(x=x, y=y, z=z, w=w))]
        if mount_xyz is not None:
            w, x, y, z = (float(v) for v in mount_quat_wxyz)
            tfs.append(m.FrameTransform(timestamp=_stamp(t_s), parent_frame_id="tool", child_frame_id="camera",
                                        translation=m.Vector3(x=float(mount_xyz[0]), y=float(mount_xyz[1]),
                                                              z=float(mount_xyz[2])),
                                        rotation=m.Quaternion(x=x, y=y, z=z, w=w)))
        self.write_foxglove("/tf", m.FrameTransforms(transforms=tfs), t_s)

    def materials(self, t_s: float, objects: list[dict]) -> None:
        """``objects``: dicts with ``centre_m``, ``size_m``, ``material``, ``confidence``, ``force_n``."""
        m = _m()
        ents = []
        for i, o in enumerate(objects):
            r, g, b = _COLOURS.get(o["material"], (1.0, 1.0, 1.0))
            c = o["centre_m"]
            force = "no force" if o.get("force_n") is None else f"{o['force_n']:.1f} N"
            ents.append(m.SceneEntity(
                timestamp=_stamp(t_s), frame_id="world", id=f"object-{i}", frame_locked=True,
                cubes=[m.CubePrimitive(pose=_pose(c), size=m.Vector3(x=float(o["size_m"][0]), y=float(o["size_m"][1]),
                                                                      z=float(o["size_m"][2])),
                                       color=m.Color(r=r, g=g, b=b, a=0.4))],
                texts=[m.TextPrimitive(pose=_pose((c[0], c[1], c[2] + o["size_m"][2] / 2 + 0.02)), billboard=True,
                                       font_size=14, scale_invariant=True, color=m.Color(r=1, g=1, b=1, a=1),
                                       text=f"{o['material']} {o['confidence']:.2f} {force}")]))
        self.write_foxglove("/run/materials", m.SceneUpdate(entities=ents), t_s)

    def grasps(self, t_s: float, candidates: list[dict], chosen: dict | None) -> None:
        """``candidates``: dicts with ``position_m``, ``yaw_rad``, ``opening_m``, ``quality``, ``state``."""
        m = _m()
        ents = []
        for i, g in enumerate(candidates):
            col = {"chosen": (0.0, 1.0, 0.0), "refused": (1.0, 0.1, 0.1)}.get(g.get("state"), (1.0, 1.0, 0.0))
            ents.append(m.SceneEntity(
                timestamp=_stamp(t_s), frame_id="world", id=f"grasp-{i}", frame_locked=True,
                arrows=[m.ArrowPrimitive(pose=_pose(g["position_m"], (0.0, 0.7071068, 0.0, 0.7071068)),
                                         shaft_length=0.04, shaft_diameter=0.003, head_length=0.01, head_diameter=0.008,
                                         color=m.Color(r=col[0], g=col[1], b=col[2], a=0.9))],
                texts=[m.TextPrimitive(pose=_pose(np.add(g["position_m"], (0, 0, 0.05))), billboard=True, font_size=11,
                                       scale_invariant=True, color=m.Color(r=col[0], g=col[1], b=col[2], a=1),
                                       text=f"{i + 1}: q {g['quality']:.2f}" + (f" ({g['why']})" if g.get("why") else ""))]))
        if chosen is not None:
            q = _yaw_quat_xyzw(chosen["yaw_rad"])
            p = np.asarray(chosen["position_m"], float)
            d = np.array([np.cos(chosen["yaw_rad"]), np.sin(chosen["yaw_rad"]), 0.0])
            half = chosen["opening_m"] / 2 + 0.005
            ents.append(m.SceneEntity(
                timestamp=_stamp(t_s), frame_id="world", id="chosen-jaws", frame_locked=True,
                cubes=[m.CubePrimitive(pose=_pose(p + s * half * d + (0, 0, 0.02), q), size=m.Vector3(x=0.01, y=0.02, z=0.04),
                                       color=m.Color(r=0.0, g=1.0, b=0.0, a=0.7)) for s in (-1.0, 1.0)]))
        self.write_foxglove("/run/grasps", m.SceneUpdate(entities=ents), t_s)

    def log_line(self, t_s: float, level: str, text: str) -> None:
        m = _m()
        lv = {"debug": m.LogLevel.Debug, "info": m.LogLevel.Info, "warning": m.LogLevel.Warning,
              "error": m.LogLevel.Error}.get(level, m.LogLevel.Info)
        self.write_foxglove("/run/log", m.Log(timestamp=_stamp(t_s), level=lv, message=text, name="fusegrasp.run",
                                              file="", line=0), t_s)

    def event(self, topic: str, obj: dict, t_s: float | None = None) -> None:
        self.write_json(topic, obj, time.monotonic() if t_s is None else t_s)
        self.flush()

    # ------------------------------------------------------------------ recorded sessions
    def copy_session(self, path) -> int:
        """Append the messages of a recorded session (scan or capture) on their own channels, as recorded
        (its /config is this session's already); the number copied."""
        from mcap.reader import NonSeekingReader

        n = 0
        self.copied.add(str(path))
        with open(path, "rb") as fh:
            reader = NonSeekingReader(fh)      # a file whose writer was cut short has no summary to seek by
            for _schema, channel, msg in reader.iter_messages():
                if channel.topic == "/config":
                    continue
                self._write(channel.topic, msg.data, msg.log_time, msg.publish_time)
                n += 1
        self.flush()
        return n
