"""The grasp network on the host: input preparation shared with training, and an onnxruntime loader that
checks the model's manifest first (no torch here).

Inputs (float32, 320 × 240, depth first then RGB as GR-ConvNet orders them):

* ``depth`` [N, 1, 240, 320]: the depth in metres with holes (0 or non-finite) filled from the nearest
  valid pixel, minus the image's median, divided by :data:`DEPTH_SCALE_M` and clipped to ±1;
* ``rgb`` [N, 3, 240, 320]: colour / 255.

Outputs ``quality``, ``cos2t``, ``sin2t``, ``width`` [N, 1, 240, 320]; the width map is the opening in
units of the manifest's ``width_scale_px`` (:func:`fusegrasp.grasp.decode_maps`).
The manifest (``<model>.json``, format :data:`GRASP_MANIFEST_FORMAT`) names the file, its sha256, the
inputs and outputs, ``width_scale_px`` and the gripper the labels assumed; a missing or corrupt file, a
checksum mismatch, a depth model given in its place or I/O that differ raise :class:`ModelError`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from ..infer.preprocess import IMAGE_SIZE
from ..infer.runtime import ModelError, manifest_json, open_checked

__all__ = ["GRASP_MANIFEST_FORMAT", "GRASP_INPUTS", "GRASP_OUTPUTS", "DEPTH_SCALE_M", "GraspModel", "check_depth_m",
           "grasp_inputs", "load_grasp_model", "read_grasp_manifest"]

GRASP_MANIFEST_FORMAT = "fusegrasp-grasp-model/1"
_W, _H = IMAGE_SIZE
GRASP_INPUTS = {"depth": ["N", 1, _H, _W], "rgb": ["N", 3, _H, _W]}
GRASP_OUTPUTS = {k: ["N", 1, _H, _W] for k in ("quality", "cos2t", "sin2t", "width")}
#: depth about the image's median is divided by this (m) and clipped to ±1 (objects up to 10 cm stand out)
DEPTH_SCALE_M = 0.10
#: a depth map in metres from the wrist camera lies within this range (m); millimetres would not
DEPTH_UNITS_RANGE_M = (0.05, 3.0)


def check_depth_m(depth_m, where: str = "depth") -> np.ndarray:
    """``depth_m`` as float32 (240, 320) metres; ValueError naming ``where`` for the wrong size, no valid
    pixel, or values that are not metres (a median outside 5 cm … 3 m: millimetres, say)."""
    d = np.asarray(depth_m, np.float32)
    if d.shape != (_H, _W):
        raise ValueError(f"{where}: depth map of shape {d.shape}; the grasp network takes ({_H}, {_W}) "
                         f"({_W} × {_H}, the depth model's size)")
    valid = np.isfinite(d) & (d > 0)
    if not valid.any():
        raise ValueError(f"{where}: no valid depth pixel")
    med = float(np.median(d[valid]))
    lo, hi = DEPTH_UNITS_RANGE_M
    if not lo <= med <= hi:
        hint = " (millimetres? divide by 1000)" if med > hi else ""
        raise ValueError(f"{where}: median depth {med:g} is not metres from the wrist camera "
                         f"({lo}–{hi} m){hint}")
    return np.where(valid, d, np.float32(0))


def grasp_inputs(depth_m, rgb) -> dict:
    """One sample's network inputs ``{"depth": (1, 240, 320), "rgb": (3, 240, 320)}`` (see the module
    docstring); ``rgb`` (240, 320, 3) uint8."""
    d = check_depth_m(depth_m)
    rgb = np.asarray(rgb)
    if rgb.shape != (_H, _W, 3) or rgb.dtype != np.uint8:
        raise ValueError(f"rgb: expected uint8 ({_H}, {_W}, 3), got {rgb.dtype} {rgb.shape}")
    hole = d <= 0
    if hole.any():
        idx = ndimage.distance_transform_edt(hole, return_distances=False, return_indices=True)
        d = d[idx[0], idx[1]]
    x = np.clip((d - np.median(d)) / DEPTH_SCALE_M, -1, 1).astype(np.float32)
    return {"depth": x[None], "rgb": np.ascontiguousarray(rgb.transpose(2, 0, 1), np.float32) / np.float32(255)}


def _entries(p: Path, m: dict, key: str) -> dict:
    e = m.get(key)
    if not (isinstance(e, list) and all(isinstance(i, dict) and isinstance(i.get("name"), str)
                                        and isinstance(i.get("shape"), list) for i in e)):
        raise ModelError(f"{p}: manifest {key!r} must be a list of {{name, shape, ...}} tables")
    return {i["name"]: i["shape"] for i in e}


def read_grasp_manifest(path) -> dict:
    """Read and check a grasp model's manifest (not the ONNX file)."""
    p, m = manifest_json(path)
    fmt = m.get("format") if isinstance(m, dict) else None
    if fmt != GRASP_MANIFEST_FORMAT:
        kind = " (a depth model: give a grasp model)" if fmt == "fusegrasp-depth-model/1" else ""
        raise ModelError(f"{p}: not a {GRASP_MANIFEST_FORMAT} manifest (format = {fmt!r}){kind}")
    for key in ("onnx", "sha256", "inputs", "outputs", "width_scale_px", "gripper"):
        if key not in m:
            raise ModelError(f"{p}: manifest lacks {key!r}")
    if _entries(p, m, "inputs") != GRASP_INPUTS:
        raise ModelError(f"{p}: inputs {_entries(p, m, 'inputs')} differ from what the host feeds {GRASP_INPUTS}")
    if _entries(p, m, "outputs") != GRASP_OUTPUTS:
        raise ModelError(f"{p}: outputs {_entries(p, m, 'outputs')} differ from {GRASP_OUTPUTS}")
    w = m["width_scale_px"]
    if not (isinstance(w, (int, float)) and not isinstance(w, bool) and 0 < w < 1e4):
        raise ModelError(f"{p}: manifest 'width_scale_px' must be a number in (0, 1e4) px, not {w!r:.40}")
    if not (isinstance(m["gripper"], dict) and isinstance(m["gripper"].get("pad_width_m"), (int, float))):
        raise ModelError(f"{p}: manifest 'gripper' must hold the labels' pad_width_m")
    return m


