"""xWR6843 multicore meta image: builder, reader/validator, CRC64, and ELF -> RPRC conversion.

Layout from docs/references.md (TI SBL ``metaheader_parser.{c,h}``, ``image_parser.h``, the SDK's
``generateMetaImage.sh``); all fields little-endian::

    header (24 B)   "MSTR" | numFiles (<= 5) | devId (0x37 xWR68xx) | header CRC64 hi | lo | imageSize
    per file (32 B) fileType (= 1) | coreId | fileOffset | file CRC64 hi | lo | fileSize | 0 | 0
    trailer (8 B)   shMemAlloc | "MEND"
    zero padding    header to a multiple of 64; each core image padded to 64
    core images     RPRC, at their fileOffset
    CRC-32          zlib CRC-32 of everything before it, appended little-endian

``imageSize`` counts the header, the images and their padding (everything but the CRC-32). The
header CRC covers the 24 + 32 n + 8 header bytes with the CRC words zeroed; a file's CRC covers
``[fileOffset, fileOffset + fileSize)``. CRC64: polynomial 0x1B, init 0, MSB first, not reflected,
no final XOR (TI's test vector ``b"pankaj kapoor!!!"`` -> 0x77c41a42f112ad04).

RPRC (each core's image)::

    "RPRC" | entry (8 B) | section count | version (1) | reserved          24 B
    per section: load address (8 B) | size | reserved (4 B) | reserved (8 B), then the data padded to 8

docs/references.md does not say whether a section's size counts its padding; the builder pads each section's
data to 8 bytes and writes the padded size, so both readings give the same layout [U]. The reader
walks sections by the size rounded up to 8.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

__all__ = [
    "MetaImageError", "crc64", "DEV_ID_XWR68XX", "CORE_MSS", "CORE_BSS", "CORE_DSS", "CORE_NAMES",
    "MAX_IMAGE_SIZE", "MAX_FILES", "RprcImage", "RprcSection", "build_rprc", "parse_rprc", "elf_to_rprc",
    "to_rprc", "CoreFile", "build_metaimage", "build_xwr68xx_image", "MetaFile", "MetaImage",
    "read_metaimage", "BSS_SOURCE_HINT", "DEFAULT_SHMEM_ALLOC",
]

DEV_ID_XWR68XX = 0x37
CORE_MSS = 0x35510000
CORE_BSS = 0xB5510000
CORE_DSS = 0xD5510000
CORE_NAMES = {CORE_MSS >> 16: "MSS", CORE_BSS >> 16: "BSS", CORE_DSS >> 16: "DSS"}
MAX_FILES = 5
#: UniFlash refuses meta images of 1 MiB or more
MAX_IMAGE_SIZE = 1 << 20
#: shMemAlloc of TI's IWR6843 demo image (docs/references.md); its meaning for other layouts is [U]
DEFAULT_SHMEM_ALLOC = 6
FILE_TYPE_ENTRY = 1
RPRC_VERSION = 1
HEADER_FIXED = 24
ENTRY_SIZE = 32
TRAILER = 8

BSS_SOURCE_HINT = ("the radar subsystem (BSS) firmware is TI's and not part of this project: pass the "
                   "prebuilt xwr68xx_radarss_rprc.bin that ships with TI's mmWave SDK (3.x: "
                   "packages/ti/platform/xwr68xx/xwr68xx_radarss_rprc.bin [U: path varies by SDK version])")


class MetaImageError(ValueError):
    """A meta image, RPRC image or ELF that is malformed, corrupt, truncated or for another device."""


# --------------------------------------------------------------------------------------------- CRC64

_POLY64 = 0x1B
_MASK64 = (1 << 64) - 1


def _crc64_table() -> list[int]:
    table = []
    for b in range(256):
        crc = b << 56
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY64) & _MASK64 if crc & (1 << 63) else (crc << 1) & _MASK64
        table.append(crc)
    return table


_T64 = _crc64_table()


def crc64(data: bytes, crc: int = 0) -> int:
    """CRC64 of TI's meta image: poly 0x1B, init 0, MSB first, no reflection, no final XOR."""
    t = _T64
    for b in data:
        crc = ((crc << 8) & _MASK64) ^ t[(crc >> 56) ^ b]
    return crc


def _pad(n: int, to: int) -> int:
    return (n + to - 1) // to * to


# ---------------------------------------------------------------------------------------------- RPRC

@dataclass(frozen=True)
class RprcSection:
    load_addr: int
    data: bytes


@dataclass(frozen=True)
class RprcImage:
    entry: int
    sections: tuple[RprcSection, ...]
    version: int = 1

    @property
    def load_bytes(self) -> int:
        return sum(len(s.data) for s in self.sections)


