"""Load a depth model exported as ONNX, after checking its manifest; run it with onnxruntime.

The manifest (``<model>.json`` next to ``<model>.onnx``, written by ``fusegrasp_models.export``) has
``format`` (:data:`MANIFEST_FORMAT`), ``onnx`` (file name), ``sha256``, ``bytes``, ``inputs`` and
``outputs`` (name, shape with ``"N"`` for the batch, dtype, units, normalisation; the inputs are
those of :data:`EXPECTED_INPUTS` the graph uses: a camera-only model has no radar inputs, a model
without the radar height channel no ``radar_height``, one without focus planes no ``radar_planes``),
``depth_range_m``
and training details. :func:`load_depth_model` refuses a missing, corrupt or mismatching file with a
:class:`ModelError` that names the file and what is wrong.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from .preprocess import IMAGE_SIZE, RADAR_PLANES_M, RADAR_SIZE

__all__ = ["MANIFEST_FORMAT", "ModelError", "DepthModel", "load_depth_model", "read_manifest", "sha256_file",
           "EXPECTED_INPUTS", "load_named"]

MANIFEST_FORMAT = "fusegrasp-depth-model/1"
_W, _H = IMAGE_SIZE
_RW, _RH = RADAR_SIZE
#: input name → shape the host feeds (batch first)
EXPECTED_INPUTS = {"rgb": ["N", 3, _H, _W], "depth": ["N", 1, _H, _W], "radar": ["N", 1, _RH, _RW],
                   "radar_mask": ["N", 1, _RH, _RW], "radar_height": ["N", 1, _RH, _RW],
                   "radar_planes": ["N", len(RADAR_PLANES_M), _RH, _RW], "radar_top_depth": ["N", 1, _RH, _RW]}
EXPECTED_OUTPUT = ("depth_out", ["N", 1, _H, _W])


class ModelError(ValueError):
    """A model file or manifest that cannot be used; the message starts with its path."""


def sha256_file(path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _io_entries(p: Path, m: dict, key: str) -> list[tuple[str, list]]:
    """The (name, shape) pairs of the manifest's ``inputs`` or ``outputs``, each checked for its form."""
    entries = m[key]
    if not isinstance(entries, list):
        raise ModelError(f"{p}: manifest {key!r} must be a list of {{name, shape, ...}} tables, not {entries!r:.80}")
    out = []
    for i, e in enumerate(entries):
        if not (isinstance(e, dict) and isinstance(e.get("name"), str) and isinstance(e.get("shape"), list)):
            raise ModelError(f"{p}: manifest {key}[{i}] needs a string 'name' and a list 'shape', not {e!r:.80}")
        out.append((e["name"], e["shape"]))
    return out


def _depth_range(p: Path, m: dict) -> tuple[float, float]:
    r = m["depth_range_m"]
    ok = (isinstance(r, list) and len(r) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                       for v in r))
    # compared as Python numbers, not through numpy: a JSON integer can be of any size; the bound also
    # refuses NaN and inf (a gripper works within metres, 1e6 m is no real range)
    if not (ok and all(abs(v) < 1e6 for v in r) and 0 <= r[0] < r[1]):
        raise ModelError(f"{p}: manifest 'depth_range_m' must be [lo, hi] in metres with 0 <= lo < hi, not {r!r:.80}")
    return float(r[0]), float(r[1])


def manifest_json(path) -> tuple[Path, object]:
    """The path and the parsed JSON of a model's manifest; ModelError when it is missing or not JSON."""
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"{p}: manifest missing")
    try:
        return p, json.loads(p.read_text())
    except (ValueError, RecursionError) as exc:
        # ValueError: bad JSON, bad UTF-8, or an integer longer than Python converts; RecursionError: nesting
        # deeper than the decoder follows
        raise ModelError(f"{p}: manifest is not JSON ({str(exc)[:200]})") from None


def read_manifest(path) -> dict:
    """Read and check a manifest's own fields (not the ONNX file)."""
    p, m = manifest_json(path)
    if not isinstance(m, dict) or m.get("format") != MANIFEST_FORMAT:
        raise ModelError(f"{p}: not a {MANIFEST_FORMAT} manifest (format = {m.get('format') if isinstance(m, dict) else None!r})")
    for key in ("onnx", "sha256", "inputs", "outputs", "depth_range_m"):
        if key not in m:
            raise ModelError(f"{p}: manifest lacks {key!r}")
    for key in ("onnx", "sha256"):
        if not isinstance(m[key], str):
            raise ModelError(f"{p}: manifest {key!r} must be a string, not {m[key]!r:.80}")
    got = dict(_io_entries(p, m, "inputs"))
    if not got or any(EXPECTED_INPUTS.get(k) != v for k, v in got.items()):
        raise ModelError(f"{p}: inputs {got} are not a subset of what the host feeds {EXPECTED_INPUTS}")
    outs = _io_entries(p, m, "outputs")
    if outs != [EXPECTED_OUTPUT]:
        raise ModelError(f"{p}: outputs {outs} differ from {[EXPECTED_OUTPUT]}")
    _depth_range(p, m)
    return m


def _session_shape(shape):
    return ["N" if not isinstance(s, int) else s for s in shape]


