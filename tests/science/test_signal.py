"""edlpipe.science.signal: Butterworth magnitude, zero phase, uniformity checks, resampling.

Karlgaard & Tynis (2019): second-order 5 Hz Butterworth applied forward and backward.
"""

import numpy as np
import pytest
from scipy import signal as sps

from edlpipe.science import signal as S

FS_HZ = 32.0


def test_analytic_magnitude_matches_scipy_response():
    # Independent check of the closed form |H| = 1/sqrt(1 + (tan(pi f/fs)/tan(pi fc/fs))^(2n)) (bilinear design).
    for order in (1, 2, 4):
        sos = S.butter_sos(order, 5.0, FS_HZ)
        f, h = sps.sosfreqz(sos, worN=np.linspace(0.1, 15.9, 80), fs=FS_HZ)
        assert np.allclose(np.abs(h), S.butter_magnitude(f, order, 5.0, FS_HZ, zero_phase=False), atol=1e-10)


@pytest.mark.parametrize("f_hz", [0.5, 2.0, 4.0, 5.0, 7.0, 10.0])
def test_filtfilt_gain_is_squared_butterworth(f_hz):
    t = np.arange(0, 60, 1 / FS_HZ)
    y = np.sin(2 * np.pi * f_hz * t)
    out = S.lowpass_filtfilt(y, FS_HZ, 2, 5.0)
    mid = slice(t.size // 4, 3 * t.size // 4)  # away from the edges' transients
    # amplitude by least-squares fit of sin and cos over the middle
    A = np.column_stack([np.sin(2 * np.pi * f_hz * t[mid]), np.cos(2 * np.pi * f_hz * t[mid])])
    c, *_ = np.linalg.lstsq(A, out[mid], rcond=None)
    expected = S.butter_magnitude(f_hz, 2, 5.0, FS_HZ)
    assert np.hypot(*c) == pytest.approx(expected, abs=2e-3)
    assert abs(c[1]) < 2e-3  # no cosine component: zero phase


def test_cutoff_is_minus_6_db_for_forward_backward():
    assert S.butter_magnitude(5.0, 2, 5.0, FS_HZ) == pytest.approx(0.5)


def test_zero_phase_peak_not_shifted():
    t = np.arange(0, 200, 1 / FS_HZ)
    pulse = 100 * np.exp(-(((t - 100) / 20) ** 2))
    out = S.lowpass_filtfilt(pulse + 0.3 * np.sin(2 * np.pi * 12 * t), FS_HZ)
    assert t[np.argmax(out)] == pytest.approx(100.0, abs=1.01 / FS_HZ)  # residual 12 Hz ripple: one sample
    assert np.max(np.abs(out - pulse)[100:-100]) < 0.01
    clean = S.lowpass_filtfilt(pulse, FS_HZ)
    i0 = int(np.argmin(np.abs(t - 100)))
    assert np.allclose(clean[i0 - 500:i0], clean[i0 + 500:i0:-1], atol=1e-9)  # symmetric pulse stays symmetric


def test_nan_refused_and_bad_cutoff():
    with pytest.raises(ValueError, match="NaN"):
        S.lowpass_filtfilt(np.array([1.0, np.nan, 2.0] * 10), FS_HZ)
    with pytest.raises(ValueError, match="Nyquist"):
        S.butter_sos(2, 20.0, FS_HZ)


def test_uniformity_and_refusal():
    t = np.arange(0, 10, 1 / FS_HZ)
    assert S.is_uniform(t)
    assert S.check_uniform(t) == pytest.approx(1 / FS_HZ)
    gappy = np.delete(t, np.arange(100, 110))
    assert not S.is_uniform(gappy)
    with pytest.raises(S.NonUniformSamplingError, match="not uniformly spaced"):
        S.check_uniform(gappy)


def test_low_rate_mask_pathfinder_like():
    t = np.concatenate([np.arange(11.0), 10 + np.arange(1, 300) / FS_HZ])
    m = S.low_rate_mask(t)
    assert m[:11].all() and not m[11:].any()


def test_resample_exact_for_linear_signal_and_on_sample():
    t = np.concatenate([np.arange(0.0, 10.0), 10 + np.arange(0, 64) / FS_HZ])
    y = 3.0 * t - 2.0
    tn, yn, on = S.resample_uniform(t, y, FS_HZ, anchor_s=t[-1])
    assert S.is_uniform(tn) and np.allclose(yn, 3.0 * tn - 2.0)
    assert on.sum() == 64 + 11 - 1  # all 32 Hz samples and the integer-second 1 Hz samples (10.0 counted once)
    assert tn[0] >= t[0] and tn[-1] == t[-1]


def test_resample_skips_nan():
    t = np.arange(0, 5, 0.5)
    y = t.copy()
    y[3] = np.nan
    _, yn, _ = S.resample_uniform(t, y, 4.0)
    assert np.all(np.isfinite(yn)) and np.allclose(yn, np.arange(0, 4.75, 0.25))
