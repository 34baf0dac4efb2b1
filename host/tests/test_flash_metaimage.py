"""Meta image builder and validator: docs/references.md's layout facts, CRCs, ELF -> RPRC, and refusals."""
import shutil
import struct
import subprocess
import zlib

import pytest

from fusegrasp.flash import metaimage as M
from fusegrasp.flash import protocol as P
from fusegrasp.flash.fixtures import (PT_ARM_EXIDX, PT_LOAD, minimal_elf32, synthetic_bss, synthetic_image,
                                            synthetic_mss_elf)


def crc64_bitwise(data: bytes) -> int:
    """Independent reference: poly 0x1B, init 0, MSB first, no reflection, no final XOR."""
    crc = 0
    for b in data:
        crc ^= b << 56
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1B) if crc & (1 << 63) else (crc << 1)
            crc &= (1 << 64) - 1
    return crc


def test_crc64_ti_test_vector():
    assert M.crc64(b"pankaj kapoor!!!") == 0x77C41A42F112AD04
    assert crc64_bitwise(b"pankaj kapoor!!!") == 0x77C41A42F112AD04


def test_crc64_table_matches_bitwise_and_chains():
    data = bytes(range(256)) * 3 + b"xyz"
    assert M.crc64(data) == crc64_bitwise(data)
    assert M.crc64(data[100:], M.crc64(data[:100])) == M.crc64(data)
    assert M.crc64(b"") == 0


def u32(b, off):
    return struct.unpack_from("<I", b, off)[0]


def rprc_of_size(n: int, seed: int) -> bytes:
    """An RPRC file of exactly n bytes (n - 48 data bytes in one section; n % 8 == 0)."""
    import random
    rng = random.Random(seed)
    r = M.build_rprc(0x40, [(0x1000 * seed, bytes(rng.getrandbits(8) for _ in range(n - 48)))])
    assert len(r) == n
    return r


def test_layout_reproduces_the_real_iwr6843_demo_offsets():
    """3 files sized like TI's demo image: MSS at 0x80, BSS at 0x8480, DSS at 0x3FAC0, imageSize 0x4E4C0."""
    mss = rprc_of_size(0x8400 - 0x38, 1)          # padded to 64: 0x8400
    bss = rprc_of_size(0x3FAC0 - 0x8480 - 0x20, 2)  # padded: 0x37640
    dss = rprc_of_size(0x4E4C0 - 0x3FAC0 - 0x08, 3)  # padded: 0xEA00
    img = M.build_metaimage([M.CoreFile(M.CORE_MSS, mss), M.CoreFile(M.CORE_BSS, bss), M.CoreFile(M.CORE_DSS, dss)],
                            shmem_alloc=6)
    assert img[:4] == b"MSTR" and u32(img, 4) == 3 and u32(img, 8) == 0x37
    assert u32(img, 20) == 0x4E4C0
    assert len(img) == 0x4E4C4                      # imageSize + trailing CRC-32
    assert P.open_file(len(img)) == bytes.fromhex("AA0013D3210004E4C4000000020000000400000000")
    entries = [struct.unpack_from("<8I", img, 24 + 32 * i) for i in range(3)]
    assert [e[0] for e in entries] == [1, 1, 1]                       # fileType
    assert [e[1] for e in entries] == [0x35510000, 0xB5510000, 0xD5510000]
    assert [e[2] for e in entries] == [0x80, 0x8480, 0x3FAC0]         # fileOffset
    assert [e[5] for e in entries] == [len(mss), len(bss), len(dss)]  # fileSize, unpadded
    assert [e[6:] for e in entries] == [(0, 0)] * 3
    for (_, _, off, hi, lo, size, _, _), blob in zip(entries, (mss, bss, dss)):
        assert img[off:off + size] == blob
        assert (hi << 32 | lo) == crc64_bitwise(blob)
    assert u32(img, 24 + 96) == 6 and img[24 + 96 + 4:128] == b"MEND"   # shMemAlloc, MEND
    info = M.read_metaimage(img)
    assert [f.offset for f in info.files] == [0x80, 0x8480, 0x3FAC0] and info.shmem_alloc == 6


@pytest.mark.parametrize("nfiles, first_offset", [(1, 64), (2, 128), (3, 128), (4, 192), (5, 192)])
def test_header_padding_to_64(nfiles, first_offset):
    files = [M.CoreFile(M.CORE_MSS, M.build_rprc(0, [(0, b"\x01" * 9)]))]
    files += [M.CoreFile(M.CORE_BSS, M.build_rprc(0, [(0, b"\x02" * (10 + i))])) for i in range(nfiles - 1)]
    img = M.build_metaimage(files)
    hdr_len = 24 + 32 * nfiles + 8
    assert u32(img, 24 + 8) == first_offset
    assert img[hdr_len - 4:hdr_len] == b"MEND"
    assert img[hdr_len:first_offset] == bytes(first_offset - hdr_len)
    M.read_metaimage(img)


