"""Depth completion of a capture with the scan's radar: the host's perception step, end to end.

scan session (radar frames + arm poses) ──image_session (calibrated, table-cancelled, z-stack)──┐
capture (colour + depth + pose, :mod:`.capture`) ─────────────────────────────────────────────┼─ radar_inputs
calibration file (channels + full scale) ─────────────────────────────────────────────────────┘      │
                                                                 prepare_inputs → ONNX model → depth (m)
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .capture import Capture, capture_from_session
from .preprocess import IMAGE_SIZE, RADAR_PLANES_M, prepare_inputs, stack_inputs
from .radar_view import radar_inputs

log = logging.getLogger(__name__)

#: the camera pose of the depth networks' training views (docs/datasets.md: 0.6 m over the table,
#: looking straight down; the stage-1 views tilt by up to a few degrees) and how far a capture may be
#: from it before the result is flagged as outside what the networks were trained on
TRAINING_CAMERA_HEIGHT_M = 0.6
MAX_HEIGHT_OFF_M = 0.05
MAX_TILT_DEG = 5.0


def pose_warning(capture: Capture) -> str | None:
    """A sentence saying how the capture's camera pose differs from the training views', or None."""
    height = float(capture.position_m[2])
    down = np.asarray(capture.R_wc, float)[:, 2]             # the optical axis in the world
    tilt = float(np.degrees(np.arccos(np.clip(-down[2], -1.0, 1.0))))
    if abs(height - TRAINING_CAMERA_HEIGHT_M) <= MAX_HEIGHT_OFF_M and tilt <= MAX_TILT_DEG:
        return None
    return (f"the camera is {height:.2f} m over the table, tilted {tilt:.0f}° from straight down; the depth "
            f"networks were trained on views from {TRAINING_CAMERA_HEIGHT_M} m looking straight down (within "
            f"{MAX_HEIGHT_OFF_M * 100:.0f} cm and {MAX_TILT_DEG:.0f}°): expect larger errors")


@dataclass
class Completion:
    depth_m: np.ndarray        # (240, 320) completed depth, metres
    capture: Capture
    inputs: dict               # the network inputs of the one sample (prepare_inputs' arrays)
    radar_valid_share: float


def complete_capture(scan, capture: Capture, calibration, model, *, background=None) -> Completion:
    """Complete ``capture``'s depth with ``model`` (a :class:`~fusegrasp.infer.DepthModel`) and the radar
    image of ``scan`` (calibrated with ``calibration``, which must hold the rig's full scale for the
    scan's configuration; ``background``: the empty table's scan, same raster)."""
    from ..radar.full_scale import full_scale_for
    from ..radar.imaging import image_session

    warning = pose_warning(capture)
    if warning:
        log.warning("%s", warning)
    x = {}
    if "radar" in model.input_names:
        full_scale = full_scale_for(calibration, scan.config)     # refused before the imaging
        if background is None:
            raise ValueError("the depth networks were trained on table-cancelled radar images: give the empty "
                             "table's scan (--background, the same raster)")
        img = image_session(scan, calibration=calibration, background=background,
                            heights_m=(0.0,) + tuple(RADAR_PLANES_M), final_only=True).final
        x = radar_inputs(img, K=capture.K, image_size=IMAGE_SIZE, R_wc=capture.R_wc,
                         position_m=capture.position_m, full_scale=full_scale)
    inputs = prepare_inputs(capture.rgb, capture.depth_m, **x)
    depth = model.predict_inputs(stack_inputs([inputs]))[0]
    share = float(np.mean(x["radar_valid"])) if x else 0.0
    if x and share < 0.5:
        log.warning("the radar covers only %.0f%% of the camera's view: is the capture over the scanned table?",
                    100 * share)
    return Completion(depth, capture, inputs, share)


def complete_session(scan, calibration, model, *, capture_session=None, index: int = -1, background=None,
                     mount=None) -> Completion:
    """:func:`complete_capture` of the ``index``-th colour frame of ``capture_session`` (default: the scan
    session itself)."""
    cap = capture_from_session(capture_session if capture_session is not None else scan, index=index, mount=mount)
    return complete_capture(scan, cap, calibration, model, background=background)
