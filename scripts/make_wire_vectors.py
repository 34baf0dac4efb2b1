"""Write the shared wire-format test vectors (read by the C tests and the Python tests).

firmware/tests/vectors/frame_<name>.txt  inputs, one "key value..." per line; profiles as float32 re im
firmware/tests/vectors/frame_<name>.bin  the exact frame bytes
Deterministic: re-running rewrites identical files.
"""
from pathlib import Path

import numpy as np

from fusegrasp.wire import encode_frame

OUT = Path(__file__).resolve().parent.parent / "firmware" / "tests" / "vectors"


def write(name, frame_number, ticks, rate, offsets, first_bin, profiles, sat=0):
    profiles = profiles.astype(np.complex64)   # the firmware holds float32
    data = encode_frame(frame_number, ticks, rate, offsets, first_bin, profiles, saturation_mask=sat)
    lines = [f"frame_number {frame_number}", f"frame_start_ticks {ticks}", f"tick_rate_hz {rate}",
             f"chirp_offsets {len(offsets)} " + " ".join(map(str, offsets)), f"first_bin {first_bin}",
             f"saturation_mask {sat}", f"shape {profiles.shape[0]} {profiles.shape[1]}"]
    lines += [f"{v.real:.9g} {v.imag:.9g}" for v in profiles.ravel()]
    (OUT / f"frame_{name}.txt").write_text("\n".join(lines) + "\n")
    (OUT / f"frame_{name}.bin").write_bytes(data)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20261213)
    p = (rng.standard_normal((8, 16)) + 1j * rng.standard_normal((8, 16))) * 3000.0
    write("basic", 42, 123_456_789_012, 200_000_000, [0, 13_800], 4, p)
    big = (rng.standard_normal((8, 19)) + 1j * rng.standard_normal((8, 19))) * 2.5e7   # the largest gate at 921600 baud
    write("max_gate", 0xFFFFFFFF, 2 ** 33 + 17, 62_500_000, [0, 4312], 3, big, sat=0x81)
    small = (rng.standard_normal((8, 12)) + 1j * rng.standard_normal((8, 12))) * 0.01
    write("small", 1, 5, 1_000_000_000, [0, 69_000], 6, small)
    write("zeros", 2, 0, 200_000_000, [0, 13_800], 4, np.zeros((8, 16), complex))


if __name__ == "__main__":
    main()
