"""The material classifier: an ONNX graph checked against its manifest before onnxruntime opens it.

Manifest (``NAME.json`` beside ``NAME.onnx``), format :data:`MANIFEST_FORMAT`: ``file``, ``sha256``,
``bytes``, ``kind`` (:data:`~.objects.MODEL_FEATURES`), ``classes``, ``features`` (the input's column
names, in order), ``temperature`` (already inside the graph: the output is calibrated), ``training``
and ``test``. Input ``features`` [N, F] float32 of raw feature values (the graph standardises them);
output ``probs`` [N, 3] over :data:`CLASSES`.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..infer.runtime import ModelError, sha256_file
from .objects import MODEL_FEATURES, feature_names

__all__ = ["MANIFEST_FORMAT", "CLASSES", "MaterialModel", "load_material_model"]

MANIFEST_FORMAT = "fusegrasp-material-model/1"
CLASSES = ("glass", "plastic", "opaque")


class MaterialModel:
    def __init__(self, session, manifest: dict, path: Path):
        self.session, self.manifest, self.path = session, manifest, path
        self.kind = manifest["kind"]
        self.features = list(manifest["features"])

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Class probabilities (N, 3) of feature rows (N, F)."""
        x = np.ascontiguousarray(np.atleast_2d(x), np.float32)
        if x.shape[1] != len(self.features):
            raise ValueError(f"{self.path}: {x.shape[1]} features per object, the model takes {len(self.features)}")
        if not np.isfinite(x).all():
            raise ValueError(f"{self.path}: non-finite feature values (columns "
                             f"{[self.features[j] for j in np.where(~np.isfinite(x).all(0))[0]]})")
        (p,) = self.session.run(["probs"], {"features": x})
        if not (np.isfinite(p).all() and np.allclose(p.sum(1), 1, atol=1e-4)):
            raise ModelError(f"{self.path}: the model's output is not a probability over {list(CLASSES)}")
        return p


def load_material_model(onnx_path, manifest_path=None, *, kind: str | None = None) -> MaterialModel:
    """Check the manifest (format, kind, features, checksum, I/O) and open the graph; ``kind``: the kind
    the caller needs (None: any)."""
    import onnxruntime as ort

    path = Path(onnx_path)
    mpath = Path(manifest_path) if manifest_path else path.with_suffix(".json")
    if not path.is_file():
        raise ModelError(f"{path}: no such model file")
    try:
        man = json.loads(mpath.read_text())
    except FileNotFoundError:
        raise ModelError(f"{mpath}: the model's manifest is missing (expected beside {path.name})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{mpath} (manifest of {path}): not a JSON manifest ({exc})") from None
    if not isinstance(man, dict) or man.get("format") != MANIFEST_FORMAT:
        got = man.get("format") if isinstance(man, dict) else type(man).__name__
        raise ModelError(f"{mpath} (manifest of {path}): format {got!r} is not a material model's ({MANIFEST_FORMAT!r}): "
                         "a model of another kind or version")
    mk = man.get("kind")
    if mk not in MODEL_FEATURES:
        raise ModelError(f"{mpath} (manifest of {path}): unknown material model kind {mk!r} (known: {sorted(MODEL_FEATURES)})")
    if kind is not None and mk != kind:
        raise ModelError(f"{mpath} (manifest of {path}): a {mk!r} material model where a {kind!r} one is needed")
    if man.get("features") != feature_names(mk):
        raise ModelError(f"{mpath} (manifest of {path}): its features {man.get('features')} are not this host's {mk!r} features "
                         f"{feature_names(mk)}: a model of another version")
    if tuple(man.get("classes", ())) != CLASSES:
        raise ModelError(f"{mpath} (manifest of {path}): classes {man.get('classes')} are not {list(CLASSES)}")
    if sha256_file(path) != man.get("sha256"):
        raise ModelError(f"{path}: its sha256 does not match the manifest {mpath.name} (a changed or other file)")
    try:
        so = ort.SessionOptions()
        so.intra_op_num_threads = 1
        sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
    except Exception as exc:   # onnxruntime raises its own exception types for unreadable graphs
        raise ModelError(f"{path}: onnxruntime cannot open it ({str(exc).splitlines()[0]})") from None
    ins, outs = sess.get_inputs(), sess.get_outputs()
    if [i.name for i in ins] != ["features"] or [o.name for o in outs] != ["probs"] or ins[0].shape[1] != len(man["features"]):
        raise ModelError(f"{path}: its inputs/outputs {[i.name for i in ins]} → {[o.name for o in outs]} do not "
                         f"match the manifest (features [N, {len(man['features'])}] → probs [N, 3])")
    return MaterialModel(sess, man, path)
