"""Radar signal processing: SAR image formation (:mod:`.sar`), gated range profiles back to wavenumber
samples (:mod:`.gated`) and image-quality metrics (:mod:`.metrics`). NumPy/SciPy only; importing this
package loads nothing else."""
from .sar import backprojection, image_coordinates, image_grid, point_target_data, rma

__all__ = ["backprojection", "image_coordinates", "image_grid", "point_target_data", "rma"]
