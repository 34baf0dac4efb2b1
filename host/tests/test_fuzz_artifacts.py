"""Property-based fuzzing of the files a user hands the host besides sessions: the depth model's manifest
(and the depths the model gives back) and the flasher's meta image (built from ELF / RPRC inputs, or read
back). Every input either works or raises the documented error: ``ModelError`` for the manifest and the
model output, ``MetaImageError`` for the meta image. Bounded by the shared profile in the root
conftest.py; ``make fuzz-long`` runs many more examples."""
from __future__ import annotations

import copy
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from fusegrasp.flash import metaimage as M  # noqa: E402
from fusegrasp.infer.runtime import EXPECTED_INPUTS, EXPECTED_OUTPUT, DepthModel, ModelError, read_manifest  # noqa: E402
from fusegrasp.flash.fixtures import synthetic_bss, synthetic_image, synthetic_mss_elf  # noqa: E402
from fusegrasp.models import MODELS_DIR  # noqa: E402

SHIPPED_MANIFEST = MODELS_DIR / "fusegrasp.json"
GOOD_MANIFEST = json.loads(SHIPPED_MANIFEST.read_text())

# ------------------------------------------------------------------------------------------ manifest

#: any JSON value, as json.loads can give it (huge ints and non-finite floats included)
JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.sampled_from([2 ** 64, -2 ** 70, 10 ** 400]) | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=20)


def _check_manifest(tmp_path: Path, text: str | bytes) -> dict | None:
    """read_manifest on ``text``: the manifest if it is accepted, None if refused with ModelError."""
    p = tmp_path / "m.json"
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        m = read_manifest(p)
    except ModelError as exc:
        assert str(exc).startswith(str(p)), exc
        assert "\n" not in str(exc)
        return None
    # accepted: everything the loader and the CLI rely on holds
    assert isinstance(m["onnx"], str) and isinstance(m["sha256"], str)
    ins = {e["name"]: e["shape"] for e in m["inputs"]}
    assert ins and all(EXPECTED_INPUTS[k] == v for k, v in ins.items())
    assert [(o["name"], o["shape"]) for o in m["outputs"]] == [EXPECTED_OUTPUT]
    lo, hi = m["depth_range_m"]
    assert math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi
    return m


def _set_path(doc, path, value):
    """``doc`` with the item at ``path`` (keys / indices, as far as they reach) replaced or deleted."""
    node = doc
    for k in path[:-1]:
        if isinstance(node, dict) and node:
            node = node[sorted(node)[k % len(node)]] if isinstance(k, int) else node.setdefault(k, {})
        elif isinstance(node, list) and node:
            node = node[k % len(node)] if isinstance(k, int) else node[0]
        else:
            return doc
    last = path[-1]
    if isinstance(node, dict):
        key = sorted(node)[last % len(node)] if isinstance(last, int) and node else last
        if value is _DELETE:
            node.pop(key, None)
        else:
            node[key] = value
    elif isinstance(node, list) and node:
        i = last % len(node) if isinstance(last, int) else 0
        if value is _DELETE:
            del node[i]
        else:
            node[i] = value
    return doc


_DELETE = object()
PATH = st.lists(st.integers(0, 40) | st.sampled_from(["inputs", "outputs", "depth_range_m", "name", "shape",
                                                      "onnx", "sha256", "format"]), min_size=1, max_size=4)


def test_the_shipped_manifest_is_accepted(tmp_path):
    assert _check_manifest(tmp_path, json.dumps(GOOD_MANIFEST)) is not None


@given(st.binary(max_size=300))
def test_manifest_bytes(tmp_path_factory, data):
    _check_manifest(tmp_path_factory.mktemp("m"), data)


@given(JSON)
def test_manifest_any_json(tmp_path_factory, doc):
    _check_manifest(tmp_path_factory.mktemp("m"), json.dumps(doc))


@given(st.lists(st.tuples(PATH, JSON | st.just(_DELETE)), min_size=1, max_size=3))
def test_manifest_mutated(tmp_path_factory, edits):
    """The shipped manifest with items replaced by any JSON value or deleted, at any depth."""
    doc = copy.deepcopy(GOOD_MANIFEST)
    for path, value in edits:
        doc = _set_path(doc, path, value)
    _check_manifest(tmp_path_factory.mktemp("m"), json.dumps(doc))


