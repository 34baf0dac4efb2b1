"""Configuration: defaults of docs/design.md §3, derived quantities, limits, TI .cfg round trip, errors."""
import math
from pathlib import Path

import numpy as np
import pytest

from fusegrasp.config import (C, ConfigError, config_from_dict, config_to_dict, default_config, derive, dump_config, load_config,
                              load_limits, parse_cfg, read_cfg, to_cfg_lines)
from fusegrasp.config.limits import c_header
from fusegrasp.config.ticfg import RangePhaseComp

STOCK_CFG = Path(__file__).resolve().parents[2] / "firmware" / "tests" / "data" / "ti-oob-demo-2d.cfg"


def test_defaults_match_design():
    d = derive(default_config())
    assert d.freqs_hz[0] == pytest.approx(60e9 + 61.875e12 * 3e-6)
    assert d.freqs_hz[0] / 1e9 == pytest.approx(60.186, abs=1e-3)
    assert d.freqs_hz[-1] == pytest.approx(d.freqs_hz[0] + d.bandwidth_hz * 255 / 256)   # band 60.19-63.79 GHz
    assert d.bandwidth_hz == pytest.approx(3.6e9)
    assert d.range_resolution_m == pytest.approx(C / 7.2e9)
    assert d.ramp_end_freq_hz / 1e9 == pytest.approx(63.836, abs=1e-3)
    assert d.num_channels == 8 and d.ny == 88
    assert d.channel_pitch_m == pytest.approx(C / 62e9 / 4)
    assert d.aperture_size_m[0] == pytest.approx(0.1946, abs=1e-3)
    assert d.aperture_size_m[1] == pytest.approx(0.1064, abs=1e-3)
    assert d.scan_speed_m_s == pytest.approx(0.121, abs=1e-3)
    rx, ry = d.cross_range_resolution_m()
    assert rx == pytest.approx(4.4e-3, abs=0.1e-3) and ry == pytest.approx(8.0e-3, abs=0.2e-3)
    # 8 phase centres on a line at λ/4 pitch
    yc = np.sort(d.phase_centres_m[:, 1])
    assert np.allclose(np.diff(yc), d.channel_pitch_m)


def test_gate_and_link_budget():
    d = derive(default_config())
    assert d.frame_bytes == 640      # 40 header + 528 profiles + 32 timing + 12 CRC TLV, padded to 32
    assert d.max_gate_bins() == 19
    lo, hi = d.gate_range_m
    need_lo, need_hi = d.required_gate_range_m()
    assert lo <= need_lo and hi >= need_hi
    assert d.gate_freqs_hz.shape == (16,)
    assert np.allclose(d.gate_freqs_hz, d.freqs_hz[::16])
    with pytest.raises(ConfigError, match=r"gate.num_bins.*at most 19 bins"):
        config_from_dict({"gate": {"num_bins": 20}})
    config_from_dict({"gate": {"num_bins": 19}})


@pytest.mark.parametrize("section,key,value,match", [
    ("profile", "freq_slope_mhz_per_us", 300.0, r"profile.freq_slope_mhz_per_us.*250"),
    ("profile", "dig_out_sample_rate_ksps", 13000.0, r"dig_out_sample_rate_ksps.*12500"),
    ("profile", "num_adc_samples", 2048, r"num_adc_samples.*1024"),
    ("profile", "ramp_end_time_us", 80.0, r"ramp ends at 64.950 GHz.*64 GHz"),
    ("profile", "adc_start_time_us", 10.0, r"sampling ends.*after the ramp end"),
    ("chirp", "frame_period_ms", 0.1, r"frame_period_ms.*exceed the frame period"),
    ("scan", "z0_m", -0.1, r"scan.z0_m"),
    ("link", "data_baud", 1000000, r"link.data_baud"),
    ("processing", "sg_window_length", 4, r"sg_window_length.*odd"),
    ("processing", "window", "kaiser", r"processing.window"),
])
def test_invalid_values_name_key_and_limit(section, key, value, match):
    with pytest.raises(ConfigError, match=match):
        config_from_dict({section: {key: value}})


