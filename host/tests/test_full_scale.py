"""The radar full scale from a reflector of known RCS: the place correction, the peak between pixels,
the reflector's RCS from its size, and the refusals."""
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.radar.calibration import CalibrationParams
from fusegrasp.radar.full_scale import (REFERENCE_DB, aperture_gain, full_scale_for, full_scale_from_peak,
                                        raster_fingerprint, reflector_rcs, refined_peak)

CFG = default_config()


def test_the_definitions_reflector_at_the_definitions_place_peaks_at_half_the_full_scale():
    m = full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, 0.0), 1e-2)
    assert m.correction_db == pytest.approx(0.0, abs=1e-12)
    assert m.full_scale == pytest.approx(2000.0) and REFERENCE_DB == pytest.approx(-6.0206, abs=1e-4)


def test_rcs_and_place_scale_the_full_scale_as_the_radar_equation_says():
    base = full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, 0.0), 1e-2).full_scale
    # 4× the RCS gives 2× the amplitude: the same peak means a half-as-strong rig
    assert full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, 0.0), 4e-2).full_scale == pytest.approx(base / 2)
    # a reflector 5 cm up is nearer the aperture: the same peak means a weaker rig, by about (0.40 / 0.35)²
    up = full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, 0.05), 1e-2)
    assert up.correction_db == pytest.approx(-20 * np.log10((0.40 / 0.35) ** 2), abs=0.2)
    assert up.full_scale < base
    # off-centre the aperture sees the point from further away on average
    assert aperture_gain(CFG, (0.05, 0.0, 0.0)) < aperture_gain(CFG, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("offset", [0.0, 0.25, 0.5])
def test_the_peak_is_read_between_pixels(offset):
    # a sinc² -like mainlobe 3 pixels wide, sampled with the peak `offset` pixels off the grid in x and y
    u = np.arange(-8, 9) - offset
    lobe = np.abs(np.sinc(u / 3.0))
    img = 7.0 * lobe[:, None] * lobe[None, :]
    assert 20 * np.log10(refined_peak(img) / 7.0) == pytest.approx(0.0, abs=0.1)
    if offset == 0.5:
        assert 20 * np.log10(img.max() / 7.0) < -0.5       # the nearest pixel alone reads low


def test_reflector_rcs_from_its_inner_edge():
    # σ = 4π a⁴ / (3 λ²): a 1.5 cm inner edge at the 61.98 GHz band centre is ≈ 0.009 m²
    assert reflector_rcs(0.015, CFG) == pytest.approx(0.00906, rel=0.01)
    assert reflector_rcs(0.03, CFG) == pytest.approx(16 * reflector_rcs(0.015, CFG))
    with pytest.raises(ValueError, match="inner edge, in metres"):
        reflector_rcs(15.0, CFG)


def test_the_full_scale_is_only_used_with_the_scan_configuration_it_was_measured_with():
    m = full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, 0.05), 1e-2)
    cal = CalibrationParams(np.ones(8, complex), np.zeros(8), 0.0, np.zeros(3), 62e9, full_scale=m.full_scale,
                            diagnostics={"full_scale": m.to_dict()})
    assert full_scale_for(cal, CFG) == m.full_scale
    with pytest.raises(ValueError, match=r"another scan configuration \(nx: 161 then, 81 now\)"):
        full_scale_for(cal, CFG.replace(scan={"nx": 81}))
    with pytest.raises(ValueError, match="no radar full scale: rerun `fusegrasp calibrate`"):
        full_scale_for(CalibrationParams(np.ones(8, complex), np.zeros(8), 0.0, np.zeros(3), 62e9), CFG)
    assert raster_fingerprint(CFG)["rx_gain_db"] == CFG.profile.rx_gain_db


@pytest.mark.parametrize("kw, match", [
    (dict(peak=1.0, target_m=(0, 0, 0), rcs_m2=0.0), r"RCS 0.0 m² is outside 1e-05…10 m²"),
    (dict(peak=1.0, target_m=(0, 0, 0), rcs_m2=1400.0), r"outside 1e-05…10 m² \(a calibration reflector; give it in m²\)"),
    (dict(peak=0.0, target_m=(0, 0, 0), rcs_m2=1e-2), "peak must be > 0"),
    (dict(peak=1.0, target_m=(0, 0), rcs_m2=1e-2), "3 finite values"),
    (dict(peak=1.0, target_m=(0.3, 0, 0), rcs_m2=1e-2), "outside the aperture's footprint"),
    (dict(peak=1.0, target_m=(0, 0, 0.2), rcs_m2=1e-2), r"200.0 mm above the table; .* holds for -5…100 mm"),
])
def test_bad_measurements_are_refused_with_the_reason(kw, match):
    with pytest.raises(ValueError, match=match):
        full_scale_from_peak(CFG, **kw)


def test_a_reflector_on_the_table_triangulated_just_below_it_is_accepted():
    assert full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, -0.0005), 1e-2).full_scale > 0
