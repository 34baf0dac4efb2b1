"""Scan sessions: one MCAP file per scan, written by the simulator, the recorder and the emulator.

Channels (docs/session-format.md is the reference):

=================  ======================  ===============================================================
topic              message encoding        payload
=================  ======================  ===============================================================
/config            ``toml``                the project configuration (``fusegrasp.config`` TOML)
/config/cfg        ``ti-cfg``              the TI CLI lines sent to the radar (optional)
/radar/frames      ``fusegrasp.wire``      one data-port frame, exactly the bytes of docs/wire-format.md
/radar/adc         ``fusegrasp.adc.v1``    raw ADC of one frame (header + int16 I,Q), for the firmware path
/arm/pose          ``fusegrasp.pose.v1``   one end-effector pose sample
/calibration       ``json``                calibration parameters (``CalibrationParams.to_dict``)
/truth             ``json``                simulator ground truth (scene, injected errors)
/camera/depth      ``fusegrasp.image.v1``  one depth image (Z16, units in /camera/intrinsics)
/camera/color      ``fusegrasp.image.v1``  one colour image (RGB8, BGR8 or YUYV)
/camera/intrinsics ``json``                camera intrinsics, depth scale, depth-to-colour extrinsics
/arm/can           ``fusegrasp.can.v1``    one raw CAN frame of the arm bus (recorder, optional)
/record/stats      ``json``                recorder accounting: frames, drops, gaps, decoder counts
=================  ======================  ===============================================================

Every message's MCAP ``log_time`` is the host receive time and ``publish_time`` the sender's own clock
(device ticks / tick rate for radar frames, the arm's timestamp for poses), both in nanoseconds.

Writes use small chunks and are flushed as they go; a file whose writer crashed has no summary, and the
reader then falls back to a linear scan that returns every complete chunk (nothing recorded before the
crash but the last partial chunk is lost).
"""
from __future__ import annotations

import io
import json
import logging
import struct
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.reader import breakup_chunk, make_reader
from mcap.records import Channel, Chunk, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from ..config import Config, config_from_dict, dumps_config

log = logging.getLogger("fusegrasp.session")

TOPIC_CONFIG = "/config"
TOPIC_TI_CFG = "/config/cfg"
TOPIC_FRAMES = "/radar/frames"
TOPIC_ADC = "/radar/adc"
TOPIC_POSE = "/arm/pose"
TOPIC_CALIBRATION = "/calibration"
TOPIC_TRUTH = "/truth"
TOPIC_DEPTH = "/camera/depth"
TOPIC_COLOR = "/camera/color"
TOPIC_INTRINSICS = "/camera/intrinsics"
TOPIC_ARM_CAN = "/arm/can"
TOPIC_RECORD_STATS = "/record/stats"

ENCODINGS = {
    TOPIC_CONFIG: "toml", TOPIC_TI_CFG: "ti-cfg", TOPIC_FRAMES: "fusegrasp.wire", TOPIC_ADC: "fusegrasp.adc.v1",
    TOPIC_POSE: "fusegrasp.pose.v1", TOPIC_CALIBRATION: "json", TOPIC_TRUTH: "json",
    TOPIC_DEPTH: "fusegrasp.image.v1", TOPIC_COLOR: "fusegrasp.image.v1", TOPIC_INTRINSICS: "json",
    TOPIC_ARM_CAN: "fusegrasp.can.v1", TOPIC_RECORD_STATS: "json",
}
#: image: format fourcc (b"Z16 ", b"RGB8", b"BGR8", b"YUYV"), width, height, frame number; then the pixels
IMAGE_HEADER = struct.Struct("<4sHHI")
IMAGE_FORMATS = {b"Z16 ": ("<u2", 1), b"RGB8": ("u1", 3), b"BGR8": ("u1", 3), b"YUYV": ("u1", 2)}
#: raw CAN frame: arbitration id, flags (bit 0 extended id), dlc; then the data bytes
CAN_HEADER = struct.Struct("<IBB")

#: seq, arm time (s), x y z (m), quaternion w x y z
POSE = struct.Struct("<Id3d4d")
#: frame_number, frame_start_ticks, tick_rate_hz, n_chirps, n_rx, n_samples, saturated(0/1)
ADC_HEADER = struct.Struct("<IQIHHHH")

POSE_DTYPE = np.dtype([("seq", "<u4"), ("arm_time_s", "<f8"), ("host_time_s", "<f8"),
                       ("xyz_m", "<f8", (3,)), ("quat_wxyz", "<f8", (4,))])