def test_unknown_and_mistyped_keys():
    with pytest.raises(ConfigError, match=r"scan.nxx: unknown key"):
        config_from_dict({"scan": {"nxx": 3}})
    with pytest.raises(ConfigError, match=r"scan.nx: expected an integer"):
        config_from_dict({"scan": {"nx": "many"}})


def test_toml_round_trip(tmp_path):
    cfg = default_config().replace(scan={"nx": 41, "passes": 3, "z0_m": 0.3}, gate={"num_bins": 12})
    p = tmp_path / "c.toml"
    dump_config(cfg, p)
    assert load_config(p) == cfg
    p.write_text("[scan]\nz0_m = 0.0\n")
    with pytest.raises(ConfigError, match=r"scan.z0_m.*in .*c.toml"):
        load_config(p)
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.toml")


def test_shipped_default_toml_equals_defaults():
    shipped = Path(__file__).resolve().parents[1] / "fusegrasp" / "config" / "default.toml"
    assert load_config(shipped) == default_config()


def test_cfg_write_read_round_trip():
    cfg = default_config().replace(gate={"first_bin": 5, "num_bins": 14}, processing={"sg_window_length": 9})
    comp = RangePhaseComp.from_channel_gains(0.012, np.exp(1j * np.linspace(0, 2, 8)) * 0.9)
    text = "\n".join(to_cfg_lines(cfg, comp))
    back = parse_cfg(text)
    assert back.config == cfg
    assert back.ignored == []
    assert back.comp.range_bias_m == pytest.approx(0.012)
    assert np.allclose(back.comp.channel_gains(), comp.channel_gains(), atol=1e-4)
    assert np.allclose(back.comp.gains[4:8], 1.0, atol=1e-4)   # TX2 entries stay identity


def test_ti_demo_cfg_is_read_with_ignored_commands():
    parsed = read_cfg(STOCK_CFG)
    ignored = {c for _, c in parsed.ignored}
    assert {"cfarCfg", "multiObjBeamForming", "clutterRemoval", "aoaFovCfg", "CQRxSatMonitor"} <= ignored
    assert parsed.config.profile.freq_slope_mhz_per_us == 166.0
    assert parsed.config.chirp.tx_order == (1, 3) and parsed.config.chirp.num_loops == 32


def _cfg_with(*lines: str, drop: tuple[str, ...] = ()) -> str:
    """The default configuration's .cfg text, each of ``lines`` replacing the line of its command (the
    first one; added before sensorStart if none), the commands in ``drop`` left out."""
    out = [line for line in to_cfg_lines(default_config()) if line.split()[0] not in drop]
    for line in lines:
        cmds = [old.split()[0] for old in out]
        cmd = line.split()[0]
        if cmd in cmds:
            out[cmds.index(cmd)] = line
        else:
            out.insert(len(out) - 1, line)
    return "\n".join(out)


@pytest.mark.parametrize("line,match", [
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 256", r"<cfg>:\d+: profileCfg takes 14 arguments"),
    ("profileCfg 0 60 7 3 62 0 0 abc 1 256 4400 0 0 30", r"non-numeric"),
    ("fooCfg 1 2", r"unknown command 'fooCfg'"),
    ("profileCfg 0 60 7 3 62 0 0 300 1 256 4400 0 0 30", r"freq_slope_mhz_per_us.*250"),
])
def test_cfg_errors(line, match):
    with pytest.raises(ConfigError, match=match):
        parse_cfg(_cfg_with(line))


