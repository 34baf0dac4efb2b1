"""The radar full scale from a reflector of known RCS: the place correction and the refusals."""
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.radar.full_scale import REFERENCE_DB, aperture_gain, full_scale_from_peak

CFG = default_config()


def test_the_definitions_reflector_at_the_definitions_place_reads_minus_6_db():
    m = full_scale_from_peak(CFG, 1000.0, (0.0, 0.0, 0.0), 1e-2)
    assert m.correction_db == pytest.approx(0.0, abs=1e-12)
    assert 20 * np.log10(1000.0 / m.full_scale) == pytest.approx(REFERENCE_DB)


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


@pytest.mark.parametrize("kw, match", [
    (dict(peak=1.0, target_m=(0, 0, 0), rcs_m2=0.0), "RCS must be > 0"),
    (dict(peak=0.0, target_m=(0, 0, 0), rcs_m2=1e-2), "peak must be > 0"),
    (dict(peak=1.0, target_m=(0, 0), rcs_m2=1e-2), "3 finite values"),
    (dict(peak=1.0, target_m=(0.3, 0, 0), rcs_m2=1e-2), "outside the aperture's footprint"),
    (dict(peak=1.0, target_m=(0, 0, 0.2), rcs_m2=1e-2), "200 mm above the table"),
])
def test_bad_measurements_are_refused_with_the_reason(kw, match):
    with pytest.raises(ValueError, match=match):
        full_scale_from_peak(CFG, **kw)
