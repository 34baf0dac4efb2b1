"""Property tests of the settings loaders: the TI ``.cfg`` reader, the TOML configuration loader and
the calibration JSON loader. Every input either gives a valid object or raises ConfigError with a
one-line message; nothing else escapes."""
import json
import math
import string

import numpy as np
import pytest
import tomli_w
from hypothesis import example, given
from hypothesis import strategies as st

from fusegrasp.config import ConfigError, config_to_dict, default_config, load_config, parse_cfg, read_cfg, to_cfg_lines
from fusegrasp.config.validate import _leaves, validate
from fusegrasp.radar.calibration import (MAX_CHANNEL_DELAY_S, MAX_RANGE_BIAS_M, CalibrationParams,
                                         load_calibration)

BASE_LINES = to_cfg_lines(default_config())
COMMANDS = sorted({line.split()[0] for line in BASE_LINES} | {"cfarCfg", "fooCfg", "version"})
NUMBER_TEXT = st.one_of(
    st.integers(-10 ** 6, 10 ** 6).map(str),
    st.floats().map(repr),
    st.sampled_from(["inf", "-inf", "nan", "1e400", "-1e400", "1e-400", "9" * 400, "9" * 5000, "1_0", "0x10",
                     "1000000000", "-1", "0.5", "%", ""]),
    st.text(alphabet=string.printable, max_size=6),
)
SPECIAL = st.sampled_from([math.nan, math.inf, -math.inf, 10 ** 400, -(10 ** 30), 1e300, 0, -1, True])
SCALARS = st.one_of(st.booleans(), st.integers(), st.floats(), st.text(max_size=5), SPECIAL)
CONFIG_TREE = config_to_dict(default_config())
CONFIG_KEYS = [k for k, _ in _leaves(CONFIG_TREE)]


def _one_line(exc: ConfigError) -> None:
    assert "\n" not in str(exc) and len(str(exc)) < 1000, str(exc)


def _all_finite(cfg) -> None:
    """Every number of an accepted configuration is finite (checked apart from the limits table)."""
    for key, value in _leaves(config_to_dict(cfg)):
        for v in np.ravel(np.asarray(value, dtype=object)):
            assert isinstance(v, str) or math.isfinite(v), (key, value)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_config")


# ------------------------------------------------------------------------------------ .cfg reader

@st.composite
def cfg_texts(draw):
    """The default .cfg with a few edits: an argument replaced, a line dropped, a random line added."""
    lines = [line.split() for line in BASE_LINES]
    for _ in range(draw(st.integers(0, 4))):
        op = draw(st.sampled_from(["token", "token", "drop", "insert"]))
        if op == "token":
            words = lines[draw(st.integers(0, len(lines) - 1))] if lines else []
            if len(words) > 1:
                words[draw(st.integers(1, len(words) - 1))] = draw(NUMBER_TEXT)
        elif op == "drop" and lines:
            del lines[draw(st.integers(0, len(lines) - 1))]
        else:
            lines.insert(draw(st.integers(0, len(lines))),
                         [draw(st.sampled_from(COMMANDS))] + draw(st.lists(NUMBER_TEXT, max_size=26)))
    return "\n".join(" ".join(words) for words in lines)


def _base_with(old: str, new: str) -> str:
    return "\n".join(BASE_LINES).replace(old, new)


@given(cfg_texts())
@example(_base_with("channelCfg 15 5 0", "channelCfg 15 5 inf"))
@example(_base_with("61.875 1 256", "61.875 nan 256"))     # profileCfg txStartTime
def test_cfg_reader_gives_a_valid_config_or_a_config_error(text):
    try:
        parsed = parse_cfg(text)
    except ConfigError as exc:
        _one_line(exc)
        return
    validate(parsed.config)
    _all_finite(parsed.config)
    assert all(math.isfinite(abs(g)) and abs(g.real) <= 1 and abs(g.imag) <= 1 for g in parsed.comp.gains)


@given(st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)))
def test_cfg_file_of_any_bytes_gives_a_config_error(workdir, data):
    path = workdir / "any.cfg"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as info:     # no channelCfg/profileCfg/frameCfg survive random bytes whole
        read_cfg(path)
    _one_line(info.value)


# ------------------------------------------------------------------------------------ TOML loader

TOML_VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=3)
                           | st.dictionaries(st.text(max_size=4), inner, max_size=2), max_leaves=6)