@given(st.sampled_from(["1" * 5000, "1e400", "-1e400", "NaN", "Infinity", "[" * 3000 + "]" * 3000]))
def test_manifest_numbers_json_itself_refuses(tmp_path_factory, number):
    """Numbers (and nesting) the JSON reader cannot take or turns non-finite, as the depth range."""
    text = json.dumps(GOOD_MANIFEST).replace('"depth_range_m": [', f'"depth_range_m": [{number}, ', 1)
    assert _check_manifest(tmp_path_factory.mktemp("m"), text) is None


class _Graph:
    """An onnxruntime session stand-in that returns a given output."""

    def __init__(self, out):
        self.out = out

    def get_inputs(self):
        return []

    def run(self, names, feeds):
        return [self.out]


@given(hnp.arrays(np.float32, hnp.array_shapes(min_dims=4, max_dims=4, max_side=3),
                  elements=st.floats(-1.0, 3.0, width=32) | st.sampled_from([np.nan, np.inf, -np.inf])))
def test_model_output_in_range_or_refused(out):
    """A depth outside the manifest's range (or non-finite) never comes back from predict."""
    model = DepthModel(_Graph(out), GOOD_MANIFEST, Path("m.onnx"))
    lo, hi = model.depth_range_m
    try:
        got = model.predict(None, None, None, None)[:, None]
    except ModelError as exc:
        assert str(exc).startswith("m.onnx: ") and "depth_range_m" in str(exc)
        tol = 4 * float(np.finfo(np.float32).eps) * max(hi, 1.0)
        assert (~np.isfinite(out) | (out < lo - tol) | (out > hi + tol)).any()
    else:
        assert np.isfinite(got).all() and got.min(initial=lo) >= lo - 1e-5 and got.max(initial=hi) <= hi + 1e-5


