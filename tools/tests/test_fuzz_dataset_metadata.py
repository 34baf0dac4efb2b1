"""Property: whatever JSON a dataset folder's metadata files and intrinsics hold, ``scan_dataset`` and
``read_view`` either work or raise ``DatasetError`` (with the offending path); nothing else escapes."""
import atexit
import functools
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, strategies as st

from fusegrasp_sim.dataset import DatasetError, read_view, scan_dataset

FIX = Path(__file__).parent / "fixtures" / "transcg_tiny"

json_values = st.recursive(st.none() | st.booleans() | st.integers(-3, 3) | st.floats() | st.text(max_size=4),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                                        max_size=3), max_leaves=6)
scene_ids = st.lists(st.one_of(st.integers(-1, 3), json_values), max_size=3)
metadata = st.fixed_dictionaries({}, optional={"train": scene_ids, "test": scene_ids, "total_scenes": json_values})
scene_metadata = st.fixed_dictionaries({}, optional={"D435_valid_perspective_list": scene_ids,
                                                     "L515_valid_perspective_list": scene_ids, "type": json_values})
matrices = st.one_of(st.just(np.eye(3)), st.just(np.full((3, 3), np.nan)), st.just(np.zeros(4)),
                     st.just(np.array(["a"] * 9).reshape(3, 3)))


@functools.cache
def _root() -> Path:
    """One copy of the fixture; every example rewrites all the files it varies."""
    tmp = tempfile.mkdtemp()
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    shutil.copytree(FIX, Path(tmp) / "tcg")
    return Path(tmp) / "tcg"


@given(top=st.one_of(metadata, json_values), scene=st.one_of(scene_metadata, json_values), k=matrices,
       raw=st.binary(max_size=8) | st.none())
def test_any_metadata_scans_or_raises_dataset_error(top, scene, k, raw):
    root = _root()
    (root / "metadata.json").write_text(json.dumps(top))
    if raw is None:
        (root / "scene1" / "metadata.json").write_text(json.dumps(scene))
    else:
        (root / "scene1" / "metadata.json").write_bytes(raw)
    np.save(root / "camera_intrinsics" / "2-camIntrinsics-L515.npy", k)
    try:
        views, intr, problems = scan_dataset(root, "train")
    except DatasetError as exc:
        assert str(exc).startswith(str(root))
        return
    assert all(p.startswith(str(root)) for p in problems)
    if views:                       # the last one: an L515 view where the scene lists one
        try:
            read_view(views[-1], intr, size=(32, 24))
        except DatasetError as exc:
            assert str(exc).startswith(str(root))
