"""Pose and command messages of the arm's CAN protocol (fusegrasp_arm.dbc, read by cantools).

Classic CAN, 1 Mbit/s, 11-bit identifiers. One pose sample = three 8-byte frames (ARM_POSE_1..3)
sharing an 8-bit SEQ: x, y, z as int24 micrometres (1 µm resolution, ±8.39 m), the orientation as a
unit quaternion's x, y, z as int18 × 2⁻¹⁷ (7.6e-6; w ≥ 0 implied), the arm controller's sample time
as uint32 microseconds. A move command is three frames (ARM_CMD_TARGET, ARM_CMD_ORIENT with the same
quaternion encoding, ARM_CMD_EXEC); the gripper has one command frame (GRIP_CMD) and one state frame
(GRIP_STATUS). docs/can-arm.md gives the layout, the resolution and the bus load.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ["DBC_PATH", "PoseSample", "load_dbc", "encode_pose", "quat_signals", "PoseAssembler", "bus_load",
           "frame_bits"]

DBC_PATH = Path(__file__).with_name("fusegrasp_arm.dbc")
POSE_IDS = (0x110, 0x111, 0x112)
CMD_TARGET, CMD_EXEC, CMD_ORIENT, STATUS = 0x080, 0x081, 0x082, 0x120
GRIP_CMD, GRIP_STATUS = 0x090, 0x130
MODE_MOVE, MODE_HOLD, MODE_STOP = 0, 1, 2      # ARM_CMD_TARGET.MODE
GRIP_MOVE, GRIP_GRASP, GRIP_RELEASE, GRIP_STOP = 0, 1, 2, 3     # GRIP_CMD.MODE
ARM_TIME_WRAP_S = 2 ** 32 * 1e-6
STATES = {0: "idle", 1: "moving", 2: "rejected", 3: "fault"}
ERRORS = {0: "none", 1: "outside_workspace", 2: "speed_limit", 3: "accel_limit", 4: "bad_sequence",
          5: "orientation_limit"}
GRIP_STATES = {0: "idle", 1: "moving", 2: "holding", 3: "rejected", 4: "fault"}
GRIP_ERRORS = {0: "none", 1: "width_limit", 2: "force_limit", 3: "speed_limit", 4: "bad_mode"}


@lru_cache(maxsize=1)
def load_dbc():
    import cantools

    return cantools.database.load_file(str(DBC_PATH))


@dataclass(frozen=True)
class PoseSample:
    seq: int                    # unwrapped sample counter
    arm_time_s: float           # the arm's own clock (unwrapped)
    host_time_s: float          # host receive time of the sample's last frame (time.monotonic)
    xyz_m: tuple
    quat_wxyz: tuple


def _canonical_quat(q) -> tuple[float, float, float, float]:
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    s = 1.0 / n if w >= 0 else -1.0 / n
    return w * s, x * s, y * s, z * s


def quat_signals(quat_wxyz) -> dict:
    """QX, QY, QZ of a unit quaternion as the DBC carries them: w ≥ 0 (q and −q are the same rotation),
    components clipped to the int18 field's largest value 1 − 2⁻¹⁷ (+1 itself only occurs at w = 0,
    and the clip moves it by one step)."""
    w, qx, qy, qz = _canonical_quat(quat_wxyz)
    sig = load_dbc().get_message_by_frame_id(POSE_IDS[2]).get_signal_by_name("QX")
    return {k: min(max(v, sig.minimum), sig.maximum) for k, v in zip(("QX", "QY", "QZ"), (qx, qy, qz))}


def encode_pose(seq: int, arm_time_s: float, xyz, quat_wxyz=(1.0, 0.0, 0.0, 0.0), *, moving: bool = False):
    """The three (arbitration id, data) frames of one sample."""
    db = load_dbc()
    s = seq & 0xFF
    t = (arm_time_s % ARM_TIME_WRAP_S)
    return [
        (POSE_IDS[0], db.get_message_by_frame_id(POSE_IDS[0]).encode(
            {"SEQ": s, "X": xyz[0], "Y": xyz[1], "FLAGS": 1 | (2 if moving else 0)})),
        (POSE_IDS[1], db.get_message_by_frame_id(POSE_IDS[1]).encode({"SEQ": s, "Z": xyz[2], "ARM_TIME": t})),
        (POSE_IDS[2], db.get_message_by_frame_id(POSE_IDS[2]).encode({"SEQ": s} | quat_signals(quat_wxyz))),
    ]


class PoseAssembler:
    """Joins the three frames of each sample; unwraps SEQ and ARM_TIME; counts lost samples."""

    def __init__(self, rate_hz: float = 1000.0):
        self.rate_hz = rate_hz
        self._parts: dict[int, dict] = {}
        self._last_seq: int | None = None
        self._last_t: float | None = None
        self._wraps_t = 0
        self._seq_ext = 0
        self.samples = 0
        self.missing = 0            # samples lost (gaps in SEQ / arm time)
        self.incomplete = 0         # samples with a part missing (dropped)
        self.gaps: list[tuple[int, int]] = []

    def feed(self, arb_id: int, data: bytes, host_time_s: float) -> PoseSample | None:
        if arb_id not in POSE_IDS:
            return None
        sig = load_dbc().decode_message(arb_id, bytes(data), decode_choices=False)
        seq = int(sig["SEQ"])
        part = self._parts.setdefault(seq, {})
        if arb_id in part:          # the same part again before completion: an older sample lost a part
            self.incomplete += 1
            part.clear()
        part[arb_id] = sig
        if len(part) < 3:
            return None
        del self._parts[seq]
        for k in [k for k in self._parts if (seq - k) % 256 < 128 and k != seq]:
            del self._parts[k]      # parts of older samples that never completed
            self.incomplete += 1
        p1, p2, p3 = part[POSE_IDS[0]], part[POSE_IDS[1]], part[POSE_IDS[2]]
        t = float(p2["ARM_TIME"])
        if self._last_t is not None and t + self._wraps_t * ARM_TIME_WRAP_S < self._last_t - ARM_TIME_WRAP_S / 2:
            self._wraps_t += 1
        t += self._wraps_t * ARM_TIME_WRAP_S
        if self._last_seq is not None:
            gap = (seq - self._last_seq) % 256
            by_time = int(round((t - self._last_t) * self.rate_hz)) if self._last_t is not None else gap
            if by_time > 255 and (by_time - gap) % 256 in (0, 1, 255):
                gap = by_time       # whole SEQ cycles lost: the arm's clock says how many
            # (otherwise the arm paused its stream: SEQ, which counts samples sent, tells the loss)
            if gap == 0:
                return None         # a duplicate
            if gap > 1:
                self.missing += gap - 1
                self.gaps = (self.gaps + [(self._seq_ext, gap - 1)])[-50:]
            self._seq_ext += gap
        self._last_seq, self._last_t = seq, t
        qx, qy, qz = float(p3["QX"]), float(p3["QY"]), float(p3["QZ"])
        w = math.sqrt(max(0.0, 1.0 - qx * qx - qy * qy - qz * qz))
        self.samples += 1
        return PoseSample(self._seq_ext, t, host_time_s, (float(p1["X"]), float(p1["Y"]), float(p2["Z"])),
                          (w, qx, qy, qz))


def frame_bits(data_bytes: int = 8, *, worst_case_stuffing: bool = True) -> int:
    """Bits on the wire of a classic CAN 2.0A data frame (11-bit id) incl. 3 bits of interframe space.

    SOF 1 + id 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + data 8n + CRC 15 = 34 + 8n stuffable bits; + CRC delimiter
    1 + ACK 2 + EOF 7 + IFS 3. Worst-case stuffing adds floor((34 + 8n − 1) / 4) bits."""
    stuffable = 34 + 8 * data_bytes
    bits = stuffable + 13
    if worst_case_stuffing:
        bits += (stuffable - 1) // 4
    return bits


def _frames_per_s(pose_rate_hz, status_rate_hz, arm_command_rate_hz, gripper_command_rate_hz) -> dict:
    return {"ARM_POSE_1..3": 3 * pose_rate_hz, "ARM_STATUS": status_rate_hz, "GRIP_STATUS": status_rate_hz,
            "ARM_CMD_TARGET+ORIENT+EXEC": 3 * arm_command_rate_hz, "GRIP_CMD": gripper_command_rate_hz}


def bus_load(bitrate: int = 1_000_000, pose_rate_hz: float = 1000.0, status_rate_hz: float = 100.0,
             arm_command_rate_hz: float = 100.0, gripper_command_rate_hz: float = 100.0) -> dict:
    """Bus load of the pose stream (3 frames per sample), the arm's and the gripper's status, and move and
    gripper commands at the given rates (every message is an 8-byte classic frame), best and worst case.
    The command rates default to 100 Hz each: far above a grasp's handful of commands, a bound for
    servoing the arm and gripper at the status rate."""
    per = _frames_per_s(pose_rate_hz, status_rate_hz, arm_command_rate_hz, gripper_command_rate_hz)
    frames = sum(per.values())
    best = frames * frame_bits(8, worst_case_stuffing=False) / bitrate
    worst = frames * frame_bits(8) / bitrate
    return {"bitrate": bitrate, "frames_per_s": frames, "by_message": per, "load_min": best, "load_max": worst}


def print_bus_load() -> None:
    """Print :func:`bus_load` at the default rates against classic CAN at 1 Mbit/s and 500 kbit/s."""
    for rate in (1_000_000, 500_000):
        b = bus_load(rate)
        parts = ", ".join(f"{k} {v:g}/s" for k, v in b["by_message"].items())
        print(f"{rate / 1e6:g} Mbit/s classic CAN: {b['frames_per_s']:g} frames/s ({parts}): "
              f"{100 * b['load_min']:.1f} % (no stuffing) to {100 * b['load_max']:.1f} % (worst-case stuffing)")


def quantisation() -> dict:
    """Pose resolution implied by the DBC scaling."""
    db = load_dbc()
    m1, m3 = db.get_message_by_frame_id(POSE_IDS[0]), db.get_message_by_frame_id(POSE_IDS[2])
    pos = m1.get_signal_by_name("X").scale
    q = m3.get_signal_by_name("QX").scale
    return {"position_m": pos, "quaternion_component": q, "angle_rad": 2 * q,
            "lever_0p4m_m": 2 * q * 0.4, "arm_time_s": 1e-6}