@pytest.mark.parametrize("edit, says", [
    (("inputs", "rgb"), "manifest 'inputs' must be a list"),
    (("inputs", ["rgb"]), "manifest inputs[0] needs a string 'name'"),
    (("outputs", [{"shape": ["N", 1, 240, 320]}]), "manifest outputs[0] needs a string 'name'"),
    (("outputs", {"depth_out": 1}), "manifest 'outputs' must be a list"),
    (("depth_range_m", [0.5, 0.1]), "'depth_range_m' must be [lo, hi]"),
    (("depth_range_m", None), "'depth_range_m' must be [lo, hi]"),
    (("depth_range_m", [0, 10 ** 400]), "'depth_range_m' must be [lo, hi]"),
    (("depth_range_m", [-2 ** 70, 1]), "'depth_range_m' must be [lo, hi]"),
    (("onnx", 3), "manifest 'onnx' must be a string"),
])
def test_malformed_manifests_name_what_is_wrong(tmp_path, edit, says):
    doc = copy.deepcopy(GOOD_MANIFEST)
    doc[edit[0]] = edit[1]
    (tmp_path / "m.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=r"^" + str(tmp_path / "m.json") + ".*" + __import__("re").escape(says)):
        read_manifest(tmp_path / "m.json")


def test_a_depth_below_the_range_is_refused():
    """A graph giving -0.07 m (below the manifest's range) is refused rather than used."""
    out = np.full((1, 1, 4, 4), 0.5, np.float32)
    out[0, 0, 1, 2] = -0.07
    model = DepthModel(_Graph(out), GOOD_MANIFEST, Path("m.onnx"))
    with pytest.raises(ModelError, match=r"1 of 16 output depths are outside .* \(e.g. -0.07 m\)"):
        model.predict(None, None, None, None)
    out[0, 0, 1, 2] = 0.3
    assert model.predict(None, None, None, None).shape == (1, 4, 4)


# ---------------------------------------------------------------------------------------- meta image

MSS_ELF = synthetic_mss_elf(code_size=200, data_size=24)
BSS_RPRC = synthetic_bss(size=160)
GOOD_IMAGE = synthetic_image(mss_size=200, bss_size=160)


def _mutated(base: bytes):
    """``base`` with bytes flipped, overwritten, cut or appended."""
    @st.composite
    def strat(draw):
        data = bytearray(base)
        for _ in range(draw(st.integers(1, 4))):
            kind = draw(st.sampled_from(["flip", "word", "cut", "append"]))
            if kind == "cut":
                data = data[:draw(st.integers(0, len(data)))]
            elif kind == "append":
                data += draw(st.binary(min_size=1, max_size=16))
            elif data:
                at = draw(st.integers(0, len(data) - 1))
                if kind == "flip":
                    data[at] ^= 1 << draw(st.integers(0, 7))
                else:
                    word = struct.pack("<I", draw(st.sampled_from([0, 1, 0xFFFFFFFF, 0x80000000])
                                                  | st.integers(0, 0xFFFFFFFF)))
                    data[at:at + 4] = word
        return bytes(data)
    return strat()


def _read_or_refuse(image: bytes):
    try:
        info = M.read_metaimage(image)
    except MetaImageError as exc:
        assert str(exc) and "\n" not in str(exc)
        return None
    assert 1 <= len(info.files) <= M.MAX_FILES
    assert any(f.core_id == M.CORE_MSS for f in info.files)
    return info


MetaImageError = M.MetaImageError


def test_metaimage_refuses_an_elf_bss_and_unknown_rprc_versions():
    with pytest.raises(MetaImageError, match=r"^BSS image is an ELF, not TI's RPRC image"):
        M.build_xwr68xx_image(MSS_ELF, MSS_ELF)
    v2 = bytearray(BSS_RPRC)
    v2[16:20] = struct.pack("<I", 2)                 # the RPRC header's version word
    with pytest.raises(MetaImageError, match=r"BSS image: unknown RPRC version 2"):
        M.build_xwr68xx_image(MSS_ELF, bytes(v2))
    for word in (0x1FFFFFFFF, -1):
        with pytest.raises(MetaImageError, match=r"shMemAlloc .* is not a 32-bit header word"):
            M.build_xwr68xx_image(MSS_ELF, BSS_RPRC, shmem_alloc=word)
    assert M.read_metaimage(M.build_xwr68xx_image(MSS_ELF, BSS_RPRC)).shmem_alloc == M.DEFAULT_SHMEM_ALLOC


@given(st.binary(max_size=400) | _mutated(GOOD_IMAGE))
def test_read_metaimage(data):
    info = _read_or_refuse(data)
    if data == GOOD_IMAGE:
        assert info is not None


@given(st.binary(max_size=200) | _mutated(MSS_ELF) | _mutated(BSS_RPRC),
       st.binary(max_size=200) | _mutated(BSS_RPRC) | _mutated(MSS_ELF) | st.none(),
       st.none() | _mutated(BSS_RPRC) | _mutated(MSS_ELF),
       st.integers(-2, 2 ** 33) | st.sampled_from([6, 0, 0xFFFFFFFF, 0x1FFFFFFFF, -1]) | st.just(True))
def test_build_metaimage(mss, bss, dss, shmem):
    """Any MSS, BSS, DSS and shMemAlloc: a built image is one the reader (and so the flasher) accepts and
    holds exactly the files given; anything else is a MetaImageError naming which input is wrong."""
    names = ("MSS image mss.elf", "BSS image bss.bin", "DSS image dss.bin")
    try:
        image = M.build_xwr68xx_image(mss, bss, dss, shmem_alloc=shmem, names=names)
    except MetaImageError as exc:
        text = str(exc)
        assert text and "\n" not in text
        assert any(n in text for n in names) or "shMemAlloc" in text or "BSS" in text or "meta image" in text, text
        return
    info = _read_or_refuse(image)
    assert info is not None
    assert info.shmem_alloc == shmem and not isinstance(shmem, bool)
    assert [f.core_id for f in info.files] == [M.CORE_MSS, M.CORE_BSS] + ([M.CORE_DSS] if dss else [])
