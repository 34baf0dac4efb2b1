"""The trained ONNX models the host ships, each with its manifest (``NAME.json``) and model card (``NAME.md``).

They are package data, so ``pip install .`` carries them: :func:`shipped_model` finds one wherever the
package is installed. ``fusegrasp`` is the RGB-D + radar depth model, ``camera_cvae`` the camera-only
CVAE of the same training run (docs/depth-model.md).
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["MODELS_DIR", "shipped_model", "shipped_models"]

#: the folder holding the shipped models (a real folder: setuptools installs package data unzipped)
MODELS_DIR = Path(str(resources.files(__name__)))


def shipped_model(name: str = "fusegrasp") -> Path:
    """The path of the shipped model ``name`` (.onnx); ValueError lists the shipped ones if it is not one."""
    p = MODELS_DIR / f"{name}.onnx"
    if not p.is_file():
        raise ValueError(f"no shipped model {name!r} in {MODELS_DIR}; shipped: {', '.join(shipped_models()) or 'none'}")
    return p


def shipped_models() -> list[str]:
    return sorted(p.stem for p in MODELS_DIR.glob("*.onnx"))