class SessionError(ValueError):
    """A session file that cannot be read or lacks what the caller needs; says which file and stream."""


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


class SessionWriter:
    """Write a scan session. Use as a context manager; ``close`` writes the MCAP summary.

    ``chunk_size`` is small (64 KiB) so a crash loses at most that much: the file stays readable.
    """

    def __init__(self, path: str | Path, config: Config, *, metadata: dict[str, str] | None = None,
                 chunk_size: int = 64 * 1024):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "wb")
        self._w = Writer(self._fh, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile="fusegrasp", library="fusegrasp-edge")
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._closed = False
        self.counts: dict[str, int] = {}
        self._write(TOPIC_CONFIG, dumps_config(config).encode(), 0, 0)
        if metadata:
            self._w.add_metadata("session", {str(k): str(v) for k, v in metadata.items()})

    def _channel(self, topic: str) -> int:
        if topic not in self._channels:
            self._channels[topic] = self._w.register_channel(topic, ENCODINGS.get(topic, "binary"), 0)
        return self._channels[topic]

    def _write(self, topic: str, data: bytes, log_ns: int, pub_ns: int) -> None:
        if self._closed:
            raise SessionError(f"{self.path}: write to {topic} after close")
        ch = self._channel(topic)
        seq = self._seq.get(topic, 0)
        self._w.add_message(ch, log_time=max(log_ns, 0), data=data, publish_time=max(pub_ns, 0), sequence=seq)
        self._seq[topic] = seq + 1
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def write_ti_cfg(self, lines: list[str]) -> None:
        self._write(TOPIC_TI_CFG, ("\n".join(lines) + "\n").encode(), 0, 0)

    def write_radar_frame(self, wire_bytes: bytes, host_time_s: float, device_time_s: float) -> None:
        self._write(TOPIC_FRAMES, bytes(wire_bytes), _ns(host_time_s), _ns(device_time_s))

    def write_adc_frame(self, adc: np.ndarray, frame_number: int, device_ticks: int, tick_rate_hz: int,
                        host_time_s: float, *, saturated: bool = False) -> None:
        """``adc``: complex (n_chirps, n_rx, n_samples) or int16 (…, 2) I,Q pairs."""
        adc = np.asarray(adc)
        if np.iscomplexobj(adc):
            adc = np.stack([adc.real, adc.imag], axis=-1)
        if adc.ndim != 4 or adc.shape[-1] != 2:
            raise ValueError(f"adc must be (n_chirps, n_rx, n_samples) complex or (..., 2) int16, got {adc.shape}")
        iq = np.clip(np.round(adc), -32768, 32767).astype("<i2")
        hdr = ADC_HEADER.pack(frame_number & 0xFFFFFFFF, int(device_ticks), int(tick_rate_hz), *iq.shape[:3],
                              int(bool(saturated)))
        self._write(TOPIC_ADC, hdr + iq.tobytes(), _ns(host_time_s), _ns(device_ticks / tick_rate_hz))

    def write_pose(self, seq: int, arm_time_s: float, host_time_s: float, xyz_m, quat_wxyz=(1.0, 0.0, 0.0, 0.0)) -> None:
        self._write(TOPIC_POSE, POSE.pack(seq & 0xFFFFFFFF, arm_time_s, *map(float, xyz_m), *map(float, quat_wxyz)),
                    _ns(host_time_s), _ns(arm_time_s))

    def write_poses(self, poses: np.ndarray) -> None:
        """Vectorised form: a structured array of :data:`POSE_DTYPE`."""
        for p in poses:
            self.write_pose(int(p["seq"]), float(p["arm_time_s"]), float(p["host_time_s"]), p["xyz_m"], p["quat_wxyz"])

    def write_image(self, topic: str, image: np.ndarray, fmt: bytes, frame_number: int, host_time_s: float,
                    device_time_s: float) -> None:
        """One camera image (``fmt`` a key of :data:`IMAGE_FORMATS`; ``image`` (H, W[, C]))."""
        dtype, ch = IMAGE_FORMATS[fmt]
        a = np.ascontiguousarray(image, dtype=dtype)
        h, w = a.shape[:2]
        if a.size != h * w * ch:
            raise ValueError(f"{fmt!r} image must be ({h}, {w}, {ch}), got {a.shape}")
        self._write(topic, IMAGE_HEADER.pack(fmt, w, h, frame_number & 0xFFFFFFFF) + a.tobytes(), _ns(host_time_s),
                    _ns(device_time_s))

    def write_can(self, arbitration_id: int, data: bytes, host_time_s: float, bus_time_s: float,
                  extended: bool = False) -> None:
        self._write(TOPIC_ARM_CAN, CAN_HEADER.pack(arbitration_id, int(extended), len(data)) + bytes(data),
                    _ns(host_time_s), _ns(bus_time_s))

    def write_json(self, topic: str, obj: dict, log_time_s: float = 0.0) -> None:
        self._write(topic, json.dumps(obj, default=_json_default).encode(), _ns(log_time_s), _ns(log_time_s))

    def write_calibration(self, params: dict) -> None:
        self.write_json(TOPIC_CALIBRATION, params)

    def write_truth(self, truth: dict) -> None:
        self.write_json(TOPIC_TRUTH, truth)

    def flush(self) -> None:
        self._fh.flush()

    def close(self) -> None:
        if not self._closed:
            self._w.finish()
            self._fh.close()
            self._closed = True

    def __enter__(self) -> "SessionWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _json_default(o):
    if isinstance(o, np.ndarray):
        if np.iscomplexobj(o):
            return {"re": o.real.tolist(), "im": o.imag.tolist()}
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, complex):
        return {"re": o.real, "im": o.imag}
    raise TypeError(f"cannot store {type(o).__name__} in a session JSON message")


