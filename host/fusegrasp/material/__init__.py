"""Material identification (glass, plastic, opaque) per object and the grip force it sets
(docs/material.md). Host side: onnxruntime only.

* :mod:`.radar`: the scan's radar evidence in the camera view (z-stack and sub-bands, dB of full scale);
* :mod:`.objects`: objects found from the completed and raw depth, their features;
* :mod:`.model`: the ONNX classifier and its manifest checks;
* :mod:`.force`: the grip force policy (``[grip]`` of the configuration);
* :mod:`.pipeline`: ``fusegrasp material`` end to end.
"""
from .force import ForceError, GripForce, grip_force, after_test_lift
from .model import CLASSES, MaterialModel, load_material_model

__all__ = ["CLASSES", "ForceError", "GripForce", "MaterialModel", "grip_force", "load_material_model", "after_test_lift"]
