"""Standard simulated scenarios, shared by ``make demo``, the imaging tests and the benchmarks.

A *rig* is one simulated radar + arm with fixed hardware errors (channel gains and delays, arm noise,
clocks); every session made with one rig shares them, as scans on one real robot do. The calibration
scan (a corner reflector on a 5 cm stand) and the empty-table scan are made with the same rig as the
object scans, so calibration and background cancellation work as they would on hardware.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fusegrasp.config import Config, default_config, derive

from .sim import Bowl, HardwareErrors, PointTarget, Scene, Table, simulate_scan, write_session
from .sim.timing import SimClocks

#: the demo's two bowls: a 12 cm polypropylene bowl (1 mm wall) and a 10 cm soda-lime glass bowl (3 mm)
PLASTIC_BOWL = dict(radius_m=0.06, height_m=0.055, wall_thickness_m=1.0e-3, material="polypropylene")
GLASS_BOWL = dict(radius_m=0.05, height_m=0.045, wall_thickness_m=3.0e-3, material="soda_lime_glass")
#: calibration reflector: RCS 0.01 m² (a triangular trihedral of ≈ 1.5 cm inner edge at 62 GHz), 5 cm above the table
REFLECTOR = PointTarget.from_rcs((0.0, 0.0, 0.05), 1e-2)


@dataclass(frozen=True)
class Rig:
    cfg: Config
    errors: HardwareErrors

    @classmethod
    def make(cls, seed: int, cfg: Config | None = None, *, position_noise_m: float = 1e-4,
             delay_bins_std: float = 0.1, latency_s: float = 8e-3) -> "Rig":
        """A rig with random channel errors (sub-bin delays), arm noise and an 8 ms radar–arm latency."""
        cfg = cfg or default_config()
        d = derive(cfg)
        rng = np.random.default_rng(seed)
        errors = HardwareErrors.random(rng, n_channels=d.num_channels, delay_bins_std=delay_bins_std,
                                       range_bin_m=d.range_resolution_m, position_noise_std_m=position_noise_m,
                                       clocks=SimClocks(radar_arm_latency_s=latency_s))
        return cls(cfg, errors)

    def with_noise(self, position_noise_m: float) -> "Rig":
        return Rig(self.cfg, replace(self.errors, position_noise_std_m=position_noise_m))

    def scan(self, scene: Scene, path: str | Path, seed: int, **kw) -> Path:
        res = simulate_scan(self.cfg, scene, errors=self.errors, rng=np.random.default_rng(seed), **kw)
        return write_session(res, path, metadata={"seed": str(seed)})


def bowls_scene(plastic_xy=(-0.05, 0.0), glass_xy=(0.07, 0.03), table: bool = True) -> Scene:
    return Scene(objects=(Bowl(tuple(plastic_xy), **PLASTIC_BOWL), Bowl(tuple(glass_xy), **GLASS_BOWL)),
                 table=Table() if table else None)


def calibration_scene(table: bool = True) -> Scene:
    return Scene(points=(REFLECTOR,), table=Table() if table else None)


def empty_scene() -> Scene:
    return Scene()


def random_bowl_placement(rng: np.random.Generator, cfg: Config, margin_m: float = 0.04):
    """Centres of the two bowls inside the aperture's footprint, their rims ``margin_m`` apart along x
    (so each bowl's profile along the scan direction is its own)."""
    d = derive(cfg)
    lx, ly = d.aperture_size_m
    cx, cy = cfg.scan.centre_xy_m
    r1, r2 = PLASTIC_BOWL["radius_m"], GLASS_BOWL["radius_m"]
    hx, hy = max(lx / 2, 0.09), max(ly / 2, 0.09)
    for _ in range(1000):
        p1 = rng.uniform([cx - hx, cy - hy], [cx + hx, cy + hy])
        p2 = rng.uniform([cx - hx, cy - hy], [cx + hx, cy + hy])
        if abs(p1[0] - p2[0]) > r1 + r2 + margin_m:
            return p1, p2
    raise RuntimeError("no non-overlapping placement found")
