"""Aperture forming: bistatic correction, gridding with sub-pitch offsets, firmware-applied gains."""
import numpy as np
import pytest

from fusegrasp.config import C, default_config, derive, to_cfg_lines
from fusegrasp.config.ticfg import RangePhaseComp
from fusegrasp.radar.aperture import grid_aperture, to_monostatic
from fusegrasp.radar.imaging import firmware_applies_gains
from fusegrasp.session import SessionWriter, open_session


def _cfg():
    return default_config().replace(scan={"nx": 41, "passes": 3})


def test_bistatic_correction_is_exact_at_the_reference_point():
    freqs = derive(default_config()).gate_freqs_hz
    k = 2 * np.pi * freqs / C
    tx = np.array([[[0.0, 0.0, 0.4]]])
    rx = np.array([[[0.001, 0.0097, 0.4]]])
    p0 = np.array([(tx[0, 0, 0] + rx[0, 0, 0]) / 2, (tx[0, 0, 1] + rx[0, 0, 1]) / 2, 0.0])
    s = np.exp(1j * k * (np.linalg.norm(p0 - tx[0, 0]) + np.linalg.norm(p0 - rx[0, 0])))[None, None, :]
    mono, c = to_monostatic(s, tx, rx, freqs)
    assert np.allclose(mono[0, 0], np.exp(2j * k * np.linalg.norm(p0 - c[0, 0])), atol=1e-9)


@pytest.mark.parametrize("offset_frac", [0.0, 0.3, -0.45])
def test_gridding_compensates_a_common_along_track_offset(offset_frac):
    cfg = _cfg()
    d = derive(cfg)
    freqs = d.gate_freqs_hz
    k = 2 * np.pi * freqs / C
    target = np.array([0.08, -0.003, 0.0])           # off to the side: the phase changes fast along x
    xs = d.aperture_x_m + offset_frac * d.dx_m            # every frame lands off the grid by the same fraction
    X, Y = np.meshgrid(xs, d.aperture_y_m)
    centres = np.stack([X, Y, np.full_like(X, 0.4)], axis=-1).reshape(-1, 1, 3)
    R = np.linalg.norm(centres - target, axis=-1)
    s = np.exp(2j * k * R[..., None])                      # (n, 1, nf)
    ap = grid_aperture(s, centres, freqs, cfg)
    assert ap.fill_ratio == 1.0 and ap.z0_m == pytest.approx(0.4)
    # the gridded data equal the data sampled exactly on the grid (band-limited shift), away from the edges
    Xg, Yg = np.meshgrid(d.aperture_x_m, d.aperture_y_m)
    Rg = np.sqrt((Xg - target[0]) ** 2 + (Yg - target[1]) ** 2 + 0.4 ** 2)
    ref = np.exp(2j * k * Rg[..., None])
    inner = slice(8, -8)
    err = np.abs(ap.data[:, inner] - ref[:, inner]).max()
    assert err < 0.05
    if offset_frac:
        naive = np.abs(s.reshape(ref.shape)[:, inner] - ref[:, inner]).max()   # nearest-node assignment only
        assert err < 0.2 * naive
    else:
        assert err < 1e-4


def test_firmware_gain_detection(tmp_path):
    cfg = _cfg()
    for name, comp, expect in (("identity", None, False),
                               ("gains", RangePhaseComp.from_channel_gains(0.0, np.exp(1j * np.arange(8) / 3)), True)):
        with SessionWriter(tmp_path / f"{name}.mcap", cfg) as w:
            w.write_ti_cfg(to_cfg_lines(cfg, comp))
        assert firmware_applies_gains(open_session(tmp_path / f"{name}.mcap")) is expect
    with SessionWriter(tmp_path / "none.mcap", cfg):
        pass
    assert firmware_applies_gains(open_session(tmp_path / "none.mcap")) is False