def test_crcs_and_padding_of_a_synthetic_image():
    mss_elf, bss = synthetic_mss_elf(), synthetic_bss()
    img = M.build_xwr68xx_image(mss_elf, bss)
    image_size = u32(img, 20)
    assert image_size % 64 == 0 and len(img) == image_size + 4
    assert u32(img, image_size) == zlib.crc32(img[:image_size])        # trailing CRC-32, little-endian
    hdr_len = 24 + 32 * 2 + 8
    zeroed = img[:12] + bytes(8) + img[20:hdr_len]
    assert (u32(img, 12) << 32 | u32(img, 16)) == crc64_bitwise(zeroed)  # header CRC, CRC words zeroed
    _, _, off0, _, _, size0, _, _ = struct.unpack_from("<8I", img, 24)
    _, _, off1, _, _, size1, _, _ = struct.unpack_from("<8I", img, 56)
    assert off1 == off0 + (size0 + 63) // 64 * 64
    assert img[off0 + size0:off1] == bytes(off1 - off0 - size0)         # image padded with zeros
    assert img[off1:off1 + size1] == bss                                # BSS copied verbatim
    assert img[off1 + size1:image_size] == bytes(image_size - off1 - size1)


def test_rprc_layout():
    r = M.build_rprc(0x1234, [(0x100, b"abc"), (0x2000, b"12345678")])
    assert r[:4] == b"RPRC"
    assert struct.unpack_from("<QIII", r, 4) == (0x1234, 2, 1, 0)
    assert struct.unpack_from("<QIIQ", r, 24) == (0x100, 8, 0, 0)       # data padded to 8
    assert r[48:56] == b"abc" + bytes(5)
    assert struct.unpack_from("<QIIQ", r, 56) == (0x2000, 8, 0, 0)
    assert r[80:88] == b"12345678" and len(r) == 88
    p = M.parse_rprc(r)
    assert p.entry == 0x1234 and [s.load_addr for s in p.sections] == [0x100, 0x2000]


def test_elf_to_rprc_hand_built():
    elf = minimal_elf32([(PT_LOAD, 0x0, b"\xaa" * 20, None),
                         (PT_ARM_EXIDX, 0x500, b"\x01" * 8, None),
                         (PT_LOAD, 0x08000000, b"\xbb" * 5, 64),          # .data + .bss tail
                         (PT_LOAD, 0x08001000, b"", 128)], entry=0x44)    # pure .bss: no section
    r = M.parse_rprc(M.elf_to_rprc(elf))
    assert r.entry == 0x44
    assert [(s.load_addr, s.data) for s in r.sections] == [(0x0, b"\xaa" * 20 + bytes(4)),
                                                           (0x08000000, b"\xbb" * 5 + bytes(3))]


@pytest.mark.skipif(not (shutil.which("arm-none-eabi-gcc") and shutil.which("arm-none-eabi-objcopy")),
                    reason="arm-none-eabi-gcc not installed")
def test_elf_to_rprc_matches_objcopy_for_a_gcc_r4f_build(tmp_path):
    (tmp_path / "t.c").write_text("const unsigned int table[40] = {1, 2, 3, 4, 5};\nunsigned int counter = 7;\n"
                                  "unsigned int zeros[32];\nvoid _start(void) { for (;;) counter += table[counter & 31]"
                                  " + zeros[3]; }\n")
    elf, flat = tmp_path / "t.elf", tmp_path / "t.bin"
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-r4f", "-mfpu=vfpv3-d16", "-mfloat-abi=hard", "-marm", "-O1",
                    "-nostdlib", "-Wl,-Ttext=0x0", "-Wl,--build-id=none", "-o", str(elf), str(tmp_path / "t.c")],
                   check=True)
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", str(elf), str(flat)], check=True)
    r = M.parse_rprc(M.elf_to_rprc(elf.read_bytes()))
    ref = flat.read_bytes()          # flat image from address 0 (the lowest load address)
    assert len(r.sections) >= 2
    for s in r.sections:
        real = s.data.rstrip(b"\x00")
        assert ref[s.load_addr:s.load_addr + len(real)] == real
    img = M.build_xwr68xx_image(elf.read_bytes(), synthetic_bss())
    assert M.read_metaimage(img).files[0].rprc.entry == 0


