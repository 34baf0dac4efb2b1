"""The host board's programs, driven from Python (as KISS FFT's testkiss.py pipes data through its build):
``rangeproc`` over both capture layouts, and ``fgdevice`` (CLI and data port on loopback TCP, frames at the
frame period) — compared with the NumPy reference of the chain. Run by ``make -C firmware test``."""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
BUILD = HERE.parent / "build" / "host"
sys.path.insert(0, str(HERE))
import fgref  # noqa: E402

from fusegrasp.config import default_config, to_cfg_lines  # noqa: E402
from fusegrasp.config.ticfg import IGNORED_COMMANDS  # noqa: E402
from fusegrasp.wire import FrameDecoder, decode_frames  # noqa: E402

SNR_MIN_DB = 70.0


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    lines = to_cfg_lines(default_config())
    (d / "radar.cfg").write_text("\n".join(lines) + "\n")
    p = fgref.parse_cfg_text("\n".join(lines))
    adc = fgref.synth_adc(p, 5, np.random.default_rng(3))
    adc.tofile(d / "adc.iq")
    fgref.to_dca1000(adc).tofile(d / "adc.dca")
    return d, lines, p, adc


@pytest.mark.parametrize("fmt,ext", [("iq", "iq"), ("dca1000", "dca")])
def test_rangeproc_matches_reference(scene, fmt, ext):
    d, _, p, adc = scene
    out = d / f"out_{fmt}.bin"
    r = subprocess.run([str(BUILD / "rangeproc"), "--cfg", str(d / "radar.cfg"), "--adc", str(d / f"adc.{ext}"),
                        "--adc-format", fmt, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    frames = decode_frames(out.read_bytes())
    assert [f.frame_number for f in frames] == list(range(5))
    assert frames[0].tick_rate_hz == 200_000_000
    assert [f.frame_start_ticks for f in frames] == [k * 2_000_000 for k in range(5)]
    snr = fgref.snr_db(np.stack([f.profiles for f in frames]), fgref.reference_frames(adc, p))
    assert snr >= SNR_MIN_DB, snr


def test_rangeproc_output_is_deterministic_and_format_independent(scene):
    d, *_ = scene
    assert (d / "out_iq.bin").read_bytes() == (d / "out_dca1000.bin").read_bytes()


def test_rangeproc_refuses_bad_cfg(scene, tmp_path):
    d, lines, *_ = scene
    bad = tmp_path / "bad.cfg"
    bad.write_text("\n".join(lines).replace("rangeGateCfg 4 16", "rangeGateCfg 4 30") + "\n")
    log = tmp_path / "cli.log"
    r = subprocess.run([str(BUILD / "rangeproc"), "--cfg", str(bad), "--adc", str(d / "adc.iq"), "--adc-format",
                        "iq", "--out", str(tmp_path / "o.bin"), "--cli-log", str(log)], capture_output=True, text=True)
    assert r.returncode == 2 and "failed" in r.stderr
    assert "30 bins make 1088 B frames" in log.read_text()


def test_every_host_ignored_command_is_ignored_by_the_firmware(scene, tmp_path):
    """fusegrasp.config.ticfg.IGNORED_COMMANDS and the firmware's list agree."""
    d, lines, *_ = scene
    cfg = tmp_path / "ign.cfg"
    cfg.write_text("\n".join(lines[:-1] + [f"{c} -1 0" for c in sorted(IGNORED_COMMANDS)] + ["sensorStart"]) + "\n")
    log = tmp_path / "cli.log"
    r = subprocess.run([str(BUILD / "rangeproc"), "--cfg", str(cfg), "--adc", str(d / "adc.iq"), "--adc-format", "iq",
                        "--out", str(tmp_path / "o.bin"), "--cli-log", str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr + log.read_text()
    assert log.read_text().count("Ignored: ") == len(IGNORED_COMMANDS) + 1   # + sensorStop of a stopped sensor


def _recv_until(sock: socket.socket, token: bytes, timeout: float = 5.0) -> bytes:
    buf = b""
    sock.settimeout(0.2)
    deadline = time.monotonic() + timeout
    while not buf.endswith(token):
        try:
            chunk = sock.recv(4096)
        except socket.timeout:
            chunk = b""
        buf += chunk
        if time.monotonic() > deadline:
            raise TimeoutError(buf)
    return buf


def test_device_program_over_tcp(scene):
    d, lines, p, adc = scene
    proc = subprocess.Popen([str(BUILD / "fgdevice"), "--adc", str(d / "adc.iq"), "--adc-format", "iq",
                             "--cli-port", "0", "--data-port", "0", "--exit-on-eof"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        head = proc.stdout.readline().split()
        cli_port = int(head[2].rsplit(":", 1)[1])
        data_port = int(head[3].rsplit(":", 1)[1])
        data = socket.create_connection(("127.0.0.1", data_port))
        cli = socket.create_connection(("127.0.0.1", cli_port))
        assert b"xWR68xx" in _recv_until(cli, b"mmwDemo:/>")
        t0 = time.monotonic()
        for line in lines:
            cli.sendall(line.encode() + b"\n")
            reply = _recv_until(cli, b"mmwDemo:/>")
            assert line.startswith("%") or reply.rstrip(b"mmwDemo:/>").rstrip().endswith(b"Done"), reply
        dec, frames = FrameDecoder(), []
        data.settimeout(5)
        while len(frames) < 5:
            chunk = data.recv(65536)
            assert chunk, "fgdevice closed the data port early"
            frames += dec.feed(chunk)
        elapsed = time.monotonic() - t0
        cli.close()
        data.close()
    finally:
        proc.wait(10)
    assert [f.frame_number for f in frames] == list(range(5))
    assert elapsed >= 4 * p.frame_period_ms * 1e-3          # paced at the frame period, not as fast as it can
    steps = np.diff([f.frame_start_ticks for f in frames])
    assert np.all(steps == 2_000_000)                        # 10 ms at the 200 MHz tick rate
    snr = fgref.snr_db(np.stack([f.profiles for f in frames]), fgref.reference_frames(adc, p))
    assert snr >= SNR_MIN_DB
    assert dec.stats.corrupt_frames == 0
