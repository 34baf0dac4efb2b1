"""Device clock → host time: offset, drift, one-sided jitter, airtime."""
import numpy as np
import pytest

from fusegrasp.sync import fit_clock


def test_fit_recovers_offset_and_drift_under_jitter():
    rng = np.random.default_rng(3)
    n = 2000
    dev = 1234.5 + np.arange(n) * 0.01                  # device seconds (ticks / rate)
    true_host = 17.0 + (1 + 40e-6) * (dev - dev[0])     # 40 ppm fast
    airtime = np.full(n, 608 * 10 / 921600)
    jitter = rng.exponential(0.5e-3, n)                  # USB/OS delivery delay, one-sided
    rx = true_host + airtime + 1e-4 + jitter             # 0.1 ms constant transport latency
    m = fit_clock(dev, rx, airtime)
    err = m.to_host(dev) - (true_host + 1e-4)
    assert abs(m.drift - 40e-6) < 2e-6
    assert np.sqrt(np.mean(err ** 2)) < 0.1e-3           # model time within 0.1 ms of truth
    plain = rx - (true_host + 1e-4)
    assert np.sqrt(np.mean(plain ** 2)) > 5 * np.sqrt(np.mean(err ** 2))   # better than raw receive stamps
    assert m.residual_rms_s == pytest.approx(np.sqrt(np.mean((rx - airtime - m.to_host(dev)) ** 2)))


@pytest.mark.parametrize("dev,host,match", [
    ([0, 1], [0, 1], "at least 3"),
    ([0, 1, 1, 2], [0, 1, 2, 3], "do not increase"),
    ([0, 1, np.nan], [0, 1, 2], "NaN"),
    ([0, 1, 2], [0, 1], "matching"),
])
def test_bad_input(dev, host, match):
    with pytest.raises(ValueError, match=match):
        fit_clock(np.array(dev, float), np.array(host, float))