class DepthModel:
    """An onnxruntime session of a checked depth model.

    Attributes
    ----------
    manifest : dict
    path : Path of the ONNX file
    depth_range_m : the manifest's (lo, hi) in metres; :meth:`predict` refuses a depth outside it
    """

    def __init__(self, session, manifest: dict, path: Path):
        self.session, self.manifest, self.path = session, manifest, path
        #: the inputs the graph takes (a camera-only model has no radar inputs; the host may pass them)
        self.input_names = [i.name for i in session.get_inputs()]
        #: (lo, hi) metres: every output depth must lie in it
        self.depth_range_m = _depth_range(path, manifest)

    def predict(self, rgb, depth, radar, radar_mask, radar_height=None, radar_planes=None,
                radar_top_depth=None) -> np.ndarray:
        """Depth in metres, (N, 240, 320), from batched inputs of :func:`fusegrasp.infer.stack_inputs`."""
        given = {"rgb": rgb, "depth": depth, "radar": radar, "radar_mask": radar_mask, "radar_height": radar_height,
                 "radar_planes": radar_planes, "radar_top_depth": radar_top_depth}
        missing = [k for k in self.input_names if given[k] is None]
        if missing:
            raise ValueError(f"{self.path}: the model needs input(s) {missing} (its manifest lists them)")
        feeds = {k: np.ascontiguousarray(given[k], np.float32) for k in self.input_names}
        for k, v in feeds.items():
            want = EXPECTED_INPUTS[k]
            if v.ndim != 4 or list(v.shape[1:]) != want[1:]:
                raise ValueError(f"{k}: expected shape (N, {', '.join(map(str, want[1:]))}), got {v.shape}")
        (out,) = self.session.run(["depth_out"], feeds)
        return self._checked(out)[:, 0]

    def _checked(self, depth: np.ndarray) -> np.ndarray:
        """``depth`` if every value is finite and inside the manifest's ``depth_range_m`` (float32 rounding
        allowed); else a :class:`ModelError`: a value the model cannot produce means a broken graph or
        inputs it was not trained for, and must not reach a grasp."""
        lo, hi = self.depth_range_m
        tol = 4 * float(np.finfo(np.float32).eps) * max(hi, 1.0)
        bad = ~np.isfinite(depth) | (depth < lo - tol) | (depth > hi + tol)
        if bad.any():
            vals = depth[bad]
            raise ModelError(f"{self.path}: {int(bad.sum())} of {depth.size} output depths are outside the manifest's "
                             f"depth_range_m [{lo:g}, {hi:g}] m (e.g. {float(vals.flat[0]):.4g} m)")
        return depth

    def predict_inputs(self, batch: dict) -> np.ndarray:
        """:meth:`predict` on a dict of stacked inputs."""
        return self.predict(batch["rgb"], batch["depth"], batch["radar"], batch["radar_mask"],
                            batch.get("radar_height"), batch.get("radar_planes"), batch.get("radar_top_depth"))


def open_checked(onnx_path, manifest_path, read, *, threads: int = 1, arena: bool = True):
    """(path, manifest, onnxruntime session) of a shipped-format model: the manifest read by ``read`` (from
    ``manifest_path``, default next to the model), the file it names, its sha256, then the session.
    ``arena``: onnxruntime's CPU memory arena, which keeps the largest inference's intermediates for the
    next one (faster; off gives them back after each inference)."""
    import onnxruntime as ort

    p = Path(onnx_path)
    mp = Path(manifest_path) if manifest_path else p.with_suffix(".json")
    if not p.is_file():
        raise ModelError(f"{p}: model file missing")
    m = read(mp)
    if Path(m["onnx"]).name != p.name:
        raise ModelError(f"{mp}: describes {m['onnx']!r}, not {p.name!r}")
    digest = sha256_file(p)
    if digest != m["sha256"]:
        raise ModelError(f"{p}: sha256 {digest[:16]}… does not match the manifest's {str(m['sha256'])[:16]}… "
                         "(corrupt or a different model)")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.enable_cpu_mem_arena = bool(arena)
    try:
        sess = ort.InferenceSession(str(p), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:   # noqa: BLE001 - onnxruntime raises several types for a bad graph
        raise ModelError(f"{p}: onnxruntime cannot load it ({exc})") from None
    return p, m, sess


def load_depth_model(onnx_path, manifest_path=None, *, threads: int = 1, arena: bool = True) -> DepthModel:
    """Check the manifest (format, sha256, I/O names and shapes) and open the model with onnxruntime.

    Parameters
    ----------
    onnx_path : path of the ``.onnx`` file
    manifest_path : path of its manifest (default: the same path with ``.json``)
    threads : onnxruntime intra-op threads
    arena : onnxruntime's CPU memory arena (see :func:`open_checked`)

    Raises
    ------
    ModelError
        Missing or corrupt file, checksum mismatch, a manifest that disagrees with the graph.
    """
    p, m, sess = open_checked(onnx_path, manifest_path, read_manifest, threads=threads, arena=arena)
    got_in = {i.name: _session_shape(i.shape) for i in sess.get_inputs()}
    want_in = {i["name"]: i["shape"] for i in m["inputs"]}
    if got_in != want_in:
        raise ModelError(f"{p}: graph inputs {got_in} differ from the manifest's {want_in}")
    got_out = [(o.name, _session_shape(o.shape)) for o in sess.get_outputs()]
    if got_out != [EXPECTED_OUTPUT]:
        raise ModelError(f"{p}: graph outputs {got_out} differ from {[EXPECTED_OUTPUT]}")
    return DepthModel(sess, m, p)


def load_named(path, loader, what: str):
    """``loader(path)`` with a :class:`ModelError` that names the file given and what it should have been
    (``what``: "grasp model", …) — the message every command and the run give for a wrong model."""
    try:
        return loader(path)
    except ModelError as exc:
        msg = str(exc)
        raise ModelError(msg if msg.startswith(str(path)) else f"{path}: {what}: {msg}") from None
