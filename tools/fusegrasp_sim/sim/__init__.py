"""Scan simulator: scene → serpentine SAR scan of the IWR6843ISK → frames, poses, truth, session file.

Modules: :mod:`.materials` (ITU-R P.2040 permittivities and slab reflection), :mod:`.scene` (point
targets, cups/bowls/cylinders/cuboids as facets, the table), :mod:`.frontend` (link budget, coupling,
noise, ADC; injected hardware errors), :mod:`.signal` (forward model: gated samples and raw ADC),
:mod:`.timing` (serpentine trajectory, radar/arm clocks), :mod:`.scan` (whole scans and session files).
See docs/simulator.md.
"""
from .frontend import FrontEnd, HardwareErrors, ModelOptions, delay_for_range_bins
from .materials import MATERIALS, Material, get_material, half_space_reflection, slab_reflection, slab_transmission
from .scan import POSE_DTYPE, ScanResult, simulate_scan, write_session
from .scene import (Bowl, CompiledScene, Cuboid, Cup, Cylinder, PointTarget, Scene, Table,
                    default_facet_spacing_m)
from .signal import (adc_samples, adc_to_complex, antenna_positions, echo_samples, gated_samples,
                     range_fft_gate_rebuild)
from .timing import SimClocks, Timeline, Trajectory, serpentine_trajectory, simulate_timing

__all__ = [
    "Bowl", "CompiledScene", "Cuboid", "Cup", "Cylinder", "FrontEnd", "HardwareErrors", "MATERIALS", "Material",
    "ModelOptions", "POSE_DTYPE", "PointTarget", "ScanResult", "Scene", "SimClocks", "Table", "Timeline",
    "Trajectory", "adc_samples", "adc_to_complex", "antenna_positions", "default_facet_spacing_m",
    "delay_for_range_bins", "echo_samples", "gated_samples", "get_material", "half_space_reflection",
    "range_fft_gate_rebuild", "serpentine_trajectory", "simulate_scan", "simulate_timing", "slab_reflection",
    "slab_transmission", "write_session",
]