@pytest.mark.parametrize("line,match", [
    # non-finite or huge numbers: each named by its line and argument, never an OverflowError
    ("profileCfg inf 60 7 3 62 0 0 61.875 1 256 4400 0 0 30", r"<cfg>:\d+: profileCfg argument 1: inf must be finite"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 1e400 4400 0 0 30", r"profileCfg argument 10: inf must be finite"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 " + "9" * 100_000 + " 4400 0 0 30", r"profileCfg argument 10: inf must be finite"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 nan 256 4400 0 0 30", r"profileCfg argument 9: nan must be finite"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 256.5 4400 0 0 30", r"profileCfg argument 10: expected an integer, got 256.5"),
    ("channelCfg 15 5 " + "9" * 400, r"channelCfg argument 3: inf must be finite"),
    # indices bounded before they are used (a billion chirps would be a billion loop turns)
    ("chirpCfg 0 100000 0 0 0 0 0 1", r"chirpCfg endIdx: 100000 is outside \[0, 31\].*frame.chirp_index_max"),
    ("chirpCfg 1 0 0 0 0 0 0 1", r"startIdx 1 is after endIdx 0"),
    ("frameCfg 0 99999 1 0 10 1 0", r"frameCfg chirpEndIdx: 99999 is outside \[0, 31\]"),
    ("chirpCfg 0 0 7 0 0 0 0 1", r"chirpCfg profileId: 7 is outside \[0, 3\].*chirp.profile_id_max"),
    ("chirpCfg 0 0 2 0 0 0 0 1", r"chirp 0 uses profile 2, which no profileCfg defines"),
    ("chirpCfg 0 0 0 0 0.5 0 0 1", r"variations \[0.0, 0.5, 0.0, 0.0\] must be 0"),
    ("compRangeBiasAndRxChanPhase 0 " + "2 0 " * 12, r"compRangeBiasAndRxChanPhase argument 2: 2 is outside \[-1, 1\]"),
    # fields of profileCfg that were not checked
    ("profileCfg 9 60 7 3 62 0 0 61.875 1 256 4400 0 0 30", r"<cfg>:\d+: profileCfg profileId: 9 is outside \[0, 3\]"),
    ("profileCfg 0 60 7 3 62 0 999 61.875 1 256 4400 0 0 30", r"profile.tx_phase_shifter: 999 is outside \[0, 255\]"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 5 0 30", r"profile.hpf_corner_freq1: 5 is outside \[0, 3\]"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 -1 30", r"profile.hpf_corner_freq2: -1 is outside \[0, 3\]"),
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0 -64", r"profile.rx_gain_db: -64 is outside \[0, 255\]"),
])
def test_cfg_numbers_and_indices_are_checked(line, match):
    with pytest.raises(ConfigError, match=match):
        parse_cfg(_cfg_with(line))


@pytest.mark.parametrize("drop", [
    ("channelCfg", "profileCfg", "frameCfg", "chirpCfg", "sensorStop", "sensorStart", "flushCfg"),  # nothing left
    ("channelCfg",), ("profileCfg",), ("frameCfg",),
])
def test_cfg_without_channels_profile_or_frame_is_refused(drop):
    text = _cfg_with(drop=drop)
    missing = [cmd for cmd in ("channelCfg", "profileCfg", "frameCfg") if cmd in drop]
    with pytest.raises(ConfigError, match=rf"<cfg>: no {', '.join(missing)}: a .cfg must set"):
        parse_cfg(text)
    with pytest.raises(ConfigError, match="<cfg>: no channelCfg, profileCfg, frameCfg"):
        parse_cfg("")


def test_settings_files_that_cannot_be_read_name_the_file(tmp_path):
    (tmp_path / "dir.cfg").mkdir()
    bad = tmp_path / "bad.cfg"
    bad.write_bytes(_cfg_with().encode() + b"\n% caf\xe9\n")
    for path, match in ((tmp_path / "missing.cfg", r"missing.cfg: .cfg file does not exist"),
                        (tmp_path / "dir.cfg", r"dir.cfg: is a directory"),
                        (bad, r"bad.cfg:\d+: byte 0xe9 at offset \d+ is not UTF-8")):
        with pytest.raises(ConfigError, match=match):
            read_cfg(path)
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_bytes(b"[scan]\nnx = 33 # \xff\n")
    with pytest.raises(ConfigError, match=r"bad.toml:2: byte 0xff at offset 17 is not UTF-8"):
        load_config(bad_toml)
    with pytest.raises(ConfigError, match=r"dir.cfg: is a directory, not a configuration file"):
        load_config(tmp_path / "dir.cfg")
    for text, match in (("[scan]\nnx = " + "9" * 100_000, r"not valid TOML: Exceeds the limit"),
                        ("[scan]\nz0_m = " + "9" * 400, r"scan.z0_m: an integer of 400 digits is not a finite"),
                        ("a = " + "[" * 5000, r"not valid TOML: arrays or tables nested too deeply")):
        bad_toml.write_text(text)
        with pytest.raises(ConfigError, match=match):
            load_config(bad_toml)


