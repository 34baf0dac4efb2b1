"""The Cortex-R firmware image end to end under QEMU.

Boot firmware/build/qemu/fg_qemu.elf on ``qemu-system-arm -M versatilepb -cpu cortex-r5f``, send a
``.cfg`` over UART0 (pyserial ``socket://``), stream recorded ADC frames in through semihosting, read
UART1 through :class:`fusegrasp.wire.FrameDecoder` and compare the profiles with the NumPy reference of
the same chain (firmware/tests/fgref.py). The error is stated in dB (SNR of the decoded int16 profiles
against the float64 reference).

With ``FUSEGRASP_RADAR_CLI`` and ``FUSEGRASP_RADAR_DATA`` set to a real board's ports (e.g.
/dev/ttyUSB0 and /dev/ttyUSB1) the last test configures the board and checks its stream instead.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "tests"))

import fgqemu  # noqa: E402
import fgref  # noqa: E402

from fusegrasp.config import default_config, to_cfg_lines  # noqa: E402

STOCK_CFG = ROOT / "firmware" / "tests" / "data" / "ti-oob-demo-2d.cfg"
SNR_MIN_DB = 70.0       # int16 + block exponent quantisation; measured ~85 dB
N_FRAMES = 6

pytestmark = pytest.mark.skipif(shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None,
                                reason="qemu-system-arm / arm-none-eabi-gcc not installed (scripts/setup.sh)")


@pytest.fixture(scope="module")
def elf() -> Path:
    r = subprocess.run(["make", "-C", str(ROOT / "firmware"), "-s", "qemu"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return fgqemu.QEMU_ELF


def _scene(tmp_path: Path, cfg_lines: list[str], n_frames: int, fmt: str = "iq", **synth):
    p = fgref.parse_cfg_text("\n".join(cfg_lines))
    adc = fgref.synth_adc(p, n_frames, np.random.default_rng(7), **synth)
    path = tmp_path / f"adc_{fmt}.bin"
    (fgref.to_dca1000(adc) if fmt == "dca1000" else adc).tofile(path)
    return p, adc, path


@pytest.mark.parametrize("fmt", ["iq", "dca1000"])
def test_stream_matches_numpy_reference(elf, tmp_path, fmt):
    lines = to_cfg_lines(default_config())
    p, adc, path = _scene(tmp_path, lines, N_FRAMES, fmt)
    with fgqemu.QemuFirmware(path, adc_format=fmt, elf=elf) as fw:
        assert b"xWR68xx" in fw.banner
        fw.configure(lines)
        frames = fw.read_frames(N_FRAMES)
        stop = fw.command("sensorStop")
    assert stop.rstrip().endswith("Done")
    ref = fgref.reference_frames(adc, p)
    got = np.stack([f.profiles for f in frames])
    snr = fgref.snr_db(got, ref)
    print(f"\nQEMU firmware ({fmt} capture) vs NumPy reference: SNR {snr:.1f} dB over {N_FRAMES} frames "
          f"x {p.num_channels} channels x {p.num_bins} bins")
    assert snr >= SNR_MIN_DB
    assert [f.frame_number for f in frames] == list(range(N_FRAMES))
    assert all(f.first_bin == p.first_bin and f.profiles.shape == (8, p.num_bins) for f in frames)
    # timing: QEMU's PMU counts at 1 GHz; frames are scheduled one period apart; chirps at idle + ramp end
    rate = frames[0].tick_rate_hz
    assert rate == 1_000_000_000
    starts = np.array([f.frame_start_ticks for f in frames], dtype=np.int64)
    assert np.all(np.diff(starts) == round(p.frame_period_ms * 1e-3 * rate))
    assert frames[0].chirp_offsets_ticks == tuple(p.chirp_offsets(rate))
    assert all(f.time_cpu_cycles == f.frame_start_ticks & 0xFFFFFFFF for f in frames)
    assert all(f.saturation_mask == 0 for f in frames)


def test_saturation_is_flagged(elf, tmp_path):
    lines = to_cfg_lines(default_config())
    p, adc, path = _scene(tmp_path, lines, 2, saturate_channel=6)
    with fgqemu.QemuFirmware(path, elf=elf) as fw:
        fw.configure(lines)
        frames = fw.read_frames(2)
    assert [f.saturation_mask for f in frames] == [1 << 6, 1 << 6]
    assert fgref.snr_db(np.stack([f.profiles for f in frames]), fgref.reference_frames(adc, p)) >= SNR_MIN_DB


def test_cli_over_uart(elf, tmp_path):
    """The SDK's replies over the real UART path: stock TI cfg with warnings, errors with figures, state."""
    lines = to_cfg_lines(default_config())
    _, _, path = _scene(tmp_path, lines, 1)
    with fgqemu.QemuFirmware(path, elf=elf) as fw:
        replies = fw.configure(STOCK_CFG.read_text().splitlines())
        assert sum("Ignored: " in r for r in replies) >= 15
        assert fw.command("sensorStop").rstrip().endswith("Done")
        r = fw.command("profileCfg 0 60 7 3 62 0 0 70 1 256 4400 0 0 30")
        assert "ramp ends at 64.340 GHz" in r and r.rstrip().endswith("Error -1")
        assert "is not recognized as a CLI command" in fw.command("frobnicate 1 2")
        fw.configure(lines[:-1])
        r = fw.command("rangeGateCfg 4 24")
        assert r.rstrip().endswith("Done")
        r = fw.command("sensorStart")
        assert "24 bins make 896 B frames" in r and "at most 19 bins" in r and r.rstrip().endswith("Error -1")
        assert fw.command("rangeGateCfg 4 19").rstrip().endswith("Done")
        assert fw.command("sensorStart").rstrip().endswith("Done")
        r = fw.command("sgFilterCfg 5 2")
        assert "not allowed after sensor has started" in r
        status = fw.command("queryDemoStatus")
        assert "Sensor State: 2" in status and "Tick rate (Hz): 1000000000" in status
        version = fw.command("version")
        assert "Platform                : xWR68xx" in version and "Board                   : qemu" in version
        # a burst of lines sent without waiting (a tool pasting a whole .cfg) is answered line by line
        fw.cli.write(b"sensorStop\r\nversion\r\nqueryDemoStatus\r\n")
        replies = fw.read_prompts(3)
        assert len(replies) == 3 and all(r.rstrip().endswith("Done") for r in replies)
        assert replies[0].startswith("sensorStop") and replies[2].startswith("queryDemoStatus")


@pytest.mark.skipif(not (os.environ.get("FUSEGRASP_RADAR_CLI") and os.environ.get("FUSEGRASP_RADAR_DATA")),
                    reason="no real board: set FUSEGRASP_RADAR_CLI and FUSEGRASP_RADAR_DATA (serial ports)")
def test_real_board_stream():
    import serial

    from fusegrasp.wire import FrameDecoder

    cli = serial.serial_for_url(os.environ["FUSEGRASP_RADAR_CLI"], 115200, timeout=1)
    data = serial.serial_for_url(os.environ["FUSEGRASP_RADAR_DATA"], 921600, timeout=1)
    for line in to_cfg_lines(default_config()):
        cli.write(line.encode() + b"\n")
        reply = cli.read_until(fgqemu.PROMPT)
        assert line.startswith("%") or b"Done" in reply, reply
    dec, frames = FrameDecoder(), []
    while len(frames) < 20:
        chunk = data.read(4096)
        assert chunk, "no data from the board"
        frames += dec.feed(chunk)
    cli.write(b"sensorStop\n")
    assert frames[0].tick_rate_hz == 200_000_000
    assert all(b.frame_number == a.frame_number + 1 for a, b in zip(frames, frames[1:]))
