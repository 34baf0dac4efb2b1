"""Pure preprocessing of one RGB-D-radar sample into the depth network's inputs.

Training (``fusegrasp_models.data``) and the host (``fusegrasp.infer.runtime``) both call
:func:`prepare_inputs`, so the two share one implementation. Every input is float32,
channel-first:

========== ================ ============================================================
name       shape            content
========== ================ ============================================================
rgb        (3, 240, 320)    sRGB / 255, in [0, 1]
depth      (1, 240, 320)    raw sensor depth in metres, 0 = no return (non-finite → 0)
radar      (1, 120, 160)    radar magnitude, 20 log10(|r| / full scale) mapped −60…0 dB → 0…1
radar_mask (1, 120, 160)    radar validity, 1 = inside the radar's field, else 0 (radar = 0 there)
radar_      (1, 120, 160)   the radar's top height above the table in metres (0 = no top or
height                      invalid), from ``fusegrasp.radar.imaging.top_height_map`` through
                            :func:`radar_height_input`
radar_     (P, 120, 160)    the z-stack's focus planes (``RADAR_PLANES_M`` above the table), each
planes                      magnitude normalised like ``radar`` (:func:`radar_planes_input`)
========== ================ ============================================================

The radar's fixed full scale is the dataset's (a 0.01 m² reflector on the table at the aperture
centre is −6 dB; ``labels1.json`` ``radar.full_scale``), the same mapping as the ``radar1.png`` the
dataset writer stores, so both the complex ``radar1.npy`` and the PNG give the same input.
"""
from __future__ import annotations

import numpy as np

__all__ = ["IMAGE_SIZE", "RADAR_SIZE", "RADAR_DB_RANGE", "radar_db_from_complex", "radar_db_from_png",
           "radar_height_input", "RADAR_PLANES_M", "radar_planes_input", "radar_top_depth", "view_camera", "prepare_inputs",
           "stack_inputs"]

#: (width, height) of the camera inputs and of the predicted depth
IMAGE_SIZE = (320, 240)
#: (width, height) of the radar inputs
RADAR_SIZE = (160, 120)
#: dB span of the radar input below its full scale
RADAR_DB_RANGE = 60.0
#: heights above the table (m) of the focus planes the ``radar_planes`` input holds (the datasets'
#: ``radar_planes1.npz``; the same planes the height channel is made from). Planes every 1.5 cm
#: instead of 3 gave the same depth error (docs/depth-model.md, "Tried and not shipped")
RADAR_PLANES_M = (0.03, 0.06, 0.09, 0.12, 0.15)


def radar_db_from_complex(radar: np.ndarray, full_scale: float, valid: np.ndarray | None = None) -> np.ndarray:
    """Normalised radar magnitude: −60…0 dB below ``full_scale`` → 0…1 (clipped), 0 where invalid.

    Parameters
    ----------
    radar : (H, W) complex
        Radar image in the camera's view (``radar1.npy``).
    full_scale : float
        Linear magnitude that maps to 0 dB (> 0).
    valid : (H, W) bool, optional
        Validity mask; invalid pixels become 0.

    Returns
    -------
    (H, W) float32 in [0, 1].
    """
    if not full_scale > 0:
        raise ValueError(f"full_scale must be > 0, got {full_scale}")
    mag = np.abs(np.asarray(radar))
    db = 20.0 * np.log10(np.maximum(mag, 1e-30) / float(full_scale))
    out = np.clip(1.0 + db / RADAR_DB_RANGE, 0.0, 1.0).astype(np.float32)
    if valid is not None:
        out = np.where(np.asarray(valid, bool), out, np.float32(0))
    return out


