"""From synchronised frames to the uniform monostatic aperture that ``rma`` takes.

Steps (docs/design.md §3 "Array and aperture"):

1. ``wavenumber_samples``: gated range bins → M wavenumber samples at ``gate_freqs_hz`` (§3 formula).
2. ``channel_positions``: TX and RX of each virtual channel in world coordinates, from each chirp's pose
   (orientation applied to the antenna offsets).
3. ``to_monostatic``: the bistatic-to-monostatic correction. A channel measures k(|p−tx|+|p−rx|); the
   aperture model wants 2k|p−c| with c = (tx+rx)/2. The difference is evaluated at a reference point
   p0 (the table point below the channel) and removed as a phase, exact at p0 and second order nearby.
4. ``grid_aperture``: each sample goes to the nearest node of the uniform (x, y) grid. What is left of
   its offset is compensated: the mean along-track offset of each aperture row by a band-limited
   (FFT) fractional shift — the dominant term, since a pass's frames land on the grid with one common
   phase — and the height offset by a phase relative to the nadir point.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..config import C, Config, derive
from ..sync.streams import RadarFrames, SyncedScan


@dataclass
class Aperture:
    """Monostatic samples on a uniform grid: ``data`` (ny, nx, nf) at ``x_m`` (nx,), ``y_m`` (ny,), ``freqs_hz``."""
    data: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    freqs_hz: np.ndarray
    z0_m: float                   # mean height of the aperture above the table plane
    filled: np.ndarray            # (ny, nx) bool: grid nodes that received a sample
    rms_offset_m: np.ndarray      # (3,) rms residual offset of the samples from their nodes (x, y, z)

    @property
    def fill_ratio(self) -> float:
        return float(self.filled.mean())


def wavenumber_samples(frames: RadarFrames, cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """(n, 8, M) wavenumber samples and their (M,) frequencies from gated bins."""
    from .gated import gated_bins_to_wavenumber

    d = derive(cfg)
    if frames.first_bin != cfg.gate.first_bin or frames.profiles.shape[-1] != cfg.gate.num_bins:
        raise ValueError(f"frames carry bins {frames.first_bin}+{frames.profiles.shape[-1]} but the configuration's "
                         f"gate is {cfg.gate.first_bin}+{cfg.gate.num_bins}")
    s = gated_bins_to_wavenumber(frames.profiles, frames.first_bin, d.num_samples, axis=-1)
    return s, d.gate_freqs_hz


def channel_positions(scan: SyncedScan, cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """World TX and RX positions (n, 8, 3) of every virtual channel v = 4 t + r."""
    d = derive(cfg)
    tx_local, rx_local = d.channel_tx_rx_m           # (8, 3)
    n_rx = len(d.rx_positions_m)
    chirp_of_channel = np.arange(d.num_channels) // n_rx
    xyz = scan.chirp_xyz_m[:, chirp_of_channel]      # (n, 8, 3)
    q = scan.chirp_quat_wxyz[:, chirp_of_channel]
    rot = Rotation.from_quat(q.reshape(-1, 4)[:, [1, 2, 3, 0]])
    n = xyz.shape[0]
    tx = xyz + rot.apply(np.tile(tx_local, (n, 1))).reshape(n, -1, 3)
    rx = xyz + rot.apply(np.tile(rx_local, (n, 1))).reshape(n, -1, 3)
    return tx, rx


def to_monostatic(samples: np.ndarray, tx_m: np.ndarray, rx_m: np.ndarray, freqs_hz: np.ndarray, *,
                  table_z_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Remove the bistatic excess path at the table point below each phase centre.

    Returns the corrected samples (same shape as ``samples``: (n, 8, nf)) and the phase centres (n, 8, 3).
    """
    c = (tx_m + rx_m) / 2
    p0 = c.copy()
    p0[..., 2] = table_z_m
    excess = (np.linalg.norm(p0 - tx_m, axis=-1) + np.linalg.norm(p0 - rx_m, axis=-1)
              - 2 * np.linalg.norm(p0 - c, axis=-1))                     # (n, 8)
    k = 2 * np.pi * np.asarray(freqs_hz) / C
    return samples * np.exp(-1j * excess[..., None] * k), c


def _fractional_shift(rows: np.ndarray, shift_samples: np.ndarray) -> np.ndarray:
    """Band-limited shift of each row (…, nx, nf) along x by ``shift_samples`` (…,): out[i] = in(i + shift)."""
    nx = rows.shape[-2]
    nfft = 2 * nx
    spec = np.fft.fft(rows, n=nfft, axis=-2)
    kx = np.fft.fftfreq(nfft)
    spec *= np.exp(2j * np.pi * kx[:, None] * shift_samples[..., None, None])
    return np.fft.ifft(spec, axis=-2)[..., :nx, :]


def grid_aperture(samples: np.ndarray, centres_m: np.ndarray, freqs_hz: np.ndarray, cfg: Config, *,
                  table_z_m: float = 0.0) -> Aperture:
    """Place monostatic samples (n, 8, nf) with phase centres (n, 8, 3) on the configuration's grid."""
    d = derive(cfg)
    x, y = d.aperture_x_m, d.aperture_y_m
    nx, ny, nf = len(x), len(y), samples.shape[-1]
    cx = centres_m[..., 0].ravel()
    cy = centres_m[..., 1].ravel()
    cz = centres_m[..., 2].ravel()
    s = samples.reshape(-1, nf)
    ix = np.rint((cx - x[0]) / d.dx_m).astype(int)
    iy = np.rint((cy - y[0]) / d.channel_pitch_m).astype(int)
    ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    ix, iy, s, cx, cy, cz = ix[ok], iy[ok], s[ok], cx[ok], cy[ok], cz[ok]
    z0 = float(np.mean(cz) - table_z_m)
    k = 2 * np.pi * np.asarray(freqs_hz) / C
    # height offset from the mean plane: a path change of 2 Δz at nadir
    s = s * np.exp(-2j * k[None, :] * (cz - table_z_m - z0)[:, None])
    node = iy * nx + ix
    count = np.bincount(node, minlength=nx * ny)
    data = np.zeros((nx * ny, nf), np.complex128)
    np.add.at(data, node, s)
    filled = count > 0
    data[filled] /= count[filled, None]
    data = data.reshape(ny, nx, nf)
    # mean along-track offset per aperture row, in grid samples (signed: sample lies at node + offset)
    dxs = (cx - x[ix]) / d.dx_m
    row_off = np.bincount(iy, weights=dxs, minlength=ny) / np.maximum(np.bincount(iy, minlength=ny), 1)
    data = _fractional_shift(data, -row_off)
    offs = np.stack([cx - x[ix], cy - y[iy], cz - table_z_m - z0])
    resid = offs.copy()
    resid[0] -= row_off[iy] * d.dx_m
    return Aperture(data.astype(np.complex64), x, y, np.asarray(freqs_hz), z0, filled.reshape(ny, nx),
                    np.sqrt(np.mean(resid ** 2, axis=1)))