@dataclass(frozen=True)
class RadarMessage:
    host_time_s: float
    device_time_s: float
    data: bytes


@dataclass(frozen=True)
class AdcMessage:
    frame_number: int
    frame_start_ticks: int
    tick_rate_hz: int
    host_time_s: float
    saturated: bool
    adc: np.ndarray          # complex64 (n_chirps, n_rx, n_samples)


#: topics whose payloads stay on disk until asked for (camera frames: about 1 MB each, 30 a second),
#: so a session of any length opens in little memory; only their image headers are read
LAZY_TOPICS = frozenset({TOPIC_DEPTH, TOPIC_COLOR})


class Session:
    """A session read by topic: every stream in memory except the camera frames (:data:`LAZY_TOPICS`),
    of which only the headers are kept; their pixels are read from the file when asked for.

    The file is read chunk by chunk in file order (one chunk in memory at a time), through the summary's
    chunk index where there is one, else linearly (a crashed recording: every complete chunk).
    Raises :class:`SessionError` for a missing or unreadable file; ``require(topic)`` for a missing stream.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise SessionError(f"session {self.path} does not exist")
        self.truncated = False
        self.bad_chunks = 0                      # chunks skipped as corrupt (an indexed file)
        self._linear = False
        self._msgs: dict[str, list] = {}
        self._chunk_of: dict[str, list] = {}     # lazy topics: each message's chunk offset (indexed files)
        self._summary = None                     # the summary read on opening (indexed files), reused
        self.metadata: dict[str, str] = {}
        try:
            self._read(seeking=True)
        except Exception:
            self._msgs, self._chunk_of, self.metadata, self.bad_chunks, self._summary = {}, {}, {}, 0, None
            self.truncated = self._linear = True
            self._read(seeking=False)
        if TOPIC_CONFIG not in self._msgs:
            raise SessionError(f"session {self.path} has no {TOPIC_CONFIG} message: not a FuseGrasp session?"
                               + (f" ({self.bad_chunks} corrupt chunks were skipped)" if self.bad_chunks else ""))
        text = self._msgs[TOPIC_CONFIG][0][2].decode()
        self.config: Config = config_from_dict(tomllib.loads(text))

    def _keep(self, topic: str, msg, chunk_offset: int | None) -> None:
        data = msg.data
        if topic in LAZY_TOPICS:
            data = bytes(data[:IMAGE_HEADER.size])
            self._chunk_of.setdefault(topic, []).append(chunk_offset)
        self._msgs.setdefault(topic, []).append((msg.log_time, msg.publish_time, data))

    def _read(self, seeking: bool) -> None:
        with open(self.path, "rb") as fh:
            if fh.read(8)[:5] != b"\x89MCAP":
                raise SessionError(f"{self.path} is not an MCAP file (bad magic)")
            fh.seek(0)
            if seeking:
                reader = make_reader(fh)
                summary = reader.get_summary()
                if summary is None or not summary.chunk_indexes:
                    raise SessionError("no chunk index")      # read linearly instead
                for topic, off, msg in self._indexed(fh, summary):
                    self._keep(topic, msg, off)
                self._summary = summary
                for md in reader.iter_metadata():
                    self.metadata.update(md.metadata)
                return
            # linear scan of a file without a summary (a crashed recording): keep every complete record
            topics: dict[int, str] = {}
            try:
                for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                    if isinstance(rec, Channel):
                        topics[rec.id] = rec.topic
                    elif isinstance(rec, Message):
                        self._keep(topics.get(rec.channel_id, "?"), rec, None)
                    elif isinstance(rec, Metadata):
                        self.metadata.update(rec.metadata)
            except Exception:
                pass   # the truncated tail

    def _indexed(self, fh, summary, topic: str | None = None, offsets=None) -> Iterator[tuple[str, int, Message]]:
        """(topic, chunk offset, message) of the chunks at ``offsets`` (default all), in file order;
        one chunk decompressed at a time (mcap's own iterator reads every chunk before it yields
        when not ordering by log time). A chunk that fails its CRC or does not decompress is skipped
        (counted in ``bad_chunks`` on the first read), so it costs its own messages, not the rest."""
        ids = {cid for cid, ch in summary.channels.items() if topic is None or ch.topic == topic}
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            if offsets is not None and ci.chunk_start_offset not in offsets:
                continue
            fh.seek(ci.chunk_start_offset)
            raw = fh.read(ci.chunk_length)               # the whole record, as the index sizes it
            try:
                recs = breakup_chunk(Chunk.read(ReadDataStream(io.BytesIO(raw[1 + 8:]))), validate_crc=True)
            except Exception as exc:
                if offsets is None:
                    self.bad_chunks += 1
                    log.warning("%s: chunk at byte %d unreadable (%s): its messages are skipped",
                                self.path, ci.chunk_start_offset, exc)
                continue
            for rec in recs:
                if isinstance(rec, Message) and rec.channel_id in ids:
                    yield summary.channels[rec.channel_id].topic, ci.chunk_start_offset, rec

    def _payloads(self, topic: str, indices: set[int] | None = None) -> Iterator[tuple[int, bytes]]:
        """(position in the topic, full payload) of a lazy topic's messages (``indices``: only those),
        read again from the file in the order of the first read."""
        n = len(self._msgs.get(topic, ()))
        want = set(range(n)) if indices is None else set(indices)
        with open(self.path, "rb") as fh:
            if self._linear:
                for k, m in enumerate(self._scan_messages(fh, topic)):
                    if k >= n or not want:
                        break
                    if k in want:
                        want.discard(k)
                        yield k, m.data
            elif want:
                where = self._chunk_of[topic]
                first: dict[int, int] = {}
                for i, off in enumerate(where):
                    first.setdefault(off, i)
                chunk, k = None, 0
                for _t, off, m in self._indexed(fh, self._summary, topic, {where[i] for i in want}):
                    if off != chunk:
                        chunk, k = off, first.get(off, n)
                    if k in want:
                        want.discard(k)
                        yield k, m.data
                        if not want:
                            break
                    k += 1
        if want:
            raise SessionError(f"session {self.path} changed on disk: {topic} no longer holds the {n} "
                               "frames it had when opened")

    @staticmethod
    def _scan_messages(fh, topic: str) -> Iterator[Message]:
        ids: set[int] = set()
        try:
            for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                if isinstance(rec, Channel) and rec.topic == topic:
                    ids.add(rec.id)
                elif isinstance(rec, Message) and rec.channel_id in ids:
                    yield rec
        except Exception:
            return   # the truncated tail, as in the first read

    # ---------------------------------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, int]:
        return {t: len(v) for t, v in self._msgs.items()}

    def require(self, topic: str, why: str = "") -> list:
        """The (log time ns, publish time ns, payload) messages of ``topic``; for the camera topics the
        payload is the image header only (pixels: :meth:`images`)."""
        msgs = self._msgs.get(topic)
        if not msgs:
            have = ", ".join(sorted(self._msgs)) or "nothing"
            raise SessionError(f"session {self.path} has no {topic} stream{(' (needed ' + why + ')') if why else ''}; "
                               f"it holds {have}")
        return msgs

    def _check_size(self, topic: str, index: int, payload: bytes, size: int, what: str, *, at_least: bool = False):
        """SessionError unless a ``topic`` message is ``size`` bytes long (``at_least``: no shorter)."""
        if len(payload) < size or (len(payload) != size and not at_least):
            raise SessionError(f"session {self.path}: {topic} message {index} is {len(payload)} bytes, "
                               f"{'shorter than' if len(payload) < size else 'not'} the {size} of {what}")

    def radar_messages(self) -> list[RadarMessage]:
        return [RadarMessage(lt / 1e9, pt / 1e9, d) for lt, pt, d in self.require(TOPIC_FRAMES, "for radar frames")]

    def adc_frames(self) -> Iterator[AdcMessage]:
        for k, (lt, _pt, d) in enumerate(self.require(TOPIC_ADC, "for raw ADC frames")):
            self._check_size(TOPIC_ADC, k, d, ADC_HEADER.size, "an ADC frame header", at_least=True)
            fn, ticks, rate, nc, nr, ns, sat = ADC_HEADER.unpack_from(d, 0)
            self._check_size(TOPIC_ADC, k, d, ADC_HEADER.size + nc * nr * ns * 4,
                             f"its header's {nc} x {nr} x {ns} complex int16 samples")
            iq = np.frombuffer(d, "<i2", offset=ADC_HEADER.size).reshape(nc, nr, ns, 2).astype(np.float32)
            yield AdcMessage(fn, ticks, rate, lt / 1e9, bool(sat), (iq[..., 0] + 1j * iq[..., 1]).astype(np.complex64))

    def poses(self) -> np.ndarray:
        msgs = self.require(TOPIC_POSE, "for arm poses")
        out = np.empty(len(msgs), POSE_DTYPE)
        for i, (lt, _pt, d) in enumerate(msgs):
            self._check_size(TOPIC_POSE, i, d, POSE.size, "a pose")
            seq, at, x, y, z, qw, qx, qy, qz = POSE.unpack(d)
            out[i] = (seq, at, lt / 1e9, (x, y, z), (qw, qx, qy, qz))
        return out

    def image_headers(self, topic: str = TOPIC_DEPTH) -> list[tuple[int, float, float, bytes, tuple[int, int]]]:
        """(frame number, host time s, device time s, format, (width, height)) of every frame of a
        camera topic, without reading any pixels."""
        if topic not in LAZY_TOPICS:
            raise SessionError(f"{topic} is not a camera topic ({', '.join(sorted(LAZY_TOPICS))})")
        out = []
        for k, (lt, pt, d) in enumerate(self.require(topic, "for camera frames")):
            self._check_size(topic, k, d, IMAGE_HEADER.size, "an image header", at_least=True)
            fmt, w, h, fn = IMAGE_HEADER.unpack_from(d, 0)
            out.append((fn, lt / 1e9, pt / 1e9, fmt, (w, h)))
        return out

    def images(self, topic: str = TOPIC_DEPTH, indices=None) -> Iterator[tuple[int, float, float, bytes, np.ndarray]]:
        """(frame number, host time s, device time s, format, image (H, W[, C])) of a camera topic, read
        from the file one chunk at a time, in recording order; ``indices``: only those frames (positions
        in the topic, negative from the end)."""
        heads = self.image_headers(topic)
        want = None
        if indices is not None:
            try:
                want = {range(len(heads))[i] for i in indices}
            except IndexError:
                raise SessionError(f"session {self.path}: {topic} has {len(heads)} frames; no frame "
                                   f"{[i for i in indices if not -len(heads) <= i < len(heads)][0]}") from None
        for k, d in self._payloads(topic, want):
            fn, lt, pt, fmt, (w, h) = heads[k]
            if fmt not in IMAGE_FORMATS:
                raise SessionError(f"session {self.path}: {topic} frame {fn} has unknown format {fmt!r}")
            dtype, ch = IMAGE_FORMATS[fmt]
            a = np.frombuffer(d, dtype, offset=IMAGE_HEADER.size)
            if a.size != w * h * ch:
                raise SessionError(f"session {self.path}: {topic} frame {fn} holds {a.size} values, "
                                   f"not {w} × {h} × {ch}")
            yield fn, lt, pt, fmt, a.reshape((h, w, ch) if ch > 1 else (h, w))

    def image(self, topic: str, index: int) -> tuple[int, float, float, bytes, np.ndarray]:
        """One frame of a camera topic (:meth:`images` of ``[index]``)."""
        return next(self.images(topic, [index]))

    def json(self, topic: str) -> dict | None:
        msgs = self._msgs.get(topic)
        return json.loads(msgs[-1][2]) if msgs else None

    @property
    def calibration(self) -> dict | None:
        return self.json(TOPIC_CALIBRATION)

    @property
    def truth(self) -> dict | None:
        return self.json(TOPIC_TRUTH)

    @property
    def ti_cfg(self) -> str | None:
        msgs = self._msgs.get(TOPIC_TI_CFG)
        return msgs[-1][2].decode() if msgs else None


def open_session(path: str | Path) -> Session:
    return Session(path)