def build_rprc(entry: int, sections) -> bytes:
    """RPRC image from an entry point and ``[(load_addr, data), ...]``; each section padded to 8."""
    sections = list(sections)
    out = bytearray(b"RPRC" + struct.pack("<QIII", entry, len(sections), RPRC_VERSION, 0))
    for addr, data in sections:
        padded = bytes(data) + bytes(_pad(len(data), 8) - len(data))
        out += struct.pack("<QIIQ", addr, len(padded), 0, 0) + padded
    return bytes(out)


def parse_rprc(data: bytes, *, name: str = "RPRC image") -> RprcImage:
    """Parse and bounds-check an RPRC image; ``MetaImageError`` if malformed."""
    if len(data) < 24 or data[:4] != b"RPRC":
        raise MetaImageError(f"{name} is not an RPRC image (no 'RPRC' magic)")
    entry, count, version, _ = struct.unpack_from("<QIII", data, 4)
    if version != RPRC_VERSION:
        raise MetaImageError(f"{name}: unknown RPRC version {version} (the loader reads version {RPRC_VERSION})")
    if count > 64:
        raise MetaImageError(f"{name}: implausible section count {count}")
    pos, sections = 24, []
    for i in range(count):
        if pos + 24 > len(data):
            raise MetaImageError(f"{name}: section {i} header runs past the end ({len(data)} bytes)")
        addr, size, _, _ = struct.unpack_from("<QIIQ", data, pos)
        pos += 24
        if pos + size > len(data):
            raise MetaImageError(f"{name}: section {i} ({size} bytes at {addr:#x}) runs past the end")
        sections.append(RprcSection(addr, bytes(data[pos:pos + size])))
        pos += _pad(size, 8)
    if pos > _pad(len(data), 8):
        raise MetaImageError(f"{name}: sections run past the end")
    return RprcImage(entry, tuple(sections), version)


# ----------------------------------------------------------------------------------------------- ELF

_PT_LOAD = 1
_EM_ARM = 40


def elf_to_rprc(elf: bytes, *, name: str = "ELF") -> bytes:
    """Convert a little-endian ELF32 ARM executable to RPRC: one section per PT_LOAD segment with
    file bytes, at its physical (load) address; the entry point from ``e_entry``.

    Only the bytes stored in the file go in (``p_filesz``); the zero-filled tail of a segment
    (``.bss``, ``p_memsz > p_filesz``) is left to the firmware's start-up code, as on any
    ROM-loaded image.
    """
    if len(elf) < 52 or elf[:4] != b"\x7fELF":
        raise MetaImageError(f"{name} is not an ELF file")
    if elf[4] != 1:
        raise MetaImageError(f"{name} is not a 32-bit ELF (EI_CLASS {elf[4]})")
    if elf[5] != 1:
        raise MetaImageError(f"{name} is big-endian; the xWR6843 MSS (Cortex-R4F) image must be little-endian")
    (e_type, e_machine, _, e_entry, e_phoff, _, _, _, e_phentsize, e_phnum) = struct.unpack_from("<HHIIIIIHHH", elf, 16)
    if e_machine != _EM_ARM:
        raise MetaImageError(f"{name} is not an ARM ELF (e_machine {e_machine})")
    if e_type != 2:
        raise MetaImageError(f"{name} is not an executable (e_type {e_type}); link it first")
    if e_phnum == 0 or e_phentsize < 32 or e_phoff + e_phnum * e_phentsize > len(elf):
        raise MetaImageError(f"{name} has no readable program headers")
    sections = []
    for i in range(e_phnum):
        p_type, p_offset, _p_vaddr, p_paddr, p_filesz, _p_memsz, _, _ = struct.unpack_from(
            "<IIIIIIII", elf, e_phoff + i * e_phentsize)
        if p_type != _PT_LOAD or p_filesz == 0:
            continue
        if p_offset + p_filesz > len(elf):
            raise MetaImageError(f"{name}: segment {i} runs past the end of the file (truncated?)")
        sections.append((p_paddr, elf[p_offset:p_offset + p_filesz]))
    if not sections:
        raise MetaImageError(f"{name} has no loadable segments")
    sections.sort(key=lambda s: s[0])
    return build_rprc(e_entry, sections)


def to_rprc(data: bytes, *, name: str = "image") -> bytes:
    """An RPRC image from either an ELF (converted) or an RPRC file (checked and returned as is)."""
    if data[:4] == b"\x7fELF":
        return elf_to_rprc(data, name=name)
    parse_rprc(data, name=name)
    return bytes(data)