@pytest.mark.parametrize("elf, match", [
    (b"not an elf at all" * 4, "not an ELF"),
    (minimal_elf32([(PT_LOAD, 0, b"x" * 8, None)], big_endian=True), "big-endian"),
    (minimal_elf32([(PT_LOAD, 0, b"x" * 8, None)], elf_class=2), "32-bit"),
    (minimal_elf32([(PT_LOAD, 0, b"x" * 8, None)], machine=3), "not an ARM"),
    (minimal_elf32([(PT_LOAD, 0, b"x" * 8, None)], e_type=1), "not an executable"),
    (minimal_elf32([(PT_LOAD, 0, b"x" * 8, None)])[:-4], "truncated"),
    (minimal_elf32([(PT_ARM_EXIDX, 0, b"x" * 8, None)]), "no loadable"),
])
def test_elf_refusals(elf, match):
    with pytest.raises(M.MetaImageError, match=match):
        M.elf_to_rprc(elf)


def test_builder_refuses_without_bss_and_says_where_it_comes_from():
    with pytest.raises(M.MetaImageError, match="xwr68xx_radarss_rprc.bin") as e:
        M.build_xwr68xx_image(synthetic_mss_elf(), None)
    assert "mmWave SDK" in str(e.value)
    with pytest.raises(M.MetaImageError, match="not an RPRC"):
        M.build_xwr68xx_image(synthetic_mss_elf(), b"\x00" * 100)


def test_builder_accepts_rprc_mss_and_dss():
    img = synthetic_image(dss_size=2000)
    info = M.read_metaimage(img)
    assert [f.core for f in info.files] == ["MSS", "BSS", "DSS"]
    mss_rprc = M.elf_to_rprc(synthetic_mss_elf())
    assert M.build_xwr68xx_image(mss_rprc, synthetic_bss()) == M.build_xwr68xx_image(synthetic_mss_elf(), synthetic_bss())


def test_builder_refuses_too_large():
    big = M.build_rprc(0, [(0, bytes(1 << 20))])
    with pytest.raises(M.MetaImageError, match="too large"):
        M.build_xwr68xx_image(big, synthetic_bss())


# ---------------------------------------------------------------------- validator refusals

@pytest.fixture(scope="module")
def image():
    return synthetic_image(mss_size=700, bss_size=900)


def test_validator_accepts_and_describes(image):
    info = M.read_metaimage(image)
    assert info.total_size == len(image) and info.dev_id == 0x37
    assert "MSS" in info.describe() and "BSS" in info.describe()


@pytest.mark.parametrize("keep", [0, 3, 10, 30, 100, 500, -5, -4, -1])
def test_validator_refuses_truncated(image, keep):
    with pytest.raises(M.MetaImageError):
        M.read_metaimage(image[:keep] if keep >= 0 else image[:len(image) + keep])


def test_validator_refuses_every_single_byte_flip(image):
    """Flip each byte in turn: never accepted (header CRC64, file CRC64, or CRC-32 catches it)."""
    for i in range(len(image)):
        bad = bytearray(image)
        bad[i] ^= 0x20
        with pytest.raises(M.MetaImageError):
            M.read_metaimage(bytes(bad))


def test_validator_refuses_wrong_device():
    files = [M.CoreFile(M.CORE_MSS, M.elf_to_rprc(synthetic_mss_elf())), M.CoreFile(M.CORE_BSS, synthetic_bss())]
    other = M.build_metaimage(files, dev_id=0x16)
    with pytest.raises(M.MetaImageError, match="wrong device"):
        M.read_metaimage(other)
    assert M.read_metaimage(other, expected_dev_id=None).dev_id == 0x16


def test_validator_refuses_raw_bin_extra_bytes_no_mss_unknown_core(image):
    with pytest.raises(M.MetaImageError, match="MSTR"):
        M.read_metaimage(synthetic_mss_elf())
    with pytest.raises(M.MetaImageError, match="extra bytes"):
        M.read_metaimage(image + b"\x00")
    with pytest.raises(M.MetaImageError, match="no MSS"):
        M.read_metaimage(M.build_metaimage([M.CoreFile(M.CORE_BSS, synthetic_bss())]))
    with pytest.raises(M.MetaImageError, match="unknown core"):
        M.read_metaimage(M.build_metaimage([M.CoreFile(0x12340000, synthetic_bss())]))
    with pytest.raises(M.MetaImageError, match="not an RPRC"):
        M.read_metaimage(M.build_metaimage([M.CoreFile(M.CORE_MSS, b"\x11" * 100)]))
    with pytest.raises(M.MetaImageError, match="too large"):
        M.read_metaimage(b"MSTR" + bytes((1 << 20) - 4))
