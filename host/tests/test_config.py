"""Configuration: defaults of DESIGN.md §3, derived quantities, limits, TI .cfg round trip, errors."""
from pathlib import Path

import numpy as np
import pytest

from fusegrasp.config import (C, ConfigError, config_from_dict, default_config, derive, dump_config, load_config,
                              load_limits, parse_cfg, read_cfg, to_cfg_lines)
from fusegrasp.config.limits import c_header
from fusegrasp.config.ticfg import RangePhaseComp

SHARED_CFG = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "ti-oob-demo-2d.cfg"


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
    parsed = read_cfg(SHARED_CFG)
    ignored = {c for _, c in parsed.ignored}
    assert {"cfarCfg", "multiObjBeamForming", "clutterRemoval", "aoaFovCfg", "CQRxSatMonitor"} <= ignored
    assert parsed.config.profile.freq_slope_mhz_per_us == 166.0
    assert parsed.config.chirp.tx_order == (1, 3) and parsed.config.chirp.num_loops == 32


@pytest.mark.parametrize("line,match", [
    ("profileCfg 0 60 7 3 62 0 0 61.875 1 256", r"<cfg>:1: profileCfg takes 14 arguments"),
    ("profileCfg 0 60 7 3 62 0 0 abc 1 256 4400 0 0 30", r"non-numeric"),
    ("fooCfg 1 2", r"unknown command 'fooCfg'"),
    ("profileCfg 0 60 7 3 62 0 0 300 1 256 4400 0 0 30", r"freq_slope_mhz_per_us.*250"),
])
def test_cfg_errors(line, match):
    with pytest.raises(ConfigError, match=match):
        parse_cfg(line)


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
