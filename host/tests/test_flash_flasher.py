"""The flasher against the ROM bootloader emulator: exact bytes written, UniFlash's order, and every
injected fault ends in a successful retry or a clear error, never in a false success."""
import random

import pytest

from fusegrasp.flash import protocol as P
from fusegrasp.flash.flasher import (FILLER, BootloaderNotResponding, CommandRejected, Flasher, FlashError,
                                     FlashTimeout, IntegrityCheckFailed, LinkLost, flash_image)
from fusegrasp.flash.metaimage import CORE_BSS, CORE_MSS, CoreFile, MetaImageError, build_metaimage, elf_to_rprc
from fusegrasp.links.errors import LinkError, LinkIOError, LinkTimeout
from fusegrasp.emulate.bootloader import EmulatorPort, Faults, RomEmulator
from fusegrasp.flash.fixtures import synthetic_bss, synthetic_image, synthetic_mss_elf

FAST = dict(ack_timeout_s=0.15, break_timeout_s=0.3, break_attempts=2, settle_s=0.05, status_poll_s=0.01,
            close_timeout_s=1.0, erase_timeout_s=2.0)


class RecordingPort(EmulatorPort):
    def __init__(self, emu, **kw):
        super().__init__(emu, **kw)
        self.sent = bytearray()
        self.breaks = []

    def write(self, data):
        self.sent += data
        return super().write(data)

    @EmulatorPort.break_condition.setter
    def break_condition(self, on):
        self.breaks.append((bool(on), len(self.sent)))
        EmulatorPort.break_condition.fset(self, on)


@pytest.fixture(scope="module")
def image():
    return synthetic_image(mss_size=1500, bss_size=1700)   # ~3.4 kB: 15 blocks


def flash(image, faults=None, mode="flashing", **opts):
    emu = RomEmulator(faults or Faults(), mode=mode)
    port = RecordingPort(emu)
    kw = dict(FAST, **opts)
    try:
        report = Flasher(port, **kw).flash(image)
        return report, None, emu, port
    except FlashError as exc:
        return None, exc, emu, port
    finally:
        emu.stop()