@pytest.mark.parametrize("section,key,value,match", [
    ("scan", "dx_m", float("nan"), r"scan.dx_m: nan m must be finite"),
    ("scan", "centre_xy_m", [float("nan"), 0.0], r"scan.centre_xy_m\[0\]: nan m must be finite"),
    ("scan", "turn_time_s", float("inf"), r"scan.turn_time_s: inf s must be finite"),
    ("scan", "settle_time_s", float("nan"), r"scan.settle_time_s: nan s must be finite"),
    ("scan", "turn_time_s", 1e6, r"scan.turn_time_s: 1e\+06 s is outside \[0, 60\] s"),
    ("workspace", "x_m", [float("-inf"), float("inf")], r"workspace.x_m\[0\]: -inf m must be finite"),
    ("workspace", "y_m", [-0.35, 350.0], r"workspace.y_m\[1\]: 350 m is outside \[-2, 2\] m"),
    ("workspace", "max_speed_m_s", float("nan"), r"workspace.max_speed_m_s: nan m/s must be finite"),
    ("workspace", "max_speed_m_s", float("inf"), r"workspace.max_speed_m_s: inf m/s must be finite"),
    ("workspace", "max_speed_m_s", 0.0, r"workspace.max_speed_m_s: 0 m/s is outside \[0.001, 2\]"),
    ("antenna", "rx_m", [[0.0, float("nan"), 0.0]] * 4, r"antenna.rx_m\[0\]\[1\]: nan m must be finite"),
    ("profile", "profile_id", 4, r"profile.profile_id: 4 is outside \[0, 3\] \(IWR6843 limits: chirp.profile_id_max\)"),
    ("profile", "tx_phase_shifter", -1, r"profile.tx_phase_shifter: -1 is outside \[0, 255\]"),
    ("profile", "hpf_corner_freq1", 4, r"profile.hpf_corner_freq1: 4 is outside \[0, 3\]"),
    ("profile", "tx_start_time_us", float("nan"), r"profile.tx_start_time_us: nan us must be finite"),
    ("chirp", "num_frames", 10 ** 6, r"chirp.num_frames: 1000000 frames is outside \[0, 65535\]"),
    ("chirp", "tx_order", [1, 1], r"chirp.tx_order\[1\]: TX1 chirps twice"),
    ("scan", "nx", 10 ** 9, r"scan.nx: 1000000000 frames is outside \[2, 2048\]"),
])
def test_every_numeric_field_is_finite_and_within_its_limit(section, key, value, match):
    with pytest.raises(ConfigError, match=match):
        config_from_dict({section: {key: value}})


def _with_leaf(tree: dict, key: str, value) -> dict:
    """A copy of the nested ``tree`` with the field ``key`` (its first element, for an array) set."""
    section, name = key.split(".")
    field = tree[section][name]
    if isinstance(field, list):
        field = [_with_leaf({"s": {"f": field[0]}}, "s.f", value)["s"]["f"]] + field[1:]
    else:
        field = value
    return {section: {name: field}}


def test_every_numeric_field_has_a_limit_and_refuses_nan_inf_and_overflow():
    from fusegrasp.config.validate import FIELD_LIMITS, _leaves

    tree = config_to_dict(default_config())
    numeric = {k for k, v in _leaves(tree) if not isinstance(v, str)}
    assert numeric == set(FIELD_LIMITS)
    for key in numeric:
        for bad in (float("nan"), float("inf"), float("-inf"), 10 ** 400, True, "1"):
            with pytest.raises(ConfigError) as info:
                config_from_dict(_with_leaf(tree, key, bad))
            assert info.value.key.startswith(key), (key, bad, str(info.value))


