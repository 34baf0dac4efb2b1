"""Radar front end (link budget, antenna pattern, TX→RX coupling, noise, ADC) and injected hardware errors.

Link budget (radar equation in field form). A scatterer with amplitude ``a`` (m; ``|a|² = σ/4π``)
gives at the ADC the complex amplitude, in ADC counts,

    x = S · (λ / 4π) · a / (R_t R_r),       S = 32767 · sqrt(P_t G_t G_r / P_fs),

since ``|x/32767|² = P_t G_t G_r λ² σ / ((4π)³ R_t² R_r²) / P_fs`` — the radar equation with the
received power referred to the full-scale input power ``P_fs`` (power at the antenna port that drives
the complex ADC to |x| = 32767). Thermal noise: ``k T0 F_s F`` (W) at the antenna port (complex
sampling, noise bandwidth = F_s, noise figure F), i.e. a complex rms of
``32767 · sqrt(k T0 F_s F / P_fs)`` counts per sample.

Defaults: P_t 12 dBm (docs/references.md), noise figure 12 dB [U] (docs/references.md), antenna gain 7 dBi [U],
pattern cos^1.25 in amplitude (one-way power −6 dB at 55°, docs/references.md's ≈ ±55° field of view) [U],
full scale −20 dBm at the antenna port [U] (puts thermal noise ≈ 5.5 counts rms, a 1 m² target at
0.4 m ≈ −17 dBFS), 16-bit captures (``adc_bits`` 12 emulates the 12-bit RF ADC [U]).
Coupling (docs/references.md: an empty scene shows a near-range peak): per virtual channel a leakage term at
path length ``|tx − rx| + coupling_extra_path_m`` and a radome/board echo at 2·``radome_distance_m``,
levels in dBFS [U].
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .materials import C

__all__ = ["FrontEnd", "ModelOptions", "HardwareErrors", "BOLTZMANN", "delay_for_range_bins"]

BOLTZMANN = 1.380649e-23
FULL_SCALE = 32767.0


@dataclass(frozen=True)
class FrontEnd:
    """Link budget, antenna pattern, coupling, noise and ADC of the radar (units in the names).

    Parameters
    ----------
    tx_power_dbm : float
        Transmit power per TX (dBm). docs/references.md: 12 dBm.
    antenna_gain_dbi : float
        Peak gain of each TX and RX antenna (dBi) [U].
    pattern_exponent : float
        One-way amplitude pattern ``cos(θ)^q`` about boresight (−z) [U].
    noise_figure_db : float
        Receiver noise figure (dB) [U] (docs/references.md ≈ 12 dB).
    temperature_k : float
        Noise temperature (K).
    adc_full_scale_dbm : float
        Power at the antenna port that gives |x| = 32767 counts (dBm) [U].
    adc_bits : int
        Effective ADC bits: samples are rounded to multiples of 2**(16 − adc_bits) counts.
    coupling_dbfs : float
        Level of the direct TX→RX leakage of the closest TX/RX pair (dB re full scale) [U]; other pairs
        scale as λ / (λ + |tx − rx|).
    coupling_extra_path_m : float
        Extra path of the leakage (board traces) added to |tx − rx| (m).
    radome_distance_m : float
        Distance of a radome/enclosure reflection (m); its path is twice this.
    radome_dbfs : float
        Level of that reflection (dBFS).
    """
    tx_power_dbm: float = 12.0
    antenna_gain_dbi: float = 7.0
    pattern_exponent: float = 1.25
    noise_figure_db: float = 12.0
    temperature_k: float = 290.0
    adc_full_scale_dbm: float = -20.0
    adc_bits: int = 16
    coupling_dbfs: float = -15.0
    coupling_extra_path_m: float = 0.03
    radome_distance_m: float = 0.02
    radome_dbfs: float = -30.0

    @property
    def full_scale_w(self) -> float:
        return 10 ** (self.adc_full_scale_dbm / 10) * 1e-3

    @property
    def amplitude_scale(self) -> float:
        """S = 32767 · sqrt(P_t G_t G_r / P_fs): counts per unit of dimensionless field ratio."""
        pt = 10 ** (self.tx_power_dbm / 10) * 1e-3
        g = 10 ** (self.antenna_gain_dbi / 10)
        return FULL_SCALE * np.sqrt(pt * g * g / self.full_scale_w)

    def counts_per_field(self, freqs_hz: np.ndarray) -> np.ndarray:
        """S · λ/(4π) at each frequency: counts per (a / (R_t R_r)) in m⁻¹ (so result × m)."""
        return self.amplitude_scale * C / (4 * np.pi * np.asarray(freqs_hz, float))

    def noise_power_w(self, sample_rate_hz: float) -> float:
        """Thermal noise power k T0 F_s F at the antenna port (W)."""
        return BOLTZMANN * self.temperature_k * sample_rate_hz * 10 ** (self.noise_figure_db / 10)

    def noise_rms_counts(self, sample_rate_hz: float) -> float:
        """Complex rms of the thermal noise per raw ADC sample (counts); per I or Q it is this / √2."""
        return FULL_SCALE * np.sqrt(self.noise_power_w(sample_rate_hz) / self.full_scale_w)

    def quantum_counts(self) -> float:
        """Rounding step of the samples (counts)."""
        return float(2 ** (16 - int(self.adc_bits)))

    def coupling_terms(self, tx_rx_offsets_m: tuple[np.ndarray, np.ndarray], centre_freq_hz: float):
        """Per-channel coupling terms: path lengths (n_ch, 2) m and complex amplitudes (n_ch, 2) counts.

        Parameters
        ----------
        tx_rx_offsets_m : ((n_ch, 3), (n_ch, 3))
            TX and RX antenna positions of every virtual channel in the radar frame (m).
        centre_freq_hz : float
            Frequency at which the relative levels are set (Hz).
        """
        tx, rx = (np.asarray(a, float) for a in tx_rx_offsets_m)
        lam = C / centre_freq_hz
        d = np.linalg.norm(tx - rx, axis=-1)
        paths = np.stack([d + self.coupling_extra_path_m, np.full_like(d, 2 * self.radome_distance_m) + d], -1)
        lvl = np.stack([10 ** (self.coupling_dbfs / 20) * lam / (lam + d),
                        np.full_like(d, 10 ** (self.radome_dbfs / 20))], -1)
        # a fixed, reproducible phase per channel (board layout), not random per run
        phase = np.stack([np.pi * (0.5 + 0.37 * np.arange(len(d))), np.pi * (1.0 + 0.61 * np.arange(len(d)))], -1)
        return paths, FULL_SCALE * lvl * np.exp(1j * phase)

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class ModelOptions:
    """Switches of the scattering model (see docs/simulator.md).

    Parameters
    ----------
    lobe_exponent : float
        Facet amplitude ∝ area · cos^q(angle between facet normal and the TX/RX bisector); q = 1 is
        the physical-optics (Kirchhoff) obliquity factor.
    table_multipath : bool
        Add the image paths of outer facets via the table (TX→facet→table→RX, TX→table→facet→RX,
        TX→table→facet→table→RX).
    table_return : bool
        Add the table's own specular return (image method).
    spreading : bool
        Keep the 1/(R_t R_r) spherical spreading (False: the paper's near-field simplification, every
        scatterer at unit distance — amplitudes then compare with ``a`` directly).
    gate_margin_bins : float
        Gated path: scatterers whose beat bin m = f_b N / F_s lies in
        [b0 − margin, b0 + M − 1 + margin] are kept.
    sg_response : bool
        Gated path: multiply each scatterer by the Savitzky–Golay filter's (real, zero-phase) gain at
        its beat frequency, as the firmware's fast-time S-G applies (config ``processing``).
    """
    lobe_exponent: float = 1.0
    table_multipath: bool = True
    table_return: bool = True
    spreading: bool = True
    gate_margin_bins: float = 0.5
    sg_response: bool = True

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def delay_for_range_bins(fraction: float | np.ndarray, range_bin_m: float) -> np.ndarray:
    """Delay τ (s) that shifts a target by ``fraction`` of a range bin: τ = 2 · fraction · bin / c."""
    return 2 * np.asarray(fraction, float) * range_bin_m / C


def _default_clocks():
    from .timing import SimClocks
    return SimClocks()


@dataclass(frozen=True)
class HardwareErrors:
    """Errors injected into a simulated scan (paper §III-A-2 Eq. 10, docs/design.md §3).

    Parameters
    ----------
    channel_gain : tuple of complex, length n_channels or empty
        Complex gain G_v per virtual channel v = 4 t + r (empty: all 1).
    channel_delay_s : tuple of float, length n_channels or empty
        Residual delay τ_v per channel (s): the channel's samples get ``e^{+j 2π f τ_v}``.
    position_noise_std_m : float
        Std (m, per axis, white per frame) of the radar's true position about the commanded
        trajectory the arm reports (vibration / tracking error the host cannot see).
    pose_report_noise_std_m : float
        Std (m, per axis, white per sample) of the reported 1 kHz arm positions.
    clocks : SimClocks
        Radar and arm clocks, latencies and jitter (:mod:`fusegrasp_sim.sim.timing`).
    """
    channel_gain: tuple = ()
    channel_delay_s: tuple = ()
    position_noise_std_m: float = 0.0
    pose_report_noise_std_m: float = 0.0
    clocks: object = field(default_factory=_default_clocks)

    def gains(self, n_channels: int) -> np.ndarray:
        g = np.asarray(self.channel_gain, complex) if len(self.channel_gain) else np.ones(n_channels, complex)
        if g.shape != (n_channels,):
            raise ValueError(f"channel_gain needs {n_channels} values, got {g.shape}")
        return g

    def delays_s(self, n_channels: int) -> np.ndarray:
        t = np.asarray(self.channel_delay_s, float) if len(self.channel_delay_s) else np.zeros(n_channels)
        if t.shape != (n_channels,):
            raise ValueError(f"channel_delay_s needs {n_channels} values, got {t.shape}")
        return t

    def channel_response(self, freqs_hz: np.ndarray, n_channels: int) -> np.ndarray:
        """(n_channels, nf) complex factor G_v · e^{+j 2π f τ_v}."""
        f = np.asarray(freqs_hz, float)
        return self.gains(n_channels)[:, None] * np.exp(2j * np.pi * f[None, :] * self.delays_s(n_channels)[:, None])

    @classmethod
    def random(cls, rng: np.random.Generator, *, n_channels: int = 8, gain_db_std: float = 1.0,
               phase_std_rad: float = np.pi, delay_bins_std: float = 0.1, range_bin_m: float | None = None,
               **kwargs) -> "HardwareErrors":
        """Random channel errors: gain N(0, gain_db_std) dB, phase N(0, phase_std) rad (uniform when π),
        delay N(0, delay_bins_std) range bins of ``range_bin_m`` (default: the default configuration's
        c / 2B); other fields from ``kwargs``."""
        if range_bin_m is None:
            from fusegrasp.config import default_config, derive
            range_bin_m = derive(default_config()).range_resolution_m
        amp = 10 ** (rng.normal(0.0, gain_db_std, n_channels) / 20)
        if phase_std_rad >= np.pi:
            ph = rng.uniform(-np.pi, np.pi, n_channels)
        else:
            ph = rng.normal(0.0, phase_std_rad, n_channels)
        tau = delay_for_range_bins(rng.normal(0.0, delay_bins_std, n_channels), range_bin_m)
        return cls(channel_gain=tuple(complex(v) for v in amp * np.exp(1j * ph)),
                   channel_delay_s=tuple(float(v) for v in tau), **kwargs)

    def to_dict(self, n_channels: int = 8, f_ref_hz: float | None = None) -> dict:
        """JSON-ready; with ``f_ref_hz`` also the gain referred to f_ref (G_v e^{j2π f_ref τ_v}),
        the convention of ``fusegrasp.radar.calibration``."""
        g, t = self.gains(n_channels), self.delays_s(n_channels)
        d = {"channel_gain": g, "channel_delay_s": t, "position_noise_std_m": self.position_noise_std_m,
             "pose_report_noise_std_m": self.pose_report_noise_std_m,
             "clocks": self.clocks.to_dict() if hasattr(self.clocks, "to_dict") else None}
        if f_ref_hz is not None:
            d["f_ref_hz"] = f_ref_hz
            d["channel_gain_at_f_ref"] = g * np.exp(2j * np.pi * f_ref_hz * t)
        return d
