"""A whole simulated scan: trajectory + clocks + forward model → frames, poses, truth; and its session file.

The physics (:mod:`.signal`) and timing (:mod:`.timing`) are independent of the session and wire
modules; only :func:`write_session` imports ``fusegrasp.session``, ``fusegrasp.wire`` and
``fusegrasp.radar.gated``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fusegrasp.config import Config, RangePhaseComp, derive

from .frontend import FrontEnd, HardwareErrors, ModelOptions
from .scene import CompiledScene, Scene, default_facet_spacing_m
from .signal import adc_samples, gated_samples
from .timing import Timeline, Trajectory, serpentine_trajectory, simulate_timing

__all__ = ["POSE_DTYPE", "ScanResult", "simulate_scan", "write_session"]

#: the arm pose record (same fields and layout as ``fusegrasp.session.POSE_DTYPE``)
POSE_DTYPE = np.dtype([("seq", "<u4"), ("arm_time_s", "<f8"), ("host_time_s", "<f8"),
                       ("xyz_m", "<f8", (3,)), ("quat_wxyz", "<f8", (4,))])


@dataclass
class ScanResult:
    """Everything a simulated scan produced.

    Attributes
    ----------
    cfg : Config
    path : {'gated', 'adc'}
    timeline : Timeline
        Per-frame ``frame_number``, ``device_ticks`` (uint64), ``host_time_s``, ``airtime_s``,
        ``nbytes``, ``tick_rate_hz``, ``chirp_offsets_ticks``; per arm sample ``seq``, ``arm_time_s``,
        ``arm_host_time_s``; and the true times.
    gated : (n_frames, n_channels, M) complex or None
        Gated wavenumber samples ≈ w[n_i] x[n_i] (ADC counts), path 'gated'.
    adc : (n_frames, n_chirps, n_rx, N, 2) int16 or None
        Raw ADC I/Q, path 'adc'.
    saturated : (n_frames,) bool
    poses : structured (n_poses,) :data:`POSE_DTYPE`
        The arm's reported pose stream (orientation identity: the radar frame is the world's).
    radar_xyz_m : (n_frames, n_chirps, 3) float
        True radar-frame origin at every chirp's sampling midpoint (truth).
    trajectory : Trajectory
    truth : dict
        JSON-ready ground truth (scene, errors, clocks, front end, model options, noise level).
    frame_indices : (n_simulated,) int
        Indices of the timeline's frames that were simulated (all by default).
    """
    cfg: Config
    path: str
    timeline: Timeline
    gated: np.ndarray | None
    adc: np.ndarray | None
    saturated: np.ndarray
    poses: np.ndarray
    radar_xyz_m: np.ndarray
    trajectory: Trajectory
    truth: dict = field(default_factory=dict)
    frame_indices: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return len(self.radar_xyz_m)


def simulate_scan(cfg: Config, scene: Scene | CompiledScene, *, path: str = "gated",
                  errors: HardwareErrors | None = None, rng: np.random.Generator,
                  frontend: FrontEnd = FrontEnd(), options: ModelOptions = ModelOptions(),
                  trajectory: Trajectory | None = None, frame_indices: np.ndarray | None = None,
                  noise: bool = True, coupling: bool = True, workers: int = 1,
                  spacing_m: float | None = None) -> ScanResult:
    """Simulate a serpentine scan of ``scene``.

    Parameters
    ----------
    cfg : Config
        Radar profile, chirps, antennas, scan raster, gate, processing, link.
    scene : Scene or CompiledScene
        Compiled here at ``spacing_m`` if a :class:`Scene`.
    path : {'gated', 'adc'}
        'gated': the M gated wavenumber samples per channel (what the host rebuilds from the wire
        frames); 'adc': raw ADC frames (what the firmware sees).
    errors : HardwareErrors, optional
        Channel gains/delays, position noise and clocks (default: none, default clocks).
    rng : numpy.random.Generator
        All random draws (jitter, position noise, thermal noise).
    frontend : FrontEnd
    options : ModelOptions
    trajectory : Trajectory, optional
        Default :func:`~.timing.serpentine_trajectory` (cfg).
    frame_indices : array of int, optional
        Simulate only these frames of the timeline (benchmarks, quick looks); timing and poses
        are still produced for the whole session.
    noise : bool
        Thermal noise.
    coupling : bool
        TX→RX coupling (ADC path only; it lies outside the gate).
    workers : int
        Threads for the forward model.
    spacing_m : float, optional
        Facet spacing (default λ/2 at the top of the band).

    Returns
    -------
    ScanResult
    """
    if path not in ("gated", "adc"):
        raise ValueError(f"path must be 'gated' or 'adc', got {path!r}")
    d = derive(cfg)
    errors = errors if errors is not None else HardwareErrors()
    clocks = errors.clocks
    traj = trajectory if trajectory is not None else serpentine_trajectory(cfg, rate_hz=clocks.arm_rate_hz)
    tl = simulate_timing(cfg, traj.duration_s, clocks, rng)
    n = len(tl.t_true_s)
    xyz = traj.position(tl.chirp_t_true_s)                     # (n, n_chirps, 3)
    if errors.position_noise_std_m > 0:
        xyz = xyz + rng.normal(0.0, errors.position_noise_std_m, (n, 1, 3))
    sel = np.arange(n) if frame_indices is None else np.asarray(frame_indices, int)
    if isinstance(scene, Scene):
        spacing = spacing_m or default_facet_spacing_m(float(d.freqs_hz.max()))
        compiled = scene.compile(spacing)
        scene_dict = scene.to_dict()
    else:
        compiled = scene
        scene_dict = None
    gated = adc = None
    saturated = np.zeros(len(sel), bool)
    if path == "gated":
        gated = gated_samples(cfg, compiled, xyz[sel], rng=rng, frontend=frontend, options=options, errors=errors,
                              noise=noise, workers=workers)
    else:
        adc, saturated = adc_samples(cfg, compiled, xyz[sel], rng=rng, frontend=frontend, options=options,
                                     errors=errors, noise=noise, coupling=coupling, workers=workers)
    arm_xyz = traj.position(tl.arm_t_true_s)
    if errors.pose_report_noise_std_m > 0:
        arm_xyz = arm_xyz + rng.normal(0.0, errors.pose_report_noise_std_m, arm_xyz.shape)
    poses = np.zeros(len(tl.seq), POSE_DTYPE)
    poses["seq"] = tl.seq
    poses["arm_time_s"] = tl.arm_time_s
    poses["host_time_s"] = tl.arm_host_time_s
    poses["xyz_m"] = arm_xyz
    poses["quat_wxyz"] = (1.0, 0.0, 0.0, 0.0)
    truth = {
        "simulator": "fusegrasp_sim.sim",
        "path": path,
        "scene": scene_dict,
        "num_facets": compiled.num_facets,
        "facet_spacing_m": compiled.spacing_m,
        "errors": errors.to_dict(d.num_channels, f_ref_hz=d.centre_freq_hz),
        "frontend": frontend.to_dict(),
        "options": options.to_dict(),
        "noise": bool(noise),
        "noise_rms_counts_per_sample": frontend.noise_rms_counts(d.sample_rate_hz),
        "radar_arm_latency_s": clocks.radar_arm_latency_s,
        "trajectory": {"duration_s": traj.duration_s, "passes": traj.line_intervals()},
        "frames": {"frame_number": tl.frame_number[sel], "t_true_s": tl.t_true_s[sel],
                   "radar_xyz_m": xyz[sel]},
    }
    return ScanResult(cfg, path, tl, gated, adc, saturated, poses, xyz[sel], traj, truth, sel)


def write_session(result: ScanResult, path: str | Path, *, metadata: dict | None = None,
                  wire_from_adc: bool = False, truth: bool = True, comp: RangePhaseComp | None = None) -> Path:
    """Write a simulated scan as a session file (MCAP, docs/session-format.md).

    Gated path: each frame's gated samples are turned into the firmware's gated FFT bins
    (``fusegrasp.radar.gated.wavenumber_to_gated_bins``), encoded (``fusegrasp.wire.encode_frame``:
    int16 with a block exponent) and written with their host receive and device times. ADC path:
    raw ADC frames (``write_adc_frame``; host time = the simulated receive time of that frame's
    processed output); with ``wire_from_adc`` also wire frames from the host's reference chain
    (DC removal, S-G, window, FFT, gate). Then the arm poses and (``truth``) the ground truth.

    Parameters
    ----------
    result : ScanResult
    path : str or Path
        Output ``.mcap`` file.
    metadata : dict, optional
        Extra strings for the session metadata record.
    wire_from_adc : bool
    truth : bool
        Write the /truth message.
    comp : RangePhaseComp, optional
        The ``compRangeBiasAndRxChanPhase`` a device would have been sent (default identity, what
        ``to_cfg_lines`` sends); its gains are applied to the wire frames (gated path, or
        ``wire_from_adc``) as the device does, and given, the session records the TI ``.cfg`` that holds it.

    Returns
    -------
    Path
    """
    from fusegrasp.radar.gated import range_gate, wavenumber_to_gated_bins
    from fusegrasp.session import SessionWriter
    from fusegrasp.wire import encode_frame

    cfg = result.cfg
    d = derive(cfg)
    tl = result.timeline
    sel = result.frame_indices if result.frame_indices is not None else np.arange(result.n_frames)
    first_bin = cfg.gate.first_bin
    meta = {"source": "fusegrasp_sim.sim", "path": result.path}
    meta.update(metadata or {})
    path = Path(path)
    rate = int(tl.tick_rate_hz)
    offsets = [int(o) for o in tl.chirp_offsets_ticks]

    def wire_frames(bins_all):
        for j, k in enumerate(sel):
            ticks = int(tl.device_ticks[k])
            wire = encode_frame(int(tl.frame_number[k]), ticks, rate, offsets, first_bin, bins_all[j])
            w.write_radar_frame(wire, float(tl.host_time_s[k]), ticks / rate)

    with SessionWriter(path, config=cfg, metadata=meta) as w:
        if comp is not None:
            from fusegrasp.config import to_cfg_lines

            w.write_ti_cfg(to_cfg_lines(cfg, comp))
        if result.path == "gated":
            bins = wavenumber_to_gated_bins(result.gated, first_bin, d.num_samples, axis=-1)
            if comp is not None:
                bins = bins * comp.device_gains(cfg.chirp.tx_order)[None, :, None]
            wire_frames(bins)
        else:
            for j, k in enumerate(sel):
                w.write_adc_frame(result.adc[j], int(tl.frame_number[k]), int(tl.device_ticks[k]), rate,
                                  float(tl.host_time_s[k]), saturated=bool(result.saturated[j]))
            if wire_from_adc:
                from fusegrasp.radar.filtering import fast_time_filter

                from .signal import adc_to_complex
                x = adc_to_complex(result.adc)                      # (F, n_chirps, n_rx, N)
                x = fast_time_filter(x, cfg.processing.sg_window_length, cfg.processing.sg_polyorder)
                bins = range_gate(x, first_bin, cfg.gate.num_bins, window=d.window())
                n_tx = len(cfg.chirp.tx_order)
                F, nch, nrx, M = bins.shape
                bins = bins.reshape(F, nch // n_tx, n_tx, nrx, M).mean(axis=1).reshape(F, n_tx * nrx, M)
                # the channel gains as the device applies them (Q15: "1 0" is 32767/32768), so these
                # frames are what a device configured with the same compRangeBiasAndRxChanPhase streams
                bins = bins * (comp or RangePhaseComp()).device_gains(cfg.chirp.tx_order)[None, :, None]
                wire_frames(bins)
        w.write_poses(result.poses)
        if truth:
            w.write_truth(result.truth)
    return path
