"""`fusegrasp metaimage` and `fusegrasp flash` end to end, against the emulator over rfc2217://."""
import subprocess
import sys

import pytest

from fusegrasp.cli import main
from fusegrasp.flash.metaimage import read_metaimage
from fusegrasp.emulate.bootloader import Rfc2217Server, RomEmulator
from fusegrasp.flash.fixtures import synthetic_bss, synthetic_mss_elf

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # pyserial 3.5's rfc2217 client


@pytest.fixture
def inputs(tmp_path):
    (tmp_path / "fw.elf").write_bytes(synthetic_mss_elf(2000))
    (tmp_path / "bss.bin").write_bytes(synthetic_bss(3000))
    return tmp_path


def build(d, capsys):
    rc = main(["metaimage", "--mss", str(d / "fw.elf"), "--bss", str(d / "bss.bin"), "-o", str(d / "img.bin")])
    assert rc == 0, capsys.readouterr().err
    return (d / "img.bin").read_bytes()


def test_metaimage_build_and_info(inputs, capsys):
    img = build(inputs, capsys)
    assert [f.core for f in read_metaimage(img).files] == ["MSS", "BSS"]
    out = capsys.readouterr().out
    assert "wrote" in out and "not a boot on silicon" in out
    assert main(["metaimage", "--info", str(inputs / "img.bin")]) == 0
    assert "OK" in capsys.readouterr().out
    bad = bytearray(img)
    bad[200] ^= 1
    (inputs / "bad.bin").write_bytes(bytes(bad))
    assert main(["metaimage", "--info", str(inputs / "bad.bin")]) == 2
    assert "error:" in capsys.readouterr().err


def test_metaimage_refuses_without_bss(inputs, capsys):
    assert main(["metaimage", "--mss", str(inputs / "fw.elf"), "-o", str(inputs / "x.bin")]) == 2
    err = capsys.readouterr().err
    assert "xwr68xx_radarss_rprc.bin" in err and "mmWave SDK" in err
    assert not (inputs / "x.bin").exists()


def test_metaimage_default_mss_missing(inputs, capsys, monkeypatch):
    monkeypatch.chdir(inputs)
    assert main(["metaimage", "--bss", "bss.bin"]) == 2
    assert "make -C firmware" in capsys.readouterr().err


def test_flash_through_the_emulator(inputs, capsys):
    img = build(inputs, capsys)
    with Rfc2217Server(RomEmulator()) as srv:
        rc = main(["flash", "--port", srv.url, str(inputs / "img.bin"), "--no-progress", "--check-version", "no",
                   "--ack-timeout", "1"])
        assert rc == 0, capsys.readouterr().err
        assert srv.emulator.image == img
    out = capsys.readouterr().out
    assert "CLOSE ACKed" in out and "functional mode" in out and "SOP[2:0] = 001" in out


def test_flash_board_in_functional_mode(inputs, capsys):
    build(inputs, capsys)
    with Rfc2217Server(RomEmulator(mode="functional")) as srv:
        rc = main(["flash", "--port", srv.url, str(inputs / "img.bin"), "--no-progress", "--break-timeout", "0.1"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "not in flashing mode" in err and "SOP2" in err


def test_flash_refuses_a_corrupt_image_before_any_port(inputs, capsys):
    img = build(inputs, capsys)
    (inputs / "bad.bin").write_bytes(img[:-1])
    with Rfc2217Server(RomEmulator()) as srv:
        assert main(["flash", "--port", srv.url, str(inputs / "bad.bin")]) == 2
        assert srv.emulator.received == 0 and srv.emulator.breaks == 0
    assert "truncated" in capsys.readouterr().err


def test_flash_without_a_board(inputs, capsys, monkeypatch):
    import fusegrasp.links.discovery as D

    build(inputs, capsys)
    monkeypatch.setattr(D, "_comports", lambda: [])
    assert main(["flash", str(inputs / "img.bin")]) == 1
    assert "no IWR6843 board" in capsys.readouterr().err
    assert main(["flash", "--list"]) == 0
    assert "no radar board found" in capsys.readouterr().out


def test_version_only_against_functional_firmware(capsys):
    with Rfc2217Server(RomEmulator(mode="functional", version_reply="FuseGrasp edge 0.1.0")) as srv:
        assert main(["flash", "--version-only", "--port", srv.url]) == 0
    assert "FuseGrasp edge 0.1.0" in capsys.readouterr().out


def test_console_entry_point_with_emulator_process(inputs, capsys):
    img = build(inputs, capsys)
    emu = subprocess.Popen([sys.executable, "-m", "fusegrasp.emulate.bootloader", "--out", str(inputs / "got.bin")],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        url = emu.stdout.readline().strip()
        r = subprocess.run([sys.executable, "-m", "fusegrasp.cli", "flash", "--port", url, str(inputs / "img.bin"),
                            "--check-version", "no"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        assert (inputs / "got.bin").read_bytes() == img
        assert "flash" in r.stderr          # tqdm progress bar on stderr
    finally:
        emu.terminate()
        emu.wait(10)
