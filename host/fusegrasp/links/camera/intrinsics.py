"""Pinhole camera intrinsics — the one type the camera link, the host's inference and the simulator use —
and the intrinsics file the V4L2 path and the sessions store.

Conventions: camera frame x right, y down, z forward (OpenCV / librealsense); pixel (u, v) is column,
row with pixel centres at integers; ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``. The file keeps
librealsense's field names (``ppx``, ``ppy``, ``model``, ``coeffs``), so a dump of
``pyrealsense2.intrinsics`` reads as it is.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DeviceNotFound

__all__ = ["Intrinsics", "scale_intrinsics", "default_intrinsics", "load_intrinsics", "save_intrinsics",
           "intrinsics_from_dict", "IDENTITY_EXTRINSICS"]

#: depth → colour extrinsics of a camera whose depth is already in the colour camera's frame
IDENTITY_EXTRINSICS = {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "translation": [0, 0, 0]}


def scale_intrinsics(K, size, new_size) -> np.ndarray:
    """The 3 × 3 intrinsics ``K`` of a ``size`` = (width, height) image, resampled to ``new_size`` (same
    field of view). Pixel centres map as u' + 0.5 = (u + 0.5)·s, so c' = (c + 0.5)·s − 0.5."""
    K = np.asarray(K, float)
    if K.shape != (3, 3):
        raise ValueError(f"camera intrinsics must be 3 × 3, got {K.shape}")
    sx, sy = new_size[0] / size[0], new_size[1] / size[1]
    return np.array([[K[0, 0] * sx, K[0, 1] * sx, (K[0, 2] + 0.5) * sx - 0.5],
                     [0.0, K[1, 1] * sy, (K[1, 2] + 0.5) * sy - 0.5], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a ``width`` × ``height`` image (pixels), with librealsense's distortion
    model name and coefficients (the pipeline treats images as undistorted)."""
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    model: str = "brown_conrady"
    coeffs: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)

    # librealsense's names for the principal point
    @property
    def ppx(self) -> float:
        return self.cx

    @property
    def ppy(self) -> float:
        return self.cy

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def scaled(self, width: int, height: int) -> "Intrinsics":
        """The same camera resampled to ``width`` × ``height`` (same field of view)."""
        k = scale_intrinsics(self.matrix, (self.width, self.height), (width, height))
        return Intrinsics(k[0, 0], k[1, 1], k[0, 2], k[1, 2], int(width), int(height), self.model, self.coeffs)

    def cropped(self, x0: int, y0: int, width: int, height: int) -> "Intrinsics":
        """The window [x0, x0+width) × [y0, y0+height) of this image."""
        return Intrinsics(self.fx, self.fy, self.cx - x0, self.cy - y0, int(width), int(height), self.model,
                          self.coeffs)

    @classmethod
    def from_matrix(cls, k: np.ndarray, width: int, height: int) -> "Intrinsics":
        k = np.asarray(k, float)
        return cls(float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), int(width), int(height))

    def to_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy, "ppx": self.cx,
                "ppy": self.cy, "model": self.model, "coeffs": list(self.coeffs)}

    @classmethod
    def from_dict(cls, d: dict) -> "Intrinsics":
        """From the file's fields (``ppx``/``ppy``, or ``cx``/``cy``); ValueError names what is wrong."""
        if not isinstance(d, dict):
            raise ValueError(f"intrinsics must be an object, got {type(d).__name__}")
        try:
            cx, cy = d["ppx"] if "ppx" in d else d["cx"], d["ppy"] if "ppy" in d else d["cy"]
            vals = [float(d["fx"]), float(d["fy"]), float(cx), float(cy)]
            w, h = int(d["width"]), int(d["height"])
            coeffs = tuple(float(c) for c in d.get("coeffs", (0.0,) * 5))
        except KeyError as exc:
            raise ValueError(f"intrinsics lack {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise ValueError(f"intrinsics hold a value that is not a number: {exc}") from None
        if not all(np.isfinite(vals)) or vals[0] <= 0 or vals[1] <= 0 or w <= 0 or h <= 0:
            raise ValueError(f"intrinsics out of range: fx, fy, width and height must be positive and finite, "
                             f"got fx={vals[0]}, fy={vals[1]}, {w} x {h}")
        return cls(*vals, w, h, str(d.get("model", "brown_conrady")), coeffs)


def default_intrinsics(width: int = 848, height: int = 480, hfov_deg: float = 87.0) -> Intrinsics:
    """A pinhole of the D435i's nominal depth field of view (87° horizontal) — for simulation only."""
    fx = width / 2 / np.tan(np.radians(hfov_deg) / 2)
    return Intrinsics(fx, fx, width / 2 - 0.5, height / 2 - 0.5, width, height)


def intrinsics_from_dict(d: dict) -> dict:
    """The intrinsics file's content → {"depth": Intrinsics, "color": Intrinsics, "depth_scale",
    "depth_to_color": {rotation, translation}}; ValueError names what is wrong."""
    if not isinstance(d, dict):
        raise ValueError(f"camera intrinsics must be a JSON object, got {type(d).__name__}")
    out = dict(d)
    for k in ("depth", "color"):
        if k in d:
            try:
                out[k] = Intrinsics.from_dict(d[k])
            except ValueError as exc:
                raise ValueError(f"{k} {exc}") from None
    out.setdefault("depth_scale", 0.001)
    out.setdefault("depth_to_color", IDENTITY_EXTRINSICS)
    return out


def load_intrinsics(path) -> dict:
    """The intrinsics file at ``path`` (see :func:`intrinsics_from_dict`)."""
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DeviceNotFound(f"camera intrinsics file {path} does not exist: on the V4L2 path the D435i's "
                             f"calibration must come from a stored file (write one with save_intrinsics() on a "
                             f"machine with pyrealsense2, or from `rs-enumerate-devices -c`)") from None
    except ValueError as exc:
        raise ValueError(f"camera intrinsics file {path} is not JSON: {exc}") from None
    try:
        return intrinsics_from_dict(d)
    except ValueError as exc:
        raise ValueError(f"camera intrinsics file {path}: {exc}") from None


def save_intrinsics(path, depth: Intrinsics, color: Intrinsics | None = None, *, depth_scale: float = 0.001,
                    rotation=None, translation=None) -> None:
    """Write the intrinsics file. ``rotation`` (depth → colour) is 9 values row-major, ``translation``
    metres; from pyrealsense2: ``np.reshape(extr.rotation, (3, 3)).T.ravel()`` and ``extr.translation``
    (its rotation is column-major)."""
    d = {"depth": depth.to_dict(), "depth_scale": depth_scale,
         "depth_to_color": {"rotation": list(rotation or IDENTITY_EXTRINSICS["rotation"]),
                            "translation": list(translation or IDENTITY_EXTRINSICS["translation"])}}
    if color is not None:
        d["color"] = color.to_dict()
    Path(path).write_text(json.dumps(d, indent=1))
