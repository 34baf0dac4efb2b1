"""One conformance suite for the radar link: real board, QEMU firmware and emulator (see conftest.py).

Every test drives the target through :func:`fusegrasp.links.radar.open_radar` on a URL — the code path
a real board uses. Faults are injected by the loopback taps in front of QEMU and the emulator.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from fusegrasp.links.errors import LinkIOError, LinkTimeout
from fusegrasp.links.radar import CliError, open_radar

N = 40


def _frames_ok(frames, period_ticks=None):
    fn = np.array([f.frame.frame_number for f in frames])
    assert np.all(np.diff(fn) == 1), fn
    dev = np.array([f.device_time_s for f in frames])
    assert np.all(np.diff(dev) > 0)
    rx = np.array([f.host_time_s for f in frames])
    assert np.all(np.diff(rx) >= 0)
    return fn, dev, rx


def test_configure_and_refusals(target):
    with open_radar(target.url, stall_timeout_s=5) as r:
        replies = r.configure(target.lines)
        assert len(replies) == len([ln for ln in target.lines if ln.strip() and not ln.startswith("%")])
        assert "xWR68xx" in r.command("version")
        r.stop()
        with pytest.raises(CliError, match="ramp ends at 64.340 GHz"):
            r.command("profileCfg 0 60 7 3 62 0 0 70 1 256 4400 0 0 30")
        with pytest.raises(CliError, match="not recognized"):
            r.command("frobnicate 1")


def test_stream_without_loss(target):
    with open_radar(target.url, stall_timeout_s=10) as r:
        r.configure(target.lines)
        frames = r.read_frames(N)
        r.stop()
    fn, dev, rx = _frames_ok(frames)
    period = target.cfg.chirp.frame_period_ms * 1e-3
    assert r.stats.missing_frames == 0 and r.stats.dropped_bytes == 0 and r.stats.corrupt_frames == 0
    assert np.allclose(np.diff(dev), period, atol=1e-6)            # device ticks: exactly one period
    print(f"\n{target.kind}: {N} frames, host receive period {np.median(np.diff(rx)) * 1e3:.2f} ms "
          f"(configured {period * 1e3:.1f} ms)")


def test_clock_model_residual(target):
    with open_radar(target.url, stall_timeout_s=10) as r:
        r.configure(target.lines)
        r.read_frames(100)
        r.stop()
        cm = r.clock_model(window=50)
    print(f"\n{target.kind}: clock model drift {cm.drift * 1e6:+.1f} ppm, residual rms {cm.residual_rms_s * 1e3:.3f} ms, "
          f"max {cm.residual_max_s * 1e3:.3f} ms over {cm.n} frames")
    # The residual is this host's receive jitter, so the bound only catches a clock model gone wrong (a
    # wrong tick rate or unwrap gives residuals of seconds): QEMU's PMU counts its own virtual time (TCG,
    # drift of hundreds of ppm, ms stalls); the emulator's ticks are CLOCK_MONOTONIC but its frames reach
    # the host through loopback threads (≈ 1 ms rms here, 6 ms once on a loaded CI host); a board's crystal
    limit = {"qemu": 30e-3, "emulator": 30e-3}.get(target.kind, 3e-3)
    assert cm.residual_rms_s < limit and abs(cm.drift) < 0.01


def test_corrupt_dropped_duplicated_bytes_resync(target):
    with open_radar(target.url, stall_timeout_s=10) as r:
        r.configure(target.lines)
        r.read_frames(3)
        target.inject(after=2, corrupt_header={0: 2}, drop_bytes={2: 37}, duplicate={4}, garbage={6: 100})
        frames = r.read_frames(12)
        r.stop()
    s = r.stats
    assert s.missing_frames == 2          # the corrupted-header frame and the cut one: counted, not hidden
    assert s.duplicate_frames == 1 and s.dropped_bytes > 0
    fn = [f.frame.frame_number for f in frames]
    assert len(set(fn)) == len(fn) and fn == sorted(fn)


def test_stall_is_a_timeout_then_recovers(target):
    with open_radar(target.url, stall_timeout_s=0.5) as r:
        r.configure(target.lines)
        r.read_frames(3)
        target.inject(after=1, stall={0: 1.5})
        with pytest.raises(LinkTimeout, match="no frame for 0.5 s"):
            r.read_frames(200)
        got = r.read_frames(5, timeout_s=5)
        r.stop()
    assert len(got) == 5


def test_unplug_names_the_port_and_reopen_works(target):
    r = open_radar(target.url, stall_timeout_s=3)
    r.configure(target.lines)
    r.read_frames(3)
    target.unplug(1.0)
    with pytest.raises((LinkIOError, LinkTimeout)) as ei:
        r.read_frames(500)
    assert r.data_name in str(ei.value) and ("cable" in str(ei.value))
    r.close()
    time.sleep(1.2)
    with open_radar(target.url, stall_timeout_s=5) as r2:
        r2.configure(target.lines)          # the sensor kept running: sensorStop/… reconfigure anyway
        assert len(r2.read_frames(5)) == 5
        r2.stop()


def test_restart_mid_stream(target):
    with open_radar(target.url, stall_timeout_s=1.0) as r:
        r.configure(target.lines)
        r.read_frames(5)
        target.restart()
        with pytest.raises(LinkTimeout):
            r.read_frames(1000)               # the reset board sends nothing until configured again
        try:
            r.configure(target.lines)
        except LinkTimeout as exc:
            raise AssertionError(f"{exc}\n{target.state()}\nCLI transcript tail: {bytes(r.transcript[-300:])!r}")
        frames = r.read_frames(10, timeout_s=10)
        r.stop()
    assert frames[0].frame.frame_number < 5   # a fresh stream: the counter restarted at sensorStart
    _frames_ok(frames)
