"""The emulator's data port behaves like the board's UART: every byte the device sends arrives (the
ackPing of ``configDataPort … 1`` included), paced at the baud the device was last configured to."""
from __future__ import annotations

import time

import numpy as np
import pytest

from fusegrasp.config import default_config, to_cfg_lines
from fusegrasp.links.radar import open_radar
from fusegrasp_tools.emulate.emulator import Emulator, ScanPlan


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