def test_writes_exactly_the_image_in_uniflash_order(image):
    report, err, emu, port = flash(image)
    assert err is None
    assert emu.image == image                                  # the emulator holds exactly the image's bytes
    assert report.blocks == -(-len(image) // 240) and report.nacks == report.resyncs == report.restarts == 0
    # the whole host byte stream, byte for byte: ERASE, OPEN, GET_STATUS, (WRITE, GET_STATUS)*, CLOSE, GET_STATUS
    want = P.erase() + P.open_file(len(image)) + P.get_status()
    for i in range(0, len(image), 240):
        want += P.write_block(image[i:i + 240]) + P.get_status()
    want += P.close_file(P.FILE_META_IMAGE1) + P.get_status()
    assert bytes(port.sent) == want
    assert port.breaks == [(True, 0), (False, 0)]              # BREAK held before any byte, then released
    assert [e.split()[0] for e in emu.events if e.split()[0] in ("BREAK:", "ERASE", "OPEN", "CLOSE:")] == [
        "BREAK:", "ERASE", "OPEN", "CLOSE:"]


def test_close_arg_storage_variant(image):
    report, err, emu, port = flash(image, close_arg="storage")
    assert err is None and emu.image == image
    assert P.close_file(P.STORAGE_SFLASH) in bytes(port.sent)


def test_cp2105_leading_zeros_before_the_ack(image):
    report, err, emu, _ = flash(image, Faults(leading_zeros=7))
    assert err is None and emu.image == image


def test_close_polls_access_in_progress(image):
    report, err, emu, _ = flash(image, Faults(close_busy_polls=4))
    assert err is None and emu.image == image and report.close_polls == 5


def test_close_status_stuck_is_a_timeout_not_a_success(image):
    report, err, emu, _ = flash(image, Faults(close_busy_polls=-1), close_timeout_s=0.2)
    assert isinstance(err, FlashTimeout) and isinstance(err, TimeoutError)
    assert "ACCESS_IN_PROGRESS" in str(err)


def test_slow_erase_within_the_timeout(image):
    report, err, emu, _ = flash(image, Faults(erase_s=0.4), erase_timeout_s=1.0)
    assert err is None and emu.image == image


def test_slow_erase_past_the_timeout_is_a_clear_error(image):
    report, err, emu, _ = flash(image, Faults(erase_s=1.0), erase_timeout_s=0.2)
    assert isinstance(err, FlashTimeout) and "ERASE" in str(err) and "--erase-timeout" in str(err)
    assert emu.image is None


@pytest.mark.parametrize("ordinal, offset", [(0, 5), (3, 100), (14, 60)])
def test_dropped_host_byte_is_resynced_and_resent(image, ordinal, offset):
    report, err, emu, port = flash(image, Faults(drop_write_byte={ordinal: offset}))
    assert err is None and emu.image == image
    assert report.resyncs == 1 and report.nacks >= 1
    assert bytes(FILLER) in bytes(port.sent)


def test_corrupted_host_byte_is_nacked_and_resent(image):
    report, err, emu, _ = flash(image, Faults(corrupt_write_byte={2: 77, 5: 9}))
    assert err is None and emu.image == image and report.nacks == 2 and report.resyncs == 0


def test_short_nack_storm_is_retried(image):
    report, err, emu, _ = flash(image, Faults(nack_writes=(4, 3)), block_retries=3)
    assert err is None and emu.image == image and report.nacks == 3


def test_long_nack_storm_is_a_clear_error(image):
    report, err, emu, _ = flash(image, Faults(nack_writes=(4, 50)), block_retries=3)
    assert isinstance(err, CommandRejected) and isinstance(err, LinkIOError)
    assert "WRITE block 5/" in str(err) and "NACKed 4 times" in str(err)
    assert emu.image is None


@pytest.mark.parametrize("byte", range(5))
def test_lost_ack_byte_restarts_from_break(image, byte):
    report, err, emu, _ = flash(image, Faults(drop_ack_byte={6: byte}))
    assert err is None and emu.image == image
    assert report.restarts == 1 and emu.breaks == 2


def test_lost_ack_without_restarts_is_a_clear_error(image):
    report, err, emu, _ = flash(image, Faults(drop_ack_byte={6: 2}), restarts=0)
    assert isinstance(err, LinkLost) and "WRITE block 7/" in str(err)
    assert emu.image is None


def test_reset_mid_transfer_restarts_and_succeeds(image):
    report, err, emu, _ = flash(image, Faults(reset_after_blocks=5))
    assert err is None and emu.image == image and report.restarts == 1 and emu.resets == 1


def test_reset_mid_transfer_without_restarts(image):
    report, err, emu, _ = flash(image, Faults(reset_after_blocks=5), restarts=0)
    assert isinstance(err, LinkLost) and "reset" in str(err)
    assert emu.image is None


def test_repeated_resets_give_up_cleanly(image):
    report, err, emu, _ = flash(image, Faults(reset_after_blocks=5, reset_times=10), restarts=2)
    assert isinstance(err, LinkLost) and emu.resets == 3 and emu.image is None


def test_garbled_block_caught_by_the_rom_at_close(image):
    report, err, emu, _ = flash(image, Faults(corrupt_stored=1000))
    assert isinstance(err, IntegrityCheckFailed)
    assert "integrity check" in str(err) and "CRC-32" in str(err)
    assert emu.image is None and emu.close_results[0] is False


def test_board_not_in_flashing_mode(image):
    report, err, emu, port = flash(image, mode="functional")
    assert isinstance(err, BootloaderNotResponding) and isinstance(err, TimeoutError)
    msg = str(err)
    assert "not in flashing mode" in msg and "SOP[2:0] = 101" in msg and "SOP2" in msg and "MMWAVEICBOOST" in msg
    assert port.sent == b""                  # nothing but BREAKs went out
    assert len(port.breaks) == 2 * FAST["break_attempts"]


def test_hierarchy():
    for cls in (BootloaderNotResponding, CommandRejected, IntegrityCheckFailed, LinkLost, FlashTimeout):
        assert issubclass(cls, FlashError) and issubclass(cls, LinkError)
    assert issubclass(FlashTimeout, LinkTimeout) and issubclass(BootloaderNotResponding, TimeoutError)


def test_random_faults_never_give_a_false_success(image):
    """Seeded sweep of combined faults: a reported success always means the ROM holds exactly the image."""
    rng = random.Random(5)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(14):
        nb = -(-len(image) // 240)
        f = Faults(leading_zeros=rng.randrange(4))
        kind = rng.choice(["drop", "corrupt", "storm", "ack", "reset", "stored", "mix"])
        if kind in ("drop", "mix"):
            f.drop_write_byte = {rng.randrange(nb): rng.randrange(5, 200)}
        if kind in ("corrupt", "mix"):
            f.corrupt_write_byte = {rng.randrange(nb): rng.randrange(5, 200)}
        if kind == "storm":
            f.nack_writes = (rng.randrange(nb), rng.randrange(1, 8))
        if kind in ("ack", "mix"):
            f.drop_ack_byte = {rng.randrange(nb): rng.randrange(5)}
        if kind == "reset":
            f.reset_after_blocks, f.reset_times = rng.randrange(nb), rng.randrange(1, 3)
        if kind == "stored":
            f.corrupt_stored = rng.randrange(len(image))
        report, err, emu, _ = flash(image, f)
        if err is None:
            assert emu.image == image, kind
            outcomes["ok"] += 1
        else:
            assert isinstance(err, FlashError) and str(err), kind
            outcomes["error"] += 1
    assert outcomes["ok"] >= 5 and outcomes["error"] >= 1


# ------------------------------------------------------------------ validation before sending

def _bad_images(image):
    flipped = bytearray(image)
    flipped[300] ^= 0xFF
    other_dev = build_metaimage([CoreFile(CORE_MSS, elf_to_rprc(synthetic_mss_elf())), CoreFile(CORE_BSS, synthetic_bss())],
                                dev_id=0x16)
    return {"corrupt": bytes(flipped), "truncated": image[:-100], "wrong-device": other_dev,
            "raw-elf": synthetic_mss_elf(), "empty": b""}


@pytest.mark.parametrize("which", ["corrupt", "truncated", "wrong-device", "raw-elf", "empty"])
def test_bad_image_refused_before_a_byte_is_sent(image, which):
    bad = _bad_images(image)[which]
    emu = RomEmulator()
    port = RecordingPort(emu)
    try:
        with pytest.raises(MetaImageError):
            flash_image(port, bad, **FAST)
        with pytest.raises(MetaImageError):
            Flasher(port, **FAST).flash(bad)
        assert port.sent == b"" and port.breaks == [] and emu.received == 0 and emu.breaks == 0
    finally:
        emu.stop()


def test_bad_image_refused_before_the_port_is_opened(image, monkeypatch):
    import fusegrasp.links.discovery as d

    def boom(*a, **k):
        raise AssertionError("port opened")
    monkeypatch.setattr(d, "open_serial", boom)
    with pytest.raises(MetaImageError):
        flash_image("/dev/ttyUSB0", _bad_images(image)["corrupt"])


def test_argument_checks():
    with pytest.raises(ValueError):
        Flasher(None, close_arg="whatever")
    with pytest.raises(ValueError):
        Flasher(None, ack_timeout_s=0)


def test_dropped_zero_byte_completed_by_the_filler_is_caught_at_close(image):
    """Worst case of the resync: the lost byte was 0x00, so the filler completes the packet with the same
    checksum and the ROM ACKs shifted data. The ROM's CRC-32 check at CLOSE must then fail the flash."""
    for k in range(len(image) // 240):
        block = image[k * 240:(k + 1) * 240]
        j = next((j for j in range(1, 239) if block[j] == 0 and block[j + 1:].strip(b"\x00")), None)
        if j is not None:
            break
    else:
        pytest.skip("no suitable zero byte")
    report, err, emu, _ = flash(image, Faults(drop_write_byte={k: 5 + j}))
    assert isinstance(err, IntegrityCheckFailed), err
    assert emu.image is None