def radar_db_from_png(png: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """The same normalised magnitude from the 16-bit ``radar1.png`` data (0…65535 ↔ −60…0 dB)."""
    a = np.asarray(png)
    if a.dtype != np.uint16:
        raise ValueError(f"radar PNG data must be uint16, got {a.dtype}")
    out = (a.astype(np.float32) / 65535.0).astype(np.float32)
    if valid is not None:
        out = np.where(np.asarray(valid, bool), out, np.float32(0))
    return out


def radar_height_input(top_m: np.ndarray, valid: np.ndarray | None = None, *, smooth: bool = True) -> np.ndarray:
    """The network's height channel from a top-height map in the radar's camera view (m, NaN = no
    top): ``smooth_top_map`` (7 × 7 local mean where half the window has a top; ``smooth``), then
    0 where there is no top or the radar is invalid, negative heights clipped to 0."""
    from ..radar.imaging import smooth_top_map

    t = np.asarray(top_m, np.float64)
    if smooth:
        t = smooth_top_map(t)
    out = np.clip(np.nan_to_num(t, nan=0.0), 0, None).astype(np.float32)
    if valid is not None:
        out = np.where(np.asarray(valid, bool), out, np.float32(0))
    return out


def radar_planes_input(magnitude: np.ndarray, heights_m, full_scale: float,
                       valid: np.ndarray | None = None) -> np.ndarray:
    """The ``radar_planes`` input from the z-stack's planes in the radar's camera view: (P, 120, 160)
    magnitudes (or complex) at ``heights_m`` above the table, which must be :data:`RADAR_PLANES_M`
    (what the networks were trained on), each through :func:`radar_db_from_complex`."""
    m = np.asarray(magnitude)
    hs = np.asarray(heights_m, np.float64)
    if m.ndim != 3 or hs.shape != (m.shape[0],):
        raise ValueError(f"radar planes: expected (P, H, W) with P heights, got {m.shape} and {hs.shape}")
    if hs.shape != (len(RADAR_PLANES_M),) or np.max(np.abs(hs - RADAR_PLANES_M)) > 1e-4:
        raise ValueError(f"radar planes at {hs.tolist()} m; the networks take {list(RADAR_PLANES_M)} m")
    return np.stack([radar_db_from_complex(p, full_scale, valid) for p in m])


def radar_top_depth(top_m: np.ndarray, K, R_wc, position_m) -> np.ndarray:
    """The camera depth (m, along its optical axis) of each radar top, 0 where there is none.

    A pixel's ray ``K⁻¹ (u, v, 1)`` (pixel centres at whole ``u, v``, as the radar views are resampled)
    meets the plane ``top_m`` above the table (z = 0) at depth ``(top − C_z) / r_z`` with ``r = R_wc K⁻¹
    (u, v, 1)`` and ``C`` the camera centre: ``C_z − top`` for a camera looking straight down.

    Parameters
    ----------
    top_m : (H, W) output of :func:`radar_height_input` (m above the table, 0 = none)
    K : (3, 3) intrinsics of that H × W grid (the radar inputs' 160 × 120)
    R_wc, position_m : the camera's pose in the world (table at z = 0)
    """
    top = np.asarray(top_m, np.float64)
    h, w = top.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(np.asarray(K, float)).T
    rz = rays @ np.asarray(R_wc, float)[2]
    if np.any(rz >= 0):
        raise ValueError("radar_top_depth: some pixels' rays do not point down at the table (camera pose)")
    depth = (top - float(np.asarray(position_m, float)[2])) / rz
    return np.where(top > 0, depth, 0.0).astype(np.float32)


def _check_shape(a, shape, name):
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")


def _finite_map(a, shape, name: str, hint: str) -> np.ndarray:
    """``a`` as float32 of ``shape`` (zeros where None); an error naming ``name`` if it has non-finite values."""
    if a is None:
        return np.zeros(shape, np.float32)
    a = np.asarray(a, np.float32)
    _check_shape(a, shape, name)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: not finite{hint}")
    return a


def prepare_inputs(rgb, depth_m, radar01=None, radar_valid=None, radar_height_m=None, radar_planes01=None,
                   radar_top_depth_m=None) -> dict:
    """One sample's network inputs (see the module docstring for shapes and units).

    Parameters
    ----------
    rgb : (240, 320, 3) uint8
    depth_m : (240, 320) float, metres (0 or non-finite = no depth)
    radar01 : (120, 160) float in [0, 1], optional
        Output of :func:`radar_db_from_complex` / :func:`radar_db_from_png`; None = no radar (zeros,
        mask 0), as for the stage-1 RGB-D set.
    radar_valid : (120, 160) bool, optional
        Radar validity; default: valid wherever ``radar01`` is given.
    radar_height_m : (120, 160) float, optional
        Output of :func:`radar_height_input` (m above the table, 0 = none); None = zeros.
    radar_planes01 : (P, 120, 160) float in [0, 1], optional
        Output of :func:`radar_planes_input`; None = zeros (P = ``len(RADAR_PLANES_M)``).
    radar_top_depth_m : (120, 160) float, optional
        Output of :func:`radar_top_depth` of ``radar_height_m`` (m, 0 = no top); None = zeros.

    Returns
    -------
    dict of float32 arrays ``rgb`` (3, 240, 320), ``depth`` (1, 240, 320), ``radar``, ``radar_mask``,
    ``radar_height``, ``radar_top_depth`` (each 1, 120, 160), ``radar_planes`` (P, 120, 160).
    """
    W, H = IMAGE_SIZE
    rw, rh = RADAR_SIZE
    rgb = np.asarray(rgb)
    _check_shape(rgb, (H, W, 3), "rgb")
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8, got {rgb.dtype}")
    d = np.asarray(depth_m, np.float32)
    _check_shape(d, (H, W), "depth")
    d = np.where(np.isfinite(d) & (d > 0), d, np.float32(0)).astype(np.float32)
    if radar01 is None:
        r = np.zeros((rh, rw), np.float32)
        m = np.zeros((rh, rw), np.float32)
    else:
        r = np.asarray(radar01, np.float32)
        _check_shape(r, (rh, rw), "radar")
        m = np.ones((rh, rw), np.float32) if radar_valid is None else np.asarray(radar_valid, bool).astype(np.float32)
        _check_shape(m, (rh, rw), "radar_mask")
        r = np.clip(np.where(m > 0, r, 0), 0, 1).astype(np.float32)
    h = _finite_map(radar_height_m, (rh, rw), "radar_height", " (pass the map through radar_height_input)")
    h = np.where(m > 0, np.clip(h, 0, None), 0).astype(np.float32)
    td = _finite_map(radar_top_depth_m, (rh, rw), "radar_top_depth", " (pass the map through radar_top_depth)")
    td = np.where((m > 0) & (h > 0), np.clip(td, 0, None), 0).astype(np.float32)
    P = len(RADAR_PLANES_M)
    if radar_planes01 is None:
        zp = np.zeros((P, rh, rw), np.float32)
    else:
        zp = np.asarray(radar_planes01, np.float32)
        _check_shape(zp, (P, rh, rw), "radar_planes")
        zp = np.clip(np.where(m[None] > 0, zp, 0), 0, 1).astype(np.float32)
    return {"rgb": np.ascontiguousarray(rgb.transpose(2, 0, 1), np.float32) / np.float32(255),
            "depth": d[None], "radar": r[None], "radar_mask": m[None], "radar_height": h[None], "radar_planes": zp,
            "radar_top_depth": td[None]}


def view_inputs(view: dict, where: str = "view") -> dict:
    """:func:`prepare_inputs` of one dataset view as ``fusegrasp_sim.dataset.io.read_view`` returns
    it (320 × 240): the radar in dB of the view's stored full scale (``labels["radar"]["full_scale"]``),
    its height channel (with its tops' depth from ``labels["camera_pose"]`` and the radar view's
    ``labels["radar"]["intrinsics"]``) and focus planes where the view has them. ``where`` names the
    view in errors."""
    r01 = rv = h = zp = td = None
    if "radar" in view:
        fs = view.get("labels", {}).get("radar", {}).get("full_scale")
        if fs is None:
            raise ValueError(f"{where}: radar without labels1.json radar.full_scale")
        rv = view["radar_valid"]
        r01 = radar_db_from_complex(view["radar"], fs, rv)
        if "radar_planes" in view:
            zp = radar_planes_input(view["radar_planes"], view["radar_plane_heights_m"], fs, rv)
    if "radar_height" in view:
        h = radar_height_input(view["radar_height"], rv)
        cam = view_camera(view.get("labels", {}))
        if cam is None:
            raise ValueError(f"{where}: a radar height channel without labels1.json camera_pose and radar.intrinsics")
        td = radar_top_depth(h, cam["K_radar"], cam["R_wc"], cam["position_m"])
    return prepare_inputs(view["rgb"], view["depth"], r01, rv, h, zp, td)


def view_camera(labels: dict) -> dict | None:
    """``{"R_wc", "position_m", "K_radar"}`` of a dataset view's ``labels1.json`` (the camera pose and the
    radar view's 160 × 120 intrinsics), or None where it has not both."""
    pose, K = labels.get("camera_pose"), labels.get("radar", {}).get("intrinsics")
    if not pose or K is None:
        return None
    return {"R_wc": pose["R_wc"], "position_m": pose["position_m"], "K_radar": K}


def stack_inputs(samples: list[dict]) -> dict:
    """Stack :func:`prepare_inputs` outputs into a batch (B, C, H, W) per input name."""
    if not samples:
        raise ValueError("no samples to stack")
    return {k: np.stack([s[k] for s in samples]).astype(np.float32) for k in samples[0]}
