"""Simulated scenes for the emulator: the scan simulator's ADC frames and arm path as a
:class:`fusegrasp.emulate.ScanPlan`.

The host's emulator plays a plan; this module makes one from a simulated scene and announces the scenes
as the ``fusegrasp.scene_sources`` entry points (``pyproject.toml``), so ``fusegrasp emulate --scene``
offers them when the simulator is installed.
"""
from __future__ import annotations

import numpy as np

from fusegrasp.emulate.emulator import ScanPlan

from . import scenarios
from .sim import HardwareErrors, SimClocks, simulate_scan

__all__ = ["simulate_for_emulation", "bowls", "point", "empty"]


def simulate_for_emulation(cfg, scene, *, seed: int = 0, noise: bool = True, workers: int = 2,
                           errors=None, spacing_m: float | None = None) -> ScanPlan:
    """Simulate a scan on the ADC path with an ideal device clock (the emulator's clock is the host's);
    ``spacing_m``: the scene's facet spacing (default the simulator's λ/2)."""
    clocks = SimClocks(radar_drift_ppm=0.0, tick_jitter_s=0.0, radar_arm_latency_s=0.0, arm_latency_s=0.0,
                       host_jitter_s=0.0)
    errors = errors if errors is not None else HardwareErrors(clocks=clocks)
    res = simulate_scan(cfg, scene, path="adc", errors=errors, rng=np.random.default_rng(seed), noise=noise,
                        workers=workers, spacing_m=spacing_m)
    c = errors.clocks
    traj = res.trajectory
    return ScanPlan(cfg, res.adc, traj.position, c.radar_start_s,
                    (c.arm_start_s, traj.duration_s + c.arm_stop_after_s), result=res,
                    meta={"source": "simulation", "seed": seed, "frames": int(res.adc.shape[0])})


# the scene sources: (cfg, seed) -> ScanPlan
def bowls(cfg, *, seed: int = 0) -> ScanPlan:
    """A plastic and a glass bowl on the table (the demo scene)."""
    return simulate_for_emulation(cfg, scenarios.bowls_scene(), seed=seed)


def point(cfg, *, seed: int = 0) -> ScanPlan:
    """A point reflector over the table (calibration)."""
    return simulate_for_emulation(cfg, scenarios.calibration_scene(), seed=seed)


def empty(cfg, *, seed: int = 0) -> ScanPlan:
    """The bare table (background)."""
    return simulate_for_emulation(cfg, scenarios.empty_scene(), seed=seed)
