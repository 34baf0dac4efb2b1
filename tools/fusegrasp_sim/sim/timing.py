"""Arm trajectory (serpentine raster) and the clocks of a simulated scan (docs/design.md §3 "Timing").

Time bases
----------
* **true time** ``t`` (s): the simulator's physical time, t = 0 when the arm starts its scan motion
  (the settle hold before it included). The host clock is true time plus ``host_epoch_s`` (the
  host is the reference: no drift).
* **radar device clock**: a 64-bit tick counter at ``tick_rate_hz`` · (1 + ppm·1e-6) true Hz (never
  assume 200 MHz elsewhere: the rate travels with every frame). Frames start every
  ``round(frame_period · tick_rate)`` ticks of that counter, so their true period drifts with it.
* **arm clock**: ``arm_time = arm_clock_offset_s + (1 + arm ppm·1e-6) · t``; the arm samples its pose
  every 1/``arm_rate_hz`` on its own clock.

Host receive times
------------------
* radar frame k: ``host_epoch + t_k + radar_latency + airtime_k + jitter`` with ``radar_latency =
  arm_latency_s + radar_arm_latency_s`` (everything from the frame-start instant to the first byte
  at the host), airtime = bytes × 10 / baud (8N1), jitter ≥ 0 uniform in [0, host_jitter_s]; frames
  do not overlap on the UART.
* arm sample j: ``host_epoch + t_j + arm_latency_s + jitter``.

So after a host maps both device clocks onto host time (receive time − airtime, lower envelope), the
radar stream lags the arm stream by ``radar_arm_latency_s`` (the δt that docs/design.md §3 says must be
estimated from the data).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusegrasp.config import Config, derive

__all__ = ["Trajectory", "serpentine_trajectory", "SimClocks", "Timeline", "simulate_timing"]


# -------------------------------------------------------------------------------------- trajectory
@dataclass(frozen=True)
class Trajectory:
    """Piecewise-analytic arm trajectory of the radar origin, plus a sampled copy.

    Each segment s covers ``[t0[s], t0[s] + T[s])`` with, for local time τ,
    ``p(τ) = p0 + a τ + b sin(π τ / T) + c (1 − cos(π τ / T))`` (vectors a, b, c, m, m/s): holds,
    constant-speed lines, raised-cosine accelerations and U-turns are all of this form, so position,
    velocity and acceleration are exact and continuous in position and velocity.

    Attributes
    ----------
    t0_s, dur_s : (S,) float
    p0_m, a_m_s, b_m, c_m : (S, 3) float
    kind : (S,) str — 'hold', 'accel', 'line', 'turn', 'decel'
    pass_index : (S,) int — pass number for 'line' segments, −1 otherwise
    direction : (S,) int — +1 / −1 along x for 'line' segments, 0 otherwise
    t_s : (n,) float — sample times (rate ``rate_hz``), from 0 to ``duration_s``
    xyz_m : (n, 3) float — positions at ``t_s``
    rate_hz : float
    """
    t0_s: np.ndarray
    dur_s: np.ndarray
    p0_m: np.ndarray
    a_m_s: np.ndarray
    b_m: np.ndarray
    c_m: np.ndarray
    kind: tuple
    pass_index: np.ndarray
    direction: np.ndarray
    t_s: np.ndarray
    xyz_m: np.ndarray
    rate_hz: float

    @property
    def duration_s(self) -> float:
        return float(self.t0_s[-1] + self.dur_s[-1])

    def _seg(self, t):
        t = np.asarray(t, float)
        s = np.clip(np.searchsorted(self.t0_s, t, side="right") - 1, 0, len(self.t0_s) - 1)
        tau = np.clip(t - self.t0_s[s], 0.0, self.dur_s[s])
        return s, tau

    def position(self, t: np.ndarray) -> np.ndarray:
        """Positions (…, 3) in m at true times ``t`` (s); held constant outside [0, duration]."""
        s, tau = self._seg(t)
        w = (np.pi / self.dur_s[s])[..., None]
        tau = tau[..., None]
        return self.p0_m[s] + self.a_m_s[s] * tau + self.b_m[s] * np.sin(w * tau) + self.c_m[s] * (1 - np.cos(w * tau))

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """Velocities (…, 3) in m/s (zero outside [0, duration])."""
        t = np.asarray(t, float)
        s, tau = self._seg(t)
        w = (np.pi / self.dur_s[s])[..., None]
        tau = tau[..., None]
        v = self.a_m_s[s] + self.b_m[s] * w * np.cos(w * tau) + self.c_m[s] * w * np.sin(w * tau)
        inside = ((t >= 0) & (t <= self.duration_s))[..., None]
        return np.where(inside, v, 0.0)

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        """Accelerations (…, 3) in m/s²."""
        s, tau = self._seg(t)
        w = (np.pi / self.dur_s[s])[..., None]
        tau = tau[..., None]
        return -self.b_m[s] * w ** 2 * np.sin(w * tau) + self.c_m[s] * w ** 2 * np.cos(w * tau)

    def pass_of(self, t: np.ndarray) -> np.ndarray:
        """Pass number at times ``t`` (−1 outside the constant-speed lines)."""
        s, _ = self._seg(t)
        return np.where((np.asarray(t) >= 0) & (np.asarray(t) <= self.duration_s), self.pass_index[s], -1)

    def line_intervals(self) -> list[tuple[int, int, float, float]]:
        """(pass, direction, t_start, t_end) of every constant-speed pass."""
        return [(int(self.pass_index[s]), int(self.direction[s]), float(self.t0_s[s]),
                 float(self.t0_s[s] + self.dur_s[s])) for s in range(len(self.kind)) if self.kind[s] == "line"]


def serpentine_trajectory(cfg: Config, *, rate_hz: float = 1000.0, line_margin_frames: float = 2.0,
                          check_workspace: bool = True) -> Trajectory:
    """The serpentine scan raster of ``cfg`` (docs/design.md §3), sampled at ``rate_hz``.

    Passes run along x at ``derive(cfg).scan_speed_m_s`` (one frame per dx), alternately +x and −x,
    at the pass y positions ``pass_y_m`` and height ``scan.z0_m``. Each constant-speed line covers the
    aperture's x positions (phase-centre x offsets removed) plus ``line_margin_frames`` frame
    intervals at each end. Between passes a U-turn of duration ``T = max(scan.turn_time_s,
    π v / a_max)`` reverses x with a raised-cosine velocity ``v cos(π τ / T)`` (peak acceleration
    π v / T, overshoot v T / π) while y steps by the pass pitch with ``(1 − cos(π τ / T)) / 2``.
    The scan starts and ends with a raised-cosine acceleration from / to rest (peak acceleration
    ≤ a_max) and holds of ``scan.settle_time_s``.

    Parameters
    ----------
    cfg : Config
    rate_hz : float
        Sampling rate of the returned ``t_s``/``xyz_m`` (Hz); the arm's pose stream rate.
    line_margin_frames : float
        Constant-speed run beyond the first and last aperture positions, in frame intervals.
    check_workspace : bool
        Raise ValueError if the path leaves ``workspace`` or breaks its speed/acceleration limits.

    Returns
    -------
    Trajectory
    """
    d = derive(cfg)
    sc, ws = cfg.scan, cfg.workspace
    v = d.scan_speed_m_s
    amax, vmax = ws.max_accel_m_s2, ws.max_speed_m_s
    if v > vmax:
        raise ValueError(f"scan speed {v:.4f} m/s exceeds workspace.max_speed_m_s {vmax}")
    pc = d.phase_centres_m
    x_lo = d.aperture_x_m[0] - pc[:, 0].mean() - line_margin_frames * d.dx_m
    x_hi = d.aperture_x_m[-1] - pc[:, 0].mean() + line_margin_frames * d.dx_m
    y = d.pass_y_m
    z = sc.z0_m
    T_turn = max(sc.turn_time_s, np.pi * v / amax)
    if len(y) > 1:
        step = float(np.max(np.abs(np.diff(y))))
        T_turn = max(T_turn, np.pi * np.sqrt(step / (2 * amax)))
    T_acc = max(np.pi * v / (2 * amax), 0.25 * T_turn)
    L_line = x_hi - x_lo
    T_line = L_line / v

    segs = []   # (kind, dur, p0, a, b, c, pass, dir)

    def add(kind, dur, p0, a=(0, 0, 0), b=(0, 0, 0), c=(0, 0, 0), pi=-1, di=0):
        segs.append((kind, float(dur), np.asarray(p0, float), np.asarray(a, float), np.asarray(b, float),
                     np.asarray(c, float), pi, di))

    x_start = x_lo - v * T_acc / 2
    p = np.array([x_start, y[0], z])
    add("hold", max(sc.settle_time_s, 1e-3), p)
    add("accel", T_acc, p, a=(v / 2, 0, 0), b=(-v * T_acc / (2 * np.pi), 0, 0))
    p = np.array([x_lo, y[0], z])
    for i in range(len(y)):
        sgn = 1 if i % 2 == 0 else -1
        add("line", T_line, p, a=(sgn * v, 0, 0), pi=i, di=sgn)
        p = p + np.array([sgn * L_line, 0, 0])
        if i + 1 < len(y):
            dy = y[i + 1] - y[i]
            add("turn", T_turn, p, b=(sgn * v * T_turn / np.pi, 0, 0), c=(0, dy / 2, 0))
            p = p + np.array([0, dy, 0])
    sgn = 1 if (len(y) - 1) % 2 == 0 else -1
    add("decel", T_acc, p, a=(sgn * v / 2, 0, 0), b=(sgn * v * T_acc / (2 * np.pi), 0, 0))
    p = p + np.array([sgn * v * T_acc / 2, 0, 0])
    add("hold", max(sc.settle_time_s, 1e-3), p)

    dur = np.array([s[1] for s in segs])
    t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    traj = Trajectory(t0, dur, np.array([s[2] for s in segs]), np.array([s[3] for s in segs]),
                      np.array([s[4] for s in segs]), np.array([s[5] for s in segs]),
                      tuple(s[0] for s in segs), np.array([s[6] for s in segs]), np.array([s[7] for s in segs]),
                      np.zeros(0), np.zeros((0, 3)), float(rate_hz))
    n = int(np.floor(traj.duration_s * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    traj = Trajectory(traj.t0_s, traj.dur_s, traj.p0_m, traj.a_m_s, traj.b_m, traj.c_m, traj.kind,
                      traj.pass_index, traj.direction, t, traj.position(t), float(rate_hz))
    if check_workspace:
        _check_limits(traj, cfg)
    return traj


def _check_limits(traj: Trajectory, cfg: Config) -> None:
    ws = cfg.workspace
    xyz = traj.xyz_m
    for ax, (lo, hi), name in zip(range(3), (ws.x_m, ws.y_m, ws.z_m), "xyz"):
        if xyz[:, ax].min() < lo - 1e-9 or xyz[:, ax].max() > hi + 1e-9:
            raise ValueError(f"scan path leaves the workspace along {name}: "
                             f"[{xyz[:, ax].min():.4f}, {xyz[:, ax].max():.4f}] m vs [{lo}, {hi}] m")
    t = np.linspace(0, traj.duration_s, max(len(traj.t_s), 2000))
    vmax = np.linalg.norm(traj.velocity(t), axis=-1).max()
    amax = np.linalg.norm(traj.acceleration(t), axis=-1).max()
    if vmax > ws.max_speed_m_s * (1 + 1e-9):
        raise ValueError(f"scan path speed {vmax:.4f} m/s exceeds workspace.max_speed_m_s {ws.max_speed_m_s}")
    if amax > ws.max_accel_m_s2 * 1.05:
        raise ValueError(f"scan path acceleration {amax:.3f} m/s² exceeds workspace.max_accel_m_s2 {ws.max_accel_m_s2}")


# ------------------------------------------------------------------------------------------ clocks
@dataclass(frozen=True)
class SimClocks:
    """Clocks, latencies and jitter of a simulated scan (see the module docstring).

    Parameters
    ----------
    tick_rate_hz : int
        Nominal device tick rate (Hz); reported in every frame. The R4F PMU: 200 MHz.
    radar_drift_ppm : float
        Device oscillator error: ticks advance at tick_rate · (1 + ppm·1e-6) per true second.
    first_frame_ticks : int
        Device tick count at the start of the first frame (64-bit; > 2³² by default so 32-bit
        truncation shows).
    first_frame_number : int
        Frame counter of the first frame.
    radar_start_s : float
        True time of the first frame's start (s; negative: the radar runs before the arm moves).
    radar_stop_after_s : float
        The radar keeps framing this long after the trajectory ends (s).
    tick_jitter_s : float
        Std of the frame-start timestamp readout (s, Gaussian, rounded to ticks).
    arm_rate_hz : float
        Arm pose stream rate on the arm's clock (Hz).
    arm_clock_offset_s : float
        Arm clock reading at true time 0 (s).
    arm_drift_ppm : float
        Arm clock rate error (ppm).
    arm_start_s, arm_stop_after_s : float
        Pose stream from true time ``arm_start_s`` to ``arm_stop_after_s`` after the trajectory ends.
    arm_latency_s : float
        Fixed transport delay of a pose sample to the host (s) (paper: 0.24 ms round trip).
    radar_arm_latency_s : float
        Extra fixed delay of the radar stream over the arm stream (s): the δt left after clock mapping.
    host_epoch_s : float
        Host clock reading at true time 0 (s).
    host_jitter_s : float
        Receive-time jitter, uniform in [0, host_jitter_s] (s), both streams.
    """
    tick_rate_hz: int = 200_000_000
    radar_drift_ppm: float = 25.0
    first_frame_ticks: int = 5_000_000_000
    first_frame_number: int = 1
    radar_start_s: float = -0.5
    radar_stop_after_s: float = 0.3
    tick_jitter_s: float = 0.0
    arm_rate_hz: float = 1000.0
    arm_clock_offset_s: float = 1234.5
    arm_drift_ppm: float = -15.0
    arm_start_s: float = -0.05
    arm_stop_after_s: float = 0.05
    arm_latency_s: float = 0.24e-3
    radar_arm_latency_s: float = 8e-3
    host_epoch_s: float = 1000.0
    host_jitter_s: float = 0.3e-3

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass
class Timeline:
    """Timestamps of every radar frame and arm sample of a simulated session.

    Radar (n frames): ``frame_number`` (uint32 counter, int64 here), ``device_ticks`` (uint64, reported
    frame start), ``t_true_s`` (true frame start), ``chirp_t_true_s`` (n, n_chirps) true mid-sampling
    time of every chirp, ``host_time_s`` (receive time of the frame's last byte), ``airtime_s`` (n,),
    ``nbytes`` (n,). ``tick_rate_hz``, ``chirp_offsets_ticks`` (n_chirps,).
    Arm (m samples): ``seq``, ``arm_time_s`` (arm clock), ``arm_t_true_s``, ``arm_host_time_s``.
    """
    frame_number: np.ndarray
    device_ticks: np.ndarray
    t_true_s: np.ndarray
    chirp_t_true_s: np.ndarray
    host_time_s: np.ndarray
    airtime_s: np.ndarray
    nbytes: np.ndarray
    tick_rate_hz: int
    chirp_offsets_ticks: np.ndarray
    seq: np.ndarray
    arm_time_s: np.ndarray
    arm_t_true_s: np.ndarray
    arm_host_time_s: np.ndarray


def simulate_timing(cfg: Config, duration_s: float, clocks: SimClocks, rng: np.random.Generator, *,
                    frame_bytes: int | None = None) -> Timeline:
    """Radar frame and arm sample timestamps for a session whose motion lasts ``duration_s``.

    Parameters
    ----------
    cfg : Config
        Frame period, chirp timing, baud rate.
    duration_s : float
        Trajectory duration (s); the radar runs from ``clocks.radar_start_s`` to
        ``duration_s + clocks.radar_stop_after_s``, the arm from ``clocks.arm_start_s`` to
        ``duration_s + clocks.arm_stop_after_s``.
    clocks : SimClocks
    rng : numpy.random.Generator
        Jitter draws.
    frame_bytes : int, optional
        Wire size of a frame (default: ``derive(cfg).frame_bytes``).

    Returns
    -------
    Timeline
    """
    d = derive(cfg)
    rate = int(clocks.tick_rate_hz)
    true_rate = rate * (1 + clocks.radar_drift_ppm * 1e-6)
    period_ticks = int(round(cfg.chirp.frame_period_ms * 1e-3 * rate))
    t_end = duration_s + clocks.radar_stop_after_s
    n_frames = int(np.floor((t_end - clocks.radar_start_s) * true_rate / period_ticks)) + 1
    k = np.arange(n_frames, dtype=np.int64)
    ticks_exact = clocks.first_frame_ticks + k * period_ticks
    t_true = clocks.radar_start_s + (k * period_ticks) / true_rate
    jit = np.round(rng.normal(0.0, clocks.tick_jitter_s, n_frames) * rate).astype(np.int64) if clocks.tick_jitter_s > 0 \
        else np.zeros(n_frames, np.int64)
    device_ticks = (ticks_exact + jit).astype(np.uint64)
    p = cfg.profile
    chirp_period_s = (p.idle_time_us + p.ramp_end_time_us) * 1e-6
    offsets = np.round(np.arange(d.num_chirps) * chirp_period_s * rate).astype(np.int64)
    mid_sampling_s = (p.adc_start_time_us * 1e-6 + p.num_adc_samples / (2 * d.sample_rate_hz))
    chirp_t = t_true[:, None] + offsets[None, :] / true_rate + mid_sampling_s
    nb = int(frame_bytes if frame_bytes is not None else d.frame_bytes)
    air = d.airtime_s(nb)
    latency = clocks.arm_latency_s + clocks.radar_arm_latency_s
    start_tx = t_true + latency + rng.uniform(0.0, clocks.host_jitter_s, n_frames)
    # the UART sends one frame after another: a frame cannot start before the previous one ended
    end = np.empty(n_frames)
    prev = -np.inf
    for i in range(n_frames):
        prev = max(start_tx[i], prev) + air
        end[i] = prev
    host = clocks.host_epoch_s + end

    arm_a0 = clocks.arm_clock_offset_s + clocks.arm_start_s * (1 + clocks.arm_drift_ppm * 1e-6)
    arm_a0 = np.ceil(arm_a0 * clocks.arm_rate_hz) / clocks.arm_rate_hz
    arm_t_end = duration_s + clocks.arm_stop_after_s
    arm_a1 = clocks.arm_clock_offset_s + arm_t_end * (1 + clocks.arm_drift_ppm * 1e-6)
    m = int(np.floor((arm_a1 - arm_a0) * clocks.arm_rate_hz)) + 1
    j = np.arange(m)
    arm_time = arm_a0 + j / clocks.arm_rate_hz
    arm_true = (arm_time - clocks.arm_clock_offset_s) / (1 + clocks.arm_drift_ppm * 1e-6)
    arm_host = clocks.host_epoch_s + arm_true + clocks.arm_latency_s + rng.uniform(0.0, clocks.host_jitter_s, m)
    return Timeline(frame_number=(clocks.first_frame_number + k).astype(np.int64), device_ticks=device_ticks,
                    t_true_s=t_true, chirp_t_true_s=chirp_t, host_time_s=host, airtime_s=np.full(n_frames, air),
                    nbytes=np.full(n_frames, nb), tick_rate_hz=rate, chirp_offsets_ticks=offsets,
                    seq=j.astype(np.int64), arm_time_s=arm_time, arm_t_true_s=arm_true, arm_host_time_s=arm_host)