# ---------------------------------------------------------------------------------------- meta image

@dataclass(frozen=True)
class CoreFile:
    core_id: int
    data: bytes          # RPRC image


def build_metaimage(files, *, dev_id: int = DEV_ID_XWR68XX, shmem_alloc: int = DEFAULT_SHMEM_ALLOC) -> bytes:
    """Assemble a meta image from ``CoreFile``s (in header order), with CRCs and the trailing CRC-32."""
    files = list(files)
    if not 1 <= len(files) <= MAX_FILES:
        raise MetaImageError(f"a meta image holds 1..{MAX_FILES} files, not {len(files)}")
    for what, word in [("devId", dev_id), ("shMemAlloc", shmem_alloc)] + [(f"file {i} core ID", f.core_id)
                                                                           for i, f in enumerate(files)]:
        if isinstance(word, bool) or not isinstance(word, int) or not 0 <= word <= 0xFFFFFFFF:
            shown = f"{word:#x}" if isinstance(word, int) else repr(word)
            raise MetaImageError(f"{what} {shown} is not a 32-bit header word (0..0xFFFFFFFF)")
    hdr_len = HEADER_FIXED + ENTRY_SIZE * len(files) + TRAILER
    offset = _pad(hdr_len, 64)
    entries, body = [], bytearray()
    for f in files:
        crc = crc64(f.data)
        entries.append(struct.pack("<8I", FILE_TYPE_ENTRY, f.core_id, offset, crc >> 32, crc & 0xFFFFFFFF,
                                   len(f.data), 0, 0))
        padded = _pad(len(f.data), 64)
        body += f.data + bytes(padded - len(f.data))
        offset += padded
    image_size = offset

    def header(crc: int) -> bytes:
        return (b"MSTR" + struct.pack("<5I", len(files), dev_id, crc >> 32, crc & 0xFFFFFFFF, image_size)
                + b"".join(entries) + struct.pack("<I", shmem_alloc) + b"MEND")

    hdr = header(crc64(header(0)))
    image = hdr + bytes(_pad(hdr_len, 64) - hdr_len) + bytes(body)
    assert len(image) == image_size
    image += struct.pack("<I", zlib.crc32(image) & 0xFFFFFFFF)
    if len(image) >= MAX_IMAGE_SIZE:
        raise MetaImageError(f"meta image of {len(image)} bytes is too large (UniFlash's limit: < 1 MiB)")
    return image


def build_xwr68xx_image(mss: bytes, bss: bytes | None, dss: bytes | None = None, *,
                        shmem_alloc: int = DEFAULT_SHMEM_ALLOC,
                        names: tuple[str, str, str] = ("MSS image", "BSS image", "DSS image")) -> bytes:
    """The xWR68xx meta image: MSS (ELF or RPRC), BSS (TI's RPRC, required), optional DSS; ``names``
    (MSS, BSS, DSS) start the error messages about each (the CLI adds the file paths).

    The BSS must be TI's prebuilt RPRC: this project builds no radar-subsystem firmware, so an ELF given
    as the BSS is some other core's program (often the MSS ELF passed twice) and is refused."""
    mss_name, bss_name, dss_name = names
    if not bss:
        raise MetaImageError(BSS_SOURCE_HINT)
    if bss[:4] == b"\x7fELF":
        raise MetaImageError(f"{bss_name} is an ELF, not TI's RPRC image; " + BSS_SOURCE_HINT)
    files = [CoreFile(CORE_MSS, to_rprc(mss, name=mss_name)), CoreFile(CORE_BSS, to_rprc(bss, name=bss_name))]
    if dss:
        files.append(CoreFile(CORE_DSS, to_rprc(dss, name=dss_name)))
    return build_metaimage(files, shmem_alloc=shmem_alloc)


@dataclass(frozen=True)
class MetaFile:
    file_type: int
    core_id: int
    offset: int
    size: int
    crc64: int
    rprc: RprcImage | None

    @property
    def core(self) -> str:
        return CORE_NAMES.get(self.core_id >> 16, f"core {self.core_id:#010x}")


@dataclass(frozen=True)
class MetaImage:
    dev_id: int
    header_crc64: int
    image_size: int
    shmem_alloc: int
    crc32: int
    files: tuple[MetaFile, ...] = field(default=())
    total_size: int = 0

    def describe(self) -> str:
        lines = [f"meta image: {self.total_size} bytes (imageSize {self.image_size:#x} + CRC-32 {self.crc32:#010x}), "
                 f"devId {self.dev_id:#x}, {len(self.files)} files, shMemAlloc {self.shmem_alloc:#x}, "
                 f"header CRC64 {self.header_crc64:#018x}"]
        for f in self.files:
            r = f.rprc
            sec = (f", entry {r.entry:#x}, {len(r.sections)} sections: "
                   + ", ".join(f"{len(s.data)} B at {s.load_addr:#x}" for s in r.sections)) if r else ""
            lines.append(f"  {f.core}: {f.size} bytes at {f.offset:#x}, CRC64 {f.crc64:#018x}{sec}")
        return "\n".join(lines)


