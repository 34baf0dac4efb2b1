"""The emulator's data port behaves like the board's UART: every byte the device sends arrives (the
ackPing of ``configDataPort … 1`` included), paced at the baud the device was last configured to."""
from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from fusegrasp.config import default_config, to_cfg_lines
from fusegrasp.links.radar import open_radar
from fusegrasp.emulate.emulator import Emulator, ScanPlan


@pytest.fixture
def emu():
    cfg = default_config()                                     # the plan's data port: 921600 baud
    p = cfg.profile
    adc = np.zeros((50, len(cfg.chirp.tx_order), 4, p.num_adc_samples, 2), "<i2")
    with Emulator(ScanPlan(cfg, adc), arm_interface=None, loop=True) as e:
        yield e


def test_ack_ping_reaches_the_host(emu):
    with open_radar(emu.radar_url, stall_timeout_s=2) as r:
        r.configure(["sensorStop", "configDataPort 921600 1"])
        got, deadline = b"", time.monotonic() + 2.0
        while len(got) < 16 and time.monotonic() < deadline:
            got += r.data.read(64)
        time.sleep(0.1)
        got += r.data.read(r.data.in_waiting)                  # nothing more
    assert got == b"\xff" * 16


def test_stream_is_paced_at_the_baud_configDataPort_set(emu):
    """40 bins: 1376-byte frames, 7.5 ms on the wire at 1843200 baud but 14.9 ms at 921600: paced at the
    plan's 921600 the stream would fall behind the 10 ms frame clock by ~5 ms a frame."""
    cfg = default_config().replace(gate={"num_bins": 40}, link={"data_baud": 1843200})
    with open_radar(emu.radar_url, stall_timeout_s=5) as r:
        r.configure(to_cfg_lines(cfg))
        frames = r.read_frames(80)
        r.stop()
    assert len(frames[0].wire) * 10 / 921600 > 1.4 * cfg.chirp.frame_period_ms * 1e-3   # too big for 921600
    fn = np.array([f.frame.frame_number for f in frames])
    rx = np.array([f.host_time_s for f in frames])
    lag = rx - fn * cfg.chirp.frame_period_ms * 1e-3           # arrival behind the device's frame clock
    growth = lag[-10:].min() - lag[:10].min()
    assert growth < 0.1, f"the stream fell {growth * 1e3:.0f} ms behind in {fn[-1] - fn[0]} frames"


def _take_port_mid_record(emu, tap, frames_first: int = 50):
    """A thread that connects a second client to ``tap`` once the recorder is on it and has had
    ``frames_first`` frames through the data port; the sockets it opened."""
    second = []

    def run():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (tap.connects >= 1 and emu.data_tap.n_out >= frames_first):
            time.sleep(0.02)
        second.append(socket.create_connection(("127.0.0.1", tap.port)))

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t, second


@pytest.mark.parametrize("port", ["data", "cli"])
def test_a_second_client_on_a_radar_port_ends_record_with_one_line_and_keeps_the_frames(emu, tmp_path, port, capsys):
    """The taps (like fgdevice) give a port to its newest client; the recorder it was taken from says so
    in one line, never a traceback, and keeps what it had recorded."""
    from fusegrasp.cli import main
    from fusegrasp.session import open_session

    out = tmp_path / "s.mcap"
    t, second = _take_port_mid_record(emu, emu.data_tap if port == "data" else emu.cli_tap)
    try:
        try:
            rc = main(["record", "--radar", emu.radar_url, "--seconds", "6", "--out", str(out)])
            msg = capsys.readouterr().err.strip()
        except SystemExit as exc:
            rc, msg = exc.code, str(exc.code)
    finally:
        t.join(40)
        for s in second:
            s.close()
    assert second, "the second client never connected"
    n = len(open_session(out).radar_messages())
    assert n >= 50
    assert "Traceback" not in msg and "\n" not in msg
    if port == "data":                   # the frames stop coming: the recording ends there, with an error
        assert rc != 0 and msg.startswith("error: recording ended: radar data port")
        assert f"the {n} radar frames before it are kept in {out}" in msg
    else:                                # the CLI is not needed while streaming: recorded to the end, or a clear error
        assert rc == 0, msg


@pytest.mark.parametrize("port", ["data", "cli"])
def test_the_client_a_second_one_replaces_sees_its_port_close(emu, port):
    """A port has one client, the newest; the one it replaced reads end-of-stream at once (a USB port
    that went away), rather than waiting on a connection nothing serves any more."""
    tap = emu.data_tap if port == "data" else emu.cli_tap
    first = socket.create_connection(("127.0.0.1", tap.port))
    try:
        deadline = time.monotonic() + 5
        while tap.connects < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        second = socket.create_connection(("127.0.0.1", tap.port))
        try:
            first.settimeout(2.0)
            t0 = time.monotonic()
            while True:                          # the data port may have sent bytes before it was replaced
                if not first.recv(65536):
                    break
            assert time.monotonic() - t0 < 2.0
            deadline = time.monotonic() + 5
            while tap.connects < 2 and time.monotonic() < deadline:
                time.sleep(0.01)
            assert tap.connects == 2
        finally:
            second.close()
    finally:
        first.close()
