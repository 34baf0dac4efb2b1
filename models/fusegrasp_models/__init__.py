"""FuseGrasp depth networks (PyTorch; training only — the host runs the exported ONNX).

Modules: :mod:`.nets` (CVAE after Table I, radar encoder and fusion, baselines), :mod:`.losses`
(Eq. 12–13), :mod:`.data` (the generated datasets through the host's readers), :mod:`.train` (budgeted
two-stage training, checkpoints, DDP), :mod:`.export` (ONNX, manifest, parity), :mod:`.evaluate`
(tables, error vs height, figures). See docs/depth-model.md.
"""
