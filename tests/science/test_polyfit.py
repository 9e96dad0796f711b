"""Local polynomial fits of altimeter heights (edlpipe.science.polyfit; Christian, Verges & Braun Sec. VI.B).

Closure tests: exact recovery of polynomial truth (noise-free), the fit covariance against the scatter of
simulated noisy fits, and the crossing time against a linear profile.
"""

import numpy as np
import pytest

from edlpipe.science.polyfit import crossing_time, fit_at_height, fit_local_polynomial, to_raw_coefficients

EQ41 = np.array([0.11994, -134.42, 29553.0])  # Christian Eq. 41, highest power first
T8 = np.arange(277.0, 298.0 + 1e-9, 0.125)  # 8 Hz, Sec. VI.B


@pytest.mark.parametrize("order", [2, 3, 4])
def test_quadratic_truth_recovered_by_every_order(order):
    h = np.polyval(EQ41, T8)
    (fit,) = fit_at_height(T8, h, 1000.0, orders=(order,))
    assert fit.decel_m_s2 == pytest.approx(2 * EQ41[0], abs=1e-9)
    assert fit.h_m == pytest.approx(1000.0, abs=1e-7)
    assert fit.v_m_s == pytest.approx(-np.polyval(np.polyder(EQ41), fit.t_eval_s), abs=1e-8)
    raw = to_raw_coefficients(fit)
    np.testing.assert_allclose(raw[-3:], EQ41, rtol=1e-6, atol=1e-6 * 29553)
    np.testing.assert_allclose(raw[:-3], 0.0, atol=1e-8)
    assert fit.residual_rms_m < 1e-8


def test_cubic_truth_needs_order_three():
    c = np.array([0.002, -1.5, 300.0, -10000.0])  # arbitrary cubic, highest power first
    t = np.linspace(-10.0, 10.0, 161)
    h = np.polyval(c, t)
    f2, f3, f4 = (fit_local_polynomial(t, h, 1.0, k, 5.0) for k in (2, 3, 4))
    exact = np.polyval(np.polyder(c, 2), 1.0)
    assert f3.decel_m_s2 == pytest.approx(exact, abs=1e-9)
    assert f4.decel_m_s2 == pytest.approx(exact, abs=1e-9)
    assert f2.decel_m_s2 == pytest.approx(exact, abs=1e-9)  # 2nd derivative of a cubic is exact at the centre
    assert f2.v_m_s != pytest.approx(f3.v_m_s, abs=1e-3)  # but the quadratic misses the slope (cubic bias)


@pytest.mark.parametrize("order", [2, 3, 4])
def test_covariance_matches_simulated_scatter(order):
    rng = np.random.default_rng(12345)
    h_true = np.polyval(EQ41, T8)
    t0 = 284.78
    est = np.array([
        [f.h_m, f.v_m_s, f.decel_m_s2]
        for f in (fit_local_polynomial(T8, h_true + 0.3 * rng.standard_normal(T8.size), t0, order) for _ in range(400))
    ])
    one = fit_local_polynomial(T8, h_true + 0.3 * rng.standard_normal(T8.size), t0, order)
    sigma = np.array([one.h_sigma_m, one.v_sigma_m_s, one.decel_sigma_m_s2])
    np.testing.assert_allclose(est.std(axis=0, ddof=1), sigma, rtol=0.15)
    truth = [np.polyval(EQ41, t0), -np.polyval(np.polyder(EQ41), t0), 2 * EQ41[0]]
    assert np.all(np.abs(est.mean(axis=0) - truth) < 4 * sigma / np.sqrt(400))
    assert one.residual_rms_m == pytest.approx(0.3, rel=0.2)


def test_crossing_time_linear_profile():
    t = np.arange(0.0, 10.0, 0.5)
    h = 1200.0 - 60.0 * t
    assert crossing_time(t, h, 1000.0) == pytest.approx(200.0 / 60.0, abs=1e-12)


def test_errors_are_explicit():
    t = np.arange(0.0, 3.0, 1.0)
    with pytest.raises(ValueError, match="never pass"):
        crossing_time(t, 2000.0 - t, 1000.0)
    with pytest.raises(ValueError, match="need > 3"):
        fit_local_polynomial(t, 2000.0 - t, 1.0, 2)
    with pytest.raises(ValueError, match="order must be >= 2"):
        fit_local_polynomial(T8, T8, 280.0, 1)
