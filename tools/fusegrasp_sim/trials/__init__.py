"""Grasp trials in a MuJoCo trial world built from the generator's scenes (docs/trials.md): the world
(:mod:`.world`, :mod:`.physics`), its arm and gripper controllers on the CAN bus (:mod:`.rig`), the crush
judgement (:mod:`.wall`), policies (:mod:`.policies`), the retrieval runner (:mod:`.runner`) and the
``fusegrasp trials`` command (:mod:`.cli`)."""
