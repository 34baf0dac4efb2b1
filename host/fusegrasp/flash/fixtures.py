"""Synthetic inputs for the meta image builder and the flasher, for tests and CI.

- ``minimal_elf32``: a little-endian ELF32 ARM executable built by hand (header, program headers,
  segment bytes): enough for ``elf_to_rprc``, no toolchain needed.
- ``synthetic_bss``: an RPRC stand-in for TI's ``xwr68xx_radarss_rprc.bin`` (random bytes at the
  radar subsystem's address range). It lets CI exercise the builder and the flasher; it does not
  boot anything.

``python -m fusegrasp.flash.fixtures --bss OUT.bin`` writes the stand-in.
"""
from __future__ import annotations

import argparse
import random
import struct

from fusegrasp.flash.metaimage import build_rprc, build_xwr68xx_image

__all__ = ["minimal_elf32", "synthetic_bss", "synthetic_mss_elf", "synthetic_image"]

PT_LOAD = 1
PT_ARM_EXIDX = 0x70000001


def minimal_elf32(segments, entry: int = 0, *, machine: int = 40, big_endian: bool = False,
                  elf_class: int = 1, e_type: int = 2) -> bytes:
    """ELF32 with one program header per ``(p_type, paddr, data, memsz)`` (``memsz`` None = len(data)).

    ``vaddr`` is set to ``paddr | 0x1000_0000`` for the second and later segments, so a reader that
    used the virtual address instead of the load address would be caught.
    """
    e = ">" if big_endian else "<"
    segments = list(segments)
    phoff, phentsize = 52, 32
    data_off = phoff + phentsize * len(segments)
    ph, blobs, off = [], [], data_off
    for i, (p_type, paddr, data, memsz) in enumerate(segments):
        vaddr = paddr if i == 0 else paddr | 0x10000000
        ph.append(struct.pack(e + "8I", p_type, off, vaddr, paddr, len(data),
                              len(data) if memsz is None else memsz, 5, 4))
        blobs.append(bytes(data))
        off += len(data)
    ident = b"\x7fELF" + bytes([elf_class, 2 if big_endian else 1, 1]) + bytes(9)
    hdr = ident + struct.pack(e + "HHIIIIIHHHHHH", e_type, machine, 1, entry, phoff, 0, 0x05000400, 52,
                              phentsize, len(segments), 40, 0, 0)
    return hdr + b"".join(ph) + b"".join(blobs)


def synthetic_mss_elf(code_size: int = 3000, data_size: int = 130, seed: int = 1) -> bytes:
    """An MSS-like ELF: code at 0 (the R4F's TCM-A), data in TCM-B, a .bss tail, an EXIDX segment."""
    rng = random.Random(seed)
    code = bytes(rng.getrandbits(8) for _ in range(code_size))
    data = bytes(rng.getrandbits(8) for _ in range(data_size))
    return minimal_elf32([(PT_LOAD, 0x00000000, code, None),
                          (PT_ARM_EXIDX, 0x00000F00, b"\x01\x00\x00\x00\xb0\xb0\xb0\x80", None),
                          (PT_LOAD, 0x08000000, data, data_size + 512)], entry=0x00000100)


def synthetic_bss(size: int = 6000, seed: int = 2) -> bytes:
    """RPRC stand-in for TI's radar subsystem image (two sections of random bytes)."""
    rng = random.Random(seed)
    a = bytes(rng.getrandbits(8) for _ in range(size // 2))
    b = bytes(rng.getrandbits(8) for _ in range(size - size // 2 - 3))
    return build_rprc(0x00000000, [(0x00000000, a), (0x00200000, b)])


def synthetic_image(mss_size: int = 3000, bss_size: int = 6000, dss_size: int | None = None, seed: int = 1) -> bytes:
    """A complete meta image from the synthetic MSS ELF and BSS stand-in (and optional DSS)."""
    dss = synthetic_bss(dss_size, seed + 10) if dss_size else None
    return build_xwr68xx_image(synthetic_mss_elf(mss_size, seed=seed), synthetic_bss(bss_size, seed + 1), dss)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fusegrasp.flash.fixtures")
    ap.add_argument("--bss", help="write a synthetic BSS stand-in RPRC here (CI only: boots nothing)")
    ap.add_argument("--mss-elf", help="write a synthetic MSS ELF here")
    ap.add_argument("--size", type=int, default=6000)
    args = ap.parse_args(argv)
    if args.bss:
        open(args.bss, "wb").write(synthetic_bss(args.size))
    if args.mss_elf:
        open(args.mss_elf, "wb").write(synthetic_mss_elf(args.size))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