CONFIG_DOC = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"


def _doc_rows(table: str) -> dict[str, tuple[float, float]]:
    """``{field: (min, max)}`` of one limits table of docs/configuration.md."""
    import re

    block = re.search(rf"<!-- limits:{table} -->\n(.*?)<!-- /limits:{table} -->", CONFIG_DOC.read_text(), re.S)
    assert block, f"docs/configuration.md has no {table} table"
    rows = {}
    for line in block.group(1).splitlines()[2:]:
        key, lo, hi = (cell.strip() for cell in line.strip("|").split("|")[:3])
        rows[key.strip("`")] = tuple(float("inf") if v == "unbounded" else float(v) for v in (lo, hi))
    return rows


def test_limits_doc_matches_the_code(tmp_path):
    from fusegrasp.config.limits_doc import main, render
    from fusegrasp.config.validate import FIELD_LIMITS

    doc = CONFIG_DOC.read_text()
    assert render(doc) == doc, "docs/configuration.md is stale: python -m fusegrasp.config.limits_doc --write it"
    assert {k.removesuffix("[i]") for k in _doc_rows("config")} == set(FIELD_LIMITS)
    assert main(["--check", str(CONFIG_DOC)]) == 0
    # a hand-edited figure, or a table dropped from the doc, is caught
    stale = tmp_path / "configuration.md"
    stale.write_text(doc.replace("| `scan.nx` | 2 | 2048 |", "| `scan.nx` | 2 | 4096 |"))
    assert stale.read_text() != doc and main(["--check", str(stale)]) == 1
    assert main(["--write", str(stale)]) == 0 and stale.read_text() == doc
    stale.write_text(doc.replace("<!-- /limits:cfg -->", ""))
    assert main(["--check", str(stale)]) == 2
    assert main(["--check", str(tmp_path / "missing.md")]) == 2


def test_documented_field_limits_are_the_ones_enforced():
    """Just outside each documented bound is refused, naming the field; the bounds themselves pass
    the field check."""
    from fusegrasp.config import Config
    from fusegrasp.config.schema import _from_dict
    from fusegrasp.config.validate import check_fields

    tree = config_to_dict(default_config())
    for key, (lo, hi) in _doc_rows("config").items():
        key = key.removesuffix("[i]")
        section, name = key.split(".")
        leaf = tree[section][name]
        while isinstance(leaf, list):
            leaf = leaf[0]
        for bound, outside in ((lo, -1), (hi, 1)):
            step = 1 if isinstance(leaf, int) else max(abs(bound), 1.0) * 1e-6
            with pytest.raises(ConfigError, match=r"is outside") as info:
                config_from_dict(_with_leaf(tree, key, bound + outside * step))
            assert info.value.key.startswith(key), (key, str(info.value))
            if math.isfinite(bound):    # the bound itself is inside (the checks between fields aside)
                check_fields(_from_dict(Config, _with_leaf(tree, key, bound)))


def test_limits_header_has_every_key():
    lim = load_limits()
    h = c_header(lim)
    assert "#define IWR6843_RF_SLOPE_MAX_MHZ_PER_US (250.0)" in h
    assert "IWR6843_LINK_DATA_BAUD_RATES_COUNT 6" in h
    n_keys = sum(len(v) for v in lim.values())
    assert h.count("#define IWR6843_") >= n_keys


def test_device_gains_are_the_q15_values_the_firmware_multiplies_in():
    from fusegrasp.config import RangePhaseComp

    g = RangePhaseComp().device_gains((1, 3))
    assert g.shape == (8,) and np.allclose(g, 32767 / 32768)      # "1 0" saturates in Q15, as the SDK does
    c = RangePhaseComp.from_channel_gains(0.0, np.full(8, 0.5 - 0.25j))
    assert np.allclose(c.device_gains(), 0.5 - 0.25j)              # exactly representable values stay