@st.composite
def config_dicts(draw):
    """Overrides of one to three fields of the default configuration (or unknown keys)."""
    out: dict = {}
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.one_of(st.sampled_from(CONFIG_KEYS), st.just("scan.nxx"), st.just("gripper.width_m")))
        section, name = key.split(".")
        value = draw(TOML_VALUES)
        default = CONFIG_TREE.get(section, {}).get(name)
        if isinstance(default, list) and draw(st.booleans()):   # one element of an array field
            value = [value] + default[1:]
        out.setdefault(section, {})[name] = value
    return out


@given(config_dicts())
@example({"workspace": {"max_speed_m_s": math.nan}})
@example({"scan": {"z0_m": 10 ** 400}})
def test_toml_loader_gives_a_valid_config_or_a_config_error(workdir, overrides):
    path = workdir / "cfg.toml"
    path.write_text(tomli_w.dumps(overrides))
    try:
        cfg = load_config(path)
    except ConfigError as exc:
        _one_line(exc)
        return
    validate(cfg)
    _all_finite(cfg)


@given(st.binary(max_size=200))
def test_toml_file_of_any_bytes_gives_a_config_or_a_config_error(workdir, data):
    path = workdir / "any.toml"
    path.write_bytes(data)
    try:
        validate(load_config(path))
    except ConfigError as exc:
        _one_line(exc)


# ------------------------------------------------------------------------------------ calibration JSON

VALID_CAL = CalibrationParams(gains=np.exp(1j * np.linspace(0, 3, 8)), delays_s=np.linspace(-1e-11, 1e-11, 8),
                              range_bias_m=0.007, target_m=np.array([0.01, -0.02, 0.02]), ref_freq_hz=62e9,
                              diagnostics={"latency_s": 0.003}).to_dict()
JSON_VALUES = st.recursive(st.one_of(st.none(), SCALARS), lambda inner: st.lists(inner, max_size=3)
                           | st.dictionaries(st.text(max_size=4), inner, max_size=2), max_leaves=6)
CAL_KEYS = ["format", "gains", "gains.0", "gains.0.1", "delays_s", "delays_s.7", "range_bias_m", "target_m",
            "target_m.2", "ref_freq_hz", "reference_channel", "full_scale", "diagnostics", "diagnostics.latency_s",
            "extra"]


@st.composite
def calibration_dicts(draw):
    """The valid calibration with one to three values replaced or removed."""
    d = json.loads(json.dumps(VALID_CAL))
    for _ in range(draw(st.integers(1, 3))):
        *path, last = draw(st.sampled_from(CAL_KEYS)).split(".")
        node = d
        for k in path:
            node = node[int(k)] if isinstance(node, list) else node.get(k) if isinstance(node, dict) else None
        if isinstance(node, dict):
            if draw(st.booleans()) or last not in node:
                node[last] = draw(JSON_VALUES)
            else:
                del node[last]
        elif isinstance(node, list) and last.isdigit() and int(last) < len(node):
            node[int(last)] = draw(JSON_VALUES)
    return d


@given(calibration_dicts())
@example({**VALID_CAL, "range_bias_m": 1e9})
@example({**VALID_CAL, "ref_freq_hz": 0})
@example({**VALID_CAL, "full_scale": 10 ** 400})
def test_calibration_loader_gives_sane_params_or_a_config_error(workdir, data):
    path = workdir / "cal.json"
    path.write_text(json.dumps(data))
    try:
        p = load_calibration(path)
    except ConfigError as exc:
        _one_line(exc)
        return
    assert np.all(np.isfinite(p.gains)) and np.all(np.abs(p.gains) > 0)
    assert np.all(np.abs(p.delays_s) <= MAX_CHANNEL_DELAY_S) and abs(p.range_bias_m) <= MAX_RANGE_BIAS_M
    assert 0 <= p.reference_channel < p.n_channels == p.delays_s.size
    assert 60e9 <= p.ref_freq_hz <= 64e9 and (p.full_scale is None or 0 < p.full_scale < math.inf)


@given(st.one_of(st.binary(max_size=200), JSON_VALUES.map(lambda v: json.dumps(v).encode())))
def test_calibration_file_of_any_bytes_gives_a_config_error(workdir, data):
    path = workdir / "any.json"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as info:     # no required key survives: the format tag is missing
        load_calibration(path)
    _one_line(info.value)
