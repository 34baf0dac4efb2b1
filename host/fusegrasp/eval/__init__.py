"""Evaluation metrics of the host (no torch): depth completion metrics (docs/design.md §6)."""
from .depth import DEPTH_METRIC_KEYS, depth_metrics, depth_metrics_per_image

__all__ = ["DEPTH_METRIC_KEYS", "depth_metrics", "depth_metrics_per_image"]