class GraspModel:
    """An onnxruntime session of a checked grasp model."""

    def __init__(self, session, manifest: dict, path: Path):
        self.session, self.manifest, self.path = session, manifest, path
        self.width_scale_px = float(manifest["width_scale_px"])
        self.pad_width_m = float(manifest["gripper"]["pad_width_m"])

    def predict(self, depth, rgb) -> dict:
        """The four maps, each (N, 240, 320), from batched :func:`grasp_inputs` arrays."""
        feeds = {"depth": np.ascontiguousarray(depth, np.float32), "rgb": np.ascontiguousarray(rgb, np.float32)}
        for k, v in feeds.items():
            if v.ndim != 4 or list(v.shape[1:]) != GRASP_INPUTS[k][1:]:
                raise ValueError(f"{k}: expected shape (N, {', '.join(map(str, GRASP_INPUTS[k][1:]))}), got {v.shape}")
        outs = self.session.run(list(GRASP_OUTPUTS), feeds)
        res = {k: o[:, 0] for k, o in zip(GRASP_OUTPUTS, outs)}
        bad = [k for k, o in res.items() if not np.all(np.isfinite(o))]
        if bad:
            raise ModelError(f"{self.path}: non-finite output maps {bad}")
        return res

    def predict_one(self, depth_m, rgb) -> dict:
        """The four maps (240, 320) of one image (depth in metres, RGB uint8)."""
        x = grasp_inputs(depth_m, rgb)
        return {k: v[0] for k, v in self.predict(x["depth"][None], x["rgb"][None]).items()}


def load_grasp_model(onnx_path, manifest_path=None, *, threads: int = 1, arena: bool = True) -> GraspModel:
    """Check the manifest (format, sha256, I/O) and open the model with onnxruntime (``arena``: see
    :func:`fusegrasp.infer.runtime.open_checked`); :class:`ModelError` names the file and what is wrong."""
    p, m, sess = open_checked(onnx_path, manifest_path, read_grasp_manifest, threads=threads, arena=arena)
    shape = lambda s: ["N" if not isinstance(d, int) else d for d in s]   # noqa: E731
    got_in = {i.name: shape(i.shape) for i in sess.get_inputs()}
    got_out = {o.name: shape(o.shape) for o in sess.get_outputs()}
    if got_in != GRASP_INPUTS or got_out != GRASP_OUTPUTS:
        raise ModelError(f"{p}: graph I/O {got_in} → {got_out} differ from the manifest's {GRASP_INPUTS} → {GRASP_OUTPUTS}")
    return GraspModel(sess, m, p)
