"""Every quantity that follows from a :class:`~fusegrasp.config.schema.Config`, computed in one place.

Conventions (docs/design.md §3):

* sample frequencies ``f_n = f_start + K (t_adc_start + n / F_s)``, n = 0 … N-1;
* wavenumbers ``k_n = 2π f_n / c``; a target at range R gives ``s(k) = g e^{+j 2 k R}``;
* the range FFT puts a target at bin ``m = f_b N / F_s`` with ``f_b = 2 R K / c``;
* gated samples: bins ``b0 … b0+M-1`` rebuild M wavenumber samples at ``n_i = i N / M``;
* virtual channel ``v = 4 * t + r`` for chirp t (TX in ``chirp.tx_order``) and RX r;
  its phase centre is ``(tx + rx) / 2`` in the radar frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .limits import load_limits
from .schema import C, Config

#: Bytes of the wire format around the gated profiles (docs/wire-format.md)
FRAME_HEADER_BYTES = 40
TLV_HEADER_BYTES = 8
PROFILES_TLV_FIXED_BYTES = 8
TIMING_TLV_FIXED_BYTES = 16
CRC_TLV_VALUE_BYTES = 4
FRAME_ALIGN_BYTES = 32


def frame_bytes(num_channels: int, num_bins: int, num_chirps: int) -> int:
    """Size of one wire frame (header, profiles TLV, timing TLV, CRC TLV, padded to 32 B)."""
    n = (FRAME_HEADER_BYTES
         + TLV_HEADER_BYTES + PROFILES_TLV_FIXED_BYTES + num_channels * num_bins * 4
         + TLV_HEADER_BYTES + TIMING_TLV_FIXED_BYTES + 4 * num_chirps
         + TLV_HEADER_BYTES + CRC_TLV_VALUE_BYTES)
    return -(-n // FRAME_ALIGN_BYTES) * FRAME_ALIGN_BYTES


@dataclass(frozen=True)
class Derived:
    """Lazily computed quantities of one configuration. Units: SI unless the name says otherwise."""
    cfg: Config

    # --- profile ------------------------------------------------------------------------------
    @property
    def slope_hz_per_s(self) -> float:
        return self.cfg.profile.freq_slope_mhz_per_us * 1e12

    @property
    def sample_rate_hz(self) -> float:
        return self.cfg.profile.dig_out_sample_rate_ksps * 1e3

    @property
    def num_samples(self) -> int:
        return self.cfg.profile.num_adc_samples

    @cached_property
    def freqs_hz(self) -> np.ndarray:
        """(N,) sample frequencies f_n."""
        p = self.cfg.profile
        n = np.arange(p.num_adc_samples)
        return p.start_freq_ghz * 1e9 + self.slope_hz_per_s * (p.adc_start_time_us * 1e-6 + n / self.sample_rate_hz)

    @cached_property
    def k_rad_per_m(self) -> np.ndarray:
        return 2 * np.pi * self.freqs_hz / C

    @property
    def bandwidth_hz(self) -> float:
        """Sampled bandwidth B = N K / F_s."""
        return self.num_samples * self.slope_hz_per_s / self.sample_rate_hz

    @property
    def centre_freq_hz(self) -> float:
        return float(self.freqs_hz.mean())

    @property
    def wavelength_m(self) -> float:
        return C / self.centre_freq_hz

    @property
    def range_resolution_m(self) -> float:
        """Range-bin spacing c / 2B."""
        return C / (2 * self.bandwidth_hz)

    @property
    def ramp_end_freq_hz(self) -> float:
        p = self.cfg.profile
        return p.start_freq_ghz * 1e9 + self.slope_hz_per_s * p.ramp_end_time_us * 1e-6

    @property
    def sampling_end_us(self) -> float:
        p = self.cfg.profile
        return p.adc_start_time_us + p.num_adc_samples / p.dig_out_sample_rate_ksps * 1e3

    def range_of_bin(self, m: float | np.ndarray) -> float | np.ndarray:
        return np.asarray(m) * self.range_resolution_m

    def beat_freq_hz(self, range_m: float | np.ndarray) -> float | np.ndarray:
        return 2 * np.asarray(range_m) * self.slope_hz_per_s / C

    def window(self) -> np.ndarray:
        """(N,) fast-time window applied before the range FFT (periodic Hann or rectangular)."""
        n = np.arange(self.num_samples)
        if self.cfg.processing.window == "hann":
            return 0.5 - 0.5 * np.cos(2 * np.pi * n / self.num_samples)
        return np.ones(self.num_samples)

    # --- chirps and frames --------------------------------------------------------------------
    @property
    def num_chirps(self) -> int:
        """Chirps per frame (TX count × loops)."""
        return len(self.cfg.chirp.tx_order) * self.cfg.chirp.num_loops

    @property
    def chirp_period_us(self) -> float:
        p = self.cfg.profile
        return p.idle_time_us + p.ramp_end_time_us

    @property
    def frame_rate_hz(self) -> float:
        return 1e3 / self.cfg.chirp.frame_period_ms

    @property
    def num_channels(self) -> int:
        return len(self.cfg.chirp.tx_order) * len(self.cfg.antenna.rx_m)

    # --- antennas and aperture ----------------------------------------------------------------
    @cached_property
    def tx_positions_m(self) -> np.ndarray:
        """(n_chirp_tx, 3) TX position per chirp slot, in the radar frame."""
        tx_pos = {1: 0, 3: 1, 2: None}
        rows = []
        for t in self.cfg.chirp.tx_order:
            idx = tx_pos.get(t)
            if idx is None or idx >= len(self.cfg.antenna.tx_m):
                raise ValueError(f"chirp.tx_order uses TX{t}, which antenna.tx_m does not place")
            rows.append(self.cfg.antenna.tx_m[idx])
        return np.asarray(rows, float)

    @cached_property
    def rx_positions_m(self) -> np.ndarray:
        return np.asarray(self.cfg.antenna.rx_m, float)

    @cached_property
    def channel_tx_rx_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(8, 3) TX and (8, 3) RX positions per virtual channel v = 4 t + r."""
        tx = np.repeat(self.tx_positions_m, len(self.rx_positions_m), axis=0)
        rx = np.tile(self.rx_positions_m, (len(self.tx_positions_m), 1))
        return tx, rx

    @cached_property
    def phase_centres_m(self) -> np.ndarray:
        """(8, 3) monostatic-equivalent phase centres (tx + rx) / 2 in the radar frame."""
        tx, rx = self.channel_tx_rx_m
        return (tx + rx) / 2

    @property
    def channel_pitch_m(self) -> float:
        """Phase-centre pitch along y (λ/4 on the ISK)."""
        y = np.sort(self.phase_centres_m[:, 1])
        return float(np.median(np.diff(y)))

    @property
    def dx_m(self) -> float:
        return self.cfg.scan.dx_m or self.channel_pitch_m

    @property
    def pass_step_m(self) -> float:
        return self.num_channels * self.channel_pitch_m

    @property
    def scan_speed_m_s(self) -> float:
        return self.dx_m * self.frame_rate_hz

    @property
    def ny(self) -> int:
        return self.cfg.scan.passes * self.num_channels

    @cached_property
    def aperture_x_m(self) -> np.ndarray:
        """(nx,) uniform aperture x positions, centred on scan.centre_xy_m."""
        nx = self.cfg.scan.nx
        return self.cfg.scan.centre_xy_m[0] + (np.arange(nx) - (nx - 1) / 2) * self.dx_m

    @cached_property
    def aperture_y_m(self) -> np.ndarray:
        """(ny,) uniform aperture y positions (all passes × channels), centred."""
        ny = self.ny
        return self.cfg.scan.centre_xy_m[1] + (np.arange(ny) - (ny - 1) / 2) * self.channel_pitch_m

    @cached_property
    def pass_y_m(self) -> np.ndarray:
        """(passes,) y of the radar-frame origin on each pass, so channel centres land on aperture_y_m."""
        pc_y = self.phase_centres_m[:, 1]
        return self.aperture_y_m[:: self.num_channels] - pc_y.min()

    @property
    def aperture_size_m(self) -> tuple[float, float]:
        return (self.cfg.scan.nx * self.dx_m, self.ny * self.channel_pitch_m)

    def cross_range_resolution_m(self) -> tuple[float, float]:
        """0.886 λ z0 / (2 L) along x and y."""
        lx, ly = self.aperture_size_m
        z0 = self.cfg.scan.z0_m
        return (0.886 * self.wavelength_m * z0 / (2 * lx), 0.886 * self.wavelength_m * z0 / (2 * ly))

    @property
    def scan_duration_s(self) -> float:
        s = self.cfg.scan
        return s.passes * (s.nx / self.frame_rate_hz) + (s.passes - 1) * s.turn_time_s + 2 * s.settle_time_s

    # --- gate -----------------------------------------------------------------------------------
    @property
    def gate_bins(self) -> np.ndarray:
        g = self.cfg.gate
        return np.arange(g.first_bin, g.first_bin + g.num_bins)

    @property
    def gate_range_m(self) -> tuple[float, float]:
        """Slant ranges covered by the gate (bin centres of the first and last bin)."""
        b = self.gate_bins
        return float(self.range_of_bin(b[0])), float(self.range_of_bin(b[-1]))

    @cached_property
    def gate_sample_index(self) -> np.ndarray:
        """(M,) fast-time sample index n_i = i N / M of the rebuilt gated wavenumber samples."""
        return np.arange(self.cfg.gate.num_bins) * self.num_samples / self.cfg.gate.num_bins

    @cached_property
    def gate_freqs_hz(self) -> np.ndarray:
        """(M,) frequencies f(n_i) of the rebuilt gated samples."""
        p = self.cfg.profile
        return p.start_freq_ghz * 1e9 + self.slope_hz_per_s * (
            p.adc_start_time_us * 1e-6 + self.gate_sample_index / self.sample_rate_hz)

    def required_gate_range_m(self) -> tuple[float, float]:
        """Slant ranges the scene needs: object tops below the aperture to the far workspace corner."""
        z0 = self.cfg.scan.z0_m
        ws = self.cfg.workspace
        near = z0 - ws.max_object_height_m
        lx, ly = self.aperture_size_m
        hx, hy = ws.table_size_m[0] / 2, ws.table_size_m[1] / 2
        far = float(np.sqrt(z0 ** 2 + (hx + lx / 2) ** 2 + (hy + ly / 2) ** 2))
        return near, far

    # --- link budget ----------------------------------------------------------------------------
    @property
    def frame_bytes(self) -> int:
        return frame_bytes(self.num_channels, self.cfg.gate.num_bins, self.num_chirps)

    @property
    def line_rate_bytes_s(self) -> float:
        return self.cfg.link.data_baud / load_limits()["link"]["bits_per_byte"]

    @property
    def link_load(self) -> float:
        """Share of the data UART's line rate the frame stream uses."""
        return self.frame_bytes * self.frame_rate_hz / self.line_rate_bytes_s

    def airtime_s(self, nbytes: int) -> float:
        """UART airtime of ``nbytes`` (bytes × 10 / baud for 8N1)."""
        return nbytes * load_limits()["link"]["bits_per_byte"] / self.cfg.link.data_baud

    def max_gate_bins(self) -> int:
        """Largest gate that fits the link budget at this frame rate and baud rate, at most the firmware's
        gate.max_bins (as the firmware's sensorStart check computes it)."""
        lim = load_limits()
        budget = lim["link"]["budget_fraction"] * self.line_rate_bytes_s / self.frame_rate_hz
        m = 0
        while m < lim["gate"]["max_bins"] and frame_bytes(self.num_channels, m + 1, self.num_chirps) <= budget:
            m += 1
        return m


def derive(cfg: Config) -> Derived:
    return Derived(cfg)
