"""ROM bootloader packets: the golden byte strings of docs/references.md, byte for byte."""
import pytest

from fusegrasp.flash import protocol as P


def h(s: str) -> bytes:
    return bytes.fromhex(s.replace(" ", ""))


# (function call, docs/references.md golden bytes)
GOLDEN = [
    (P.ping(), "AA 00 03 20 20"),
    (P.get_status(), "AA 00 03 23 23"),
    (P.get_version(), "AA 00 03 2F 2F"),
    (P.erase(P.STORAGE_SFLASH, 0, 0), "AA 00 0F 2A 28 00000002 00000000 00000000"),
    (P.open_file(0x0004E4C4, P.STORAGE_SFLASH, P.FILE_META_IMAGE1), "AA 00 13 D3 21 0004E4C4 00000002 00000004 00000000"),
    (P.close_file(P.FILE_META_IMAGE1), "AA 00 07 26 22 00000004"),
    (P.ACK, "00 04 CC 00 CC"),
    (P.NACK, "00 04 33 00 33"),
    (P.status_frame(P.STATUS_SUCCESS), "00 03 40 40"),
]


@pytest.mark.parametrize("got, golden", GOLDEN, ids=[g for _, g in GOLDEN])
def test_golden_packets(got, golden):
    assert got == h(golden)


def test_defaults_are_uniflash_choices():
    assert P.erase() == h("AA 00 0F 2A 28 00000002 00000000 00000000")
    assert P.open_file(0x4E4C4) == h("AA 00 13 D3 21 0004E4C4 00000002 00000004 00000000")
    assert P.close_file() == h("AA 00 07 26 22 00000004")
    # the other tools' CLOSE (storage type 2)
    assert P.close_file(P.STORAGE_SFLASH) == h("AA 00 07 24 22 00000002")


def test_write_header_for_240_bytes():
    data = bytes(range(240))
    pkt = P.write_block(data)
    assert pkt[:3] == h("AA 00 F3") and pkt[4] == 0x24 and pkt[5:] == data
    assert pkt[3] == (0x24 + sum(data)) & 0xFF
    assert len(pkt) == P.MAX_PACKET == 245
    assert P.write_block(data, P.STORAGE_SRAM)[4] == 0x26


def test_opcodes_and_codes():
    assert (P.OP_PING, P.OP_OPEN, P.OP_CLOSE, P.OP_GET_STATUS, P.OP_WRITE_SFLASH, P.OP_WRITE_RAM,
            P.OP_DISCONNECT, P.OP_ERASE, P.OP_FILE_ERASE, P.OP_GET_VERSION) == (
        0x20, 0x21, 0x22, 0x23, 0x24, 0x26, 0x27, 0x28, 0x2E, 0x2F)
    assert (P.STATUS_SUCCESS, P.STATUS_ACCESS_IN_PROGRESS, P.STATUS_NONE) == (0x40, 0x4B, 0x00)
    assert (P.FILE_RADARSS, P.FILE_CALIB, P.FILE_CONFIG, P.FILE_MSS, P.FILE_META_IMAGE1, P.FILE_META_IMAGE4) == (0, 1, 2, 3, 4, 7)
    assert (P.STORAGE_SDRAM, P.STORAGE_FLASH, P.STORAGE_SFLASH, P.STORAGE_EEPROM, P.STORAGE_SRAM) == (0, 1, 2, 3, 4)


@pytest.mark.parametrize("n", [0, 241])
def test_write_block_bounds(n):
    with pytest.raises(ValueError):
        P.write_block(bytes(n))


def test_field_range_checked():
    with pytest.raises(ValueError):
        P.open_file(1 << 32)


def test_parse_packet_round_trip_and_errors():
    assert P.parse_packet(P.open_file(1234)) == (P.OP_OPEN, h("000004D2 00000002 00000004 00000000"))
    bad = bytearray(P.ping())
    bad[3] ^= 1
    with pytest.raises(ValueError, match="checksum"):
        P.parse_packet(bytes(bad))
    with pytest.raises(ValueError, match="sync"):
        P.parse_packet(P.ping()[1:])
    with pytest.raises(ValueError, match="LEN"):
        P.parse_packet(P.ping() + b"\x00")


def test_parser_skips_cp2105_leading_zeros_and_noise():
    p = P.ResponseParser()
    assert p.feed(b"\x00\x00\x00" + P.ACK[:2]) == []
    assert p.feed(P.ACK[2:] + b"\x13\x37" + P.status_frame(0x4B)) == [P.ACK_PAYLOAD, b"\x4b"]
    assert bytes(p.skipped[:3]) == b"\x00\x00\x00"


def test_parser_does_not_invent_a_frame_from_a_damaged_ack():
    for i in range(len(P.ACK)):
        damaged = P.ACK[:i] + P.ACK[i + 1:]
        p = P.ResponseParser()
        assert p.feed(damaged) == [], i
    # The 8-bit checksum is weak: "00 04 CC CC" + a NACK contains a valid-looking ACK (00 04 CC CC 00).
    # So the flasher discards a partial frame before it resynchronises (test_flash_flasher checks the
    # end result: no false success for any lost response byte).
    p = P.ResponseParser()
    assert p.feed(h("00 04 CC 00 CD")) == []      # bad checksum