def read_metaimage(data: bytes, *, expected_dev_id: int | None = DEV_ID_XWR68XX, check_rprc: bool = True,
                   max_size: int = MAX_IMAGE_SIZE) -> MetaImage:
    """Parse and check a meta image ``.bin`` (with its trailing CRC-32); ``MetaImageError`` on any fault.

    Checks: magic, size < 1 MiB, file count, ``MEND``, header CRC64, imageSize against the file
    length (catches truncation), trailing CRC-32, device ID, each file's offset/size/CRC64/core ID,
    and each file's RPRC structure.
    """
    data = bytes(data)
    n = len(data)
    if n < 4 or data[:4] != b"MSTR":
        raise MetaImageError("not a meta image (does not start with 'MSTR'); a raw .bin or ELF cannot be "
                             "flashed as META_IMAGE1 - build one with `fusegrasp metaimage`")
    if n >= max_size:
        raise MetaImageError(f"image of {n} bytes is too large (must be < {max_size} bytes)")
    if n < HEADER_FIXED:
        raise MetaImageError(f"truncated: {n} bytes, shorter than the 24-byte header")
    num, dev_id, crc_hi, crc_lo, image_size = struct.unpack_from("<5I", data, 4)
    if not 1 <= num <= MAX_FILES:
        raise MetaImageError(f"bad header: {num} files (1..{MAX_FILES})")
    hdr_len = HEADER_FIXED + ENTRY_SIZE * num + TRAILER
    if n < hdr_len:
        raise MetaImageError(f"truncated: {n} bytes, shorter than its {hdr_len}-byte header")
    if data[hdr_len - 4:hdr_len] != b"MEND":
        raise MetaImageError("bad header: no 'MEND' after the file entries")
    zeroed = data[:12] + bytes(8) + data[20:hdr_len]
    hcrc = (crc_hi << 32) | crc_lo
    if crc64(zeroed) != hcrc:
        raise MetaImageError(f"header CRC64 mismatch (stored {hcrc:#018x}, computed {crc64(zeroed):#018x})")
    if expected_dev_id is not None and dev_id != expected_dev_id:
        raise MetaImageError(f"wrong device: devId {dev_id:#x}, expected {expected_dev_id:#x} (xWR68xx); "
                             "this image is for another mmWave device")
    if n < image_size + 4:
        raise MetaImageError(f"truncated: {n} bytes, the header says {image_size} + 4 (CRC-32)")
    if n > image_size + 4:
        raise MetaImageError(f"{n - image_size - 4} extra bytes after the trailing CRC-32")
    (crc32,) = struct.unpack_from("<I", data, image_size)
    if zlib.crc32(data[:image_size]) & 0xFFFFFFFF != crc32:
        raise MetaImageError(f"trailing CRC-32 mismatch (stored {crc32:#010x}, computed "
                             f"{zlib.crc32(data[:image_size]) & 0xFFFFFFFF:#010x}): the file is corrupt")
    (shmem,) = struct.unpack_from("<I", data, hdr_len - 8)
    files = []
    for i in range(num):
        ftype, core, off, fhi, flo, size, _, _ = struct.unpack_from("<8I", data, HEADER_FIXED + ENTRY_SIZE * i)
        if core >> 16 not in CORE_NAMES:
            raise MetaImageError(f"file {i}: unknown core ID {core:#010x}")
        if off % 64 or off < _pad(hdr_len, 64) or off + size > image_size:
            raise MetaImageError(f"file {i}: offset {off:#x} / size {size} outside the image or not 64-aligned")
        fcrc = (fhi << 32) | flo
        if crc64(data[off:off + size]) != fcrc:
            raise MetaImageError(f"file {i} ({CORE_NAMES[core >> 16]}): CRC64 mismatch")
        rprc = parse_rprc(data[off:off + size], name=f"file {i} ({CORE_NAMES[core >> 16]})") if check_rprc else None
        files.append(MetaFile(ftype, core, off, size, fcrc, rprc))
    if not any(f.core_id >> 16 == CORE_MSS >> 16 for f in files):
        raise MetaImageError("no MSS image in the meta image: nothing would boot")
    return MetaImage(dev_id, hcrc, image_size, shmem, crc32, tuple(files), n)
