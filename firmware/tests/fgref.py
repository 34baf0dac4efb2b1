"""NumPy/SciPy reference of the firmware's per-frame chain, and the test data that drives it.

The chain (firmware/core/rangeproc.h, docs/cli.md): per virtual channel c = 4 t + r (chirp slot t, RX r)

    x      = sum over loops of the complex ADC samples
    x     -= mean(x)                                   (DC removal over the chirp's samples)
    x      = savgol_filter(x, W, p, mode='interp')     (re and im alike; W = 0: off)
    x     *= w                                         (rect, or periodic Hann 0.5 - 0.5 cos(2 pi n / N))
    X      = numpy.fft.fft(x)                          (X[m] = sum x[n] e^{-j 2 pi m n / N})
    P[c]   = X[b0 : b0 + M] * g_c                      (g_c: the Q15 calibration entry of TX tx_order[t], RX r)

Used by firmware/tests/gen_vectors.py (vectors for the C tests) and hil_tests/test_qemu_firmware.py.
ADC frames here are int16 arrays (frames, chirps, rx, n, 2) holding I, Q; chirps in frame order
(loop-major: chirp k = loop * T + t).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter

Q15_ONE = 32768.0


def q15(value: float) -> int:
    """The firmware's Q15 conversion of a compRangeBiasAndRxChanPhase value: round half away from zero,
    saturate to int16 (1.0 -> 32767, as the SDK)."""
    r = int(np.trunc(value * Q15_ONE + (0.5 if value >= 0 else -0.5)))
    return max(-32768, min(32767, r))


@dataclass
class ChainParams:
    """What the chain needs from a .cfg (parse_cfg_text reads it the way the firmware does)."""
    num_samples: int = 256
    tx_order: tuple = (1, 3)
    num_loops: int = 1
    frame_period_ms: float = 10.0
    first_bin: int = 4
    num_bins: int = 16
    sg_window: int = 7
    sg_order: int = 2
    window: int = 1                     # 0 rect, 1 periodic Hann
    sample_swap: int = 1
    comp_q15: list = field(default_factory=lambda: [32767, 0] * 12)
    sample_rate_ksps: float = 4400.0
    idle_us: float = 7.0
    ramp_end_us: float = 62.0
    data_baud: int = 921600

    @property
    def num_rx(self) -> int:
        return 4

    @property
    def num_chirps(self) -> int:
        return len(self.tx_order) * self.num_loops

    @property
    def num_channels(self) -> int:
        return len(self.tx_order) * 4

    def gains(self) -> np.ndarray:
        """(C,) complex calibration per virtual channel, from the TX-major Q15 table."""
        q = np.asarray(self.comp_q15, float).reshape(12, 2) / Q15_ONE
        g = q[:, 0] + 1j * q[:, 1]
        return np.concatenate([g[(tx - 1) * 4:(tx - 1) * 4 + 4] for tx in self.tx_order])

    def chirp_offsets(self, tick_rate_hz: int) -> list[int]:
        per = (self.idle_us + self.ramp_end_us) * 1e-6 * tick_rate_hz
        return [int(np.floor(k * per + 0.5)) for k in range(self.num_chirps)]


def parse_cfg_text(text: str) -> ChainParams:
    """Read the chain's parameters from .cfg text (the firmware's defaults where a line is absent)."""
    p = ChainParams()
    chirps: dict[int, int] = {}
    frame = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("%"):
            continue
        tok = line.split()
        cmd, a = tok[0], tok[1:]
        if cmd == "profileCfg":
            p.num_samples = int(a[9])
            p.sample_rate_ksps = float(a[10])
            p.idle_us, p.ramp_end_us = float(a[2]), float(a[4])
        elif cmd == "chirpCfg":
            for k in range(int(a[0]), int(a[1]) + 1):
                chirps[k] = int(a[7])
        elif cmd == "frameCfg":
            frame = (int(a[0]), int(a[1]))
            p.num_loops, p.frame_period_ms = int(a[2]), float(a[4])
        elif cmd == "adcbufCfg":
            p.sample_swap = int(a[2])
        elif cmd == "rangeGateCfg":
            p.first_bin, p.num_bins = int(a[0]), int(a[1])
        elif cmd == "sgFilterCfg":
            p.sg_window, p.sg_order = int(a[0]), int(a[1])
        elif cmd == "rangeWindowCfg":
            p.window = int(a[0])
        elif cmd == "compRangeBiasAndRxChanPhase":
            p.comp_q15 = [q15(float(v)) for v in a[1:25]]
        elif cmd == "configDataPort":
            p.data_baud = int(a[0])
    if frame is not None:
        p.tx_order = tuple({1: 1, 2: 2, 4: 3}[chirps[k]] for k in range(frame[0], frame[1] + 1))
    return p


def window(p: ChainParams) -> np.ndarray:
    n = np.arange(p.num_samples)
    if p.window == 1:
        return 0.5 - 0.5 * np.cos(2 * np.pi * n / p.num_samples)
    return np.ones(p.num_samples)


def reference_frames(adc: np.ndarray, p: ChainParams) -> np.ndarray:
    """(frames, chirps, rx, n, 2) int16 I/Q -> (frames, C, M) complex128 gated, calibrated profiles."""
    adc = np.asarray(adc)
    x = adc[..., 0].astype(np.float64) + 1j * adc[..., 1].astype(np.float64)
    f, k, r, n = x.shape
    t = len(p.tx_order)
    x = x.reshape(f, p.num_loops, t, r, n).sum(axis=1).reshape(f, t * r, n)
    x = x - x.mean(axis=-1, keepdims=True)
    if p.sg_window:
        x = savgol_filter(x.real, p.sg_window, p.sg_order, axis=-1, mode="interp") + \
            1j * savgol_filter(x.imag, p.sg_window, p.sg_order, axis=-1, mode="interp")
    x = x * window(p)
    spec = np.fft.fft(x, axis=-1)
    return spec[..., p.first_bin:p.first_bin + p.num_bins] * p.gains()[None, :, None]


def synth_adc(p: ChainParams, n_frames: int, rng: np.random.Generator, *, targets=((9.3, 3000.0), (14.6, 800.0)),
              noise_rms: float = 20.0, dc: complex = 150 - 90j, saturate_channel: int | None = None) -> np.ndarray:
    """Point targets at fractional range bins m0 (beat exp(+j 2 pi m0 n / N), docs/design.md §3), a per-channel
    phase (the array's steering), a DC offset and white noise, quantised to int16 (frames, chirps, rx, n, 2).
    ``saturate_channel``: that virtual channel's first chirp is driven onto the int16 rails."""
    n = np.arange(p.num_samples)
    t = len(p.tx_order)
    out = np.zeros((n_frames, p.num_chirps, 4, p.num_samples), complex)
    for fr in range(n_frames):
        for k in range(p.num_chirps):
            slot = k % t
            for r in range(4):
                ch = slot * 4 + r
                s = np.zeros(p.num_samples, complex) + dc
                for m0, amp in targets:
                    phase = 0.7 * ch + 0.21 * fr + 0.05 * (k // t)
                    s += amp * np.exp(1j * (2 * np.pi * m0 * n / p.num_samples + phase))
                s += noise_rms * (rng.standard_normal(p.num_samples) + 1j * rng.standard_normal(p.num_samples))
                out[fr, k, r] = s
    if saturate_channel is not None:
        slot, r = divmod(saturate_channel, 4)
        out[:, slot, r, :] *= 40.0
    iq = np.stack([out.real, out.imag], axis=-1)
    return np.clip(np.round(iq), -32768, 32767).astype("<i2")


def to_dca1000(adc_iq: np.ndarray) -> np.ndarray:
    """iq layout -> the DCA1000 capture layout of an IWR6843 (I0 I1 Q0 Q1 per sample pair)."""
    a = np.asarray(adc_iq).reshape(-1, 2, 2)          # (pairs, sample in pair, I/Q)
    return np.ascontiguousarray(a.transpose(0, 2, 1)).reshape(adc_iq.shape)


def snr_db(out: np.ndarray, ref: np.ndarray) -> float:
    err = np.sum(np.abs(out - ref) ** 2)
    sig = np.sum(np.abs(ref) ** 2)
    return float("inf") if err == 0 else float(10 * np.log10(sig / err))
