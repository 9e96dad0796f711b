"""edlpipe.science.signal: Butterworth design and zero-phase filter, uniformity checks, resampling.

Karlgaard & Tynis (2019): second-order 5 Hz Butterworth applied forward and backward. edlpipe designs and runs
the filter itself (``import scipy.signal`` costs 0.6-1.3 s at run time); scipy.signal is the independent
reference here: ``butter(output="sos")``, ``sosfilt_zi`` and ``sosfiltfilt`` with their defaults.
"""

from fractions import Fraction

import numpy as np
import pytest
from scipy import signal as sps

from edlpipe.science import signal as S
from edlpipe.stages.lowpass import _min_samples

FS_HZ = 32.0

# (order, cut-off / sample rate, sample rate Hz): orders 1-10 (the stage's range), cut-offs from 1e-3 of the rate
# to just below Nyquist, around fs/4 (where a bilinear real pole crosses 0) and above 0.4 fs (where scipy's
# "nearest" pairing puts the origin zero with a complex pair instead of the real pole).
DESIGN_CASES = [(n, frac, fs) for n in range(1, 11) for frac in (1e-3, 0.01, 5 / 32, 0.2, 0.25, 0.3, 0.41, 0.499)
                for fs in (1.0, 32.0, 200.0)]
FILTER_CASES = [(n, frac) for n in (1, 2, 3, 4, 5, 6, 7, 8) for frac in (0.005, 0.03, 5 / 32, 0.25, 0.45)]


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("order, frac, fs", DESIGN_CASES)
def test_butter_sos_equals_scipy_butter(order, frac, fs):
    ours = S.butter_sos(order, frac * fs, fs)
    ref = sps.butter(order, frac * fs, btype="low", output="sos", fs=fs)
    assert ours.shape == ref.shape
    assert _relative(ours, ref) <= 1e-12  # same sections, same order, gain in the first section


def _exact_zi(sos):
    """Steady-state section states in exact rational arithmetic on the float coefficients (no round-off)."""
    out, scale = [], Fraction(1)
    for row in sos:
        b0, b1, b2, a0, a1, a2 = (Fraction(float(v)) for v in row)
        g = (b0 + b1 + b2) / (a0 + a1 + a2)
        z1 = b2 - a2 * g
        out.append((float(scale * (b1 - a1 * g + z1)), float(scale * z1)))
        scale *= g
    return np.array(out)


@pytest.mark.parametrize("order, frac", [(2, 5 / 32), (2, 1e-3), (4, 0.005), (8, 1e-3), (10, 1e-3), (7, 0.45)])
def test_sosfilt_zi_is_the_steady_state(order, frac):
    sos = S.butter_sos(order, frac * FS_HZ, FS_HZ)
    zi = S.sosfilt_zi(sos)
    exact = _exact_zi(sos)
    assert _relative(zi, exact) <= 1e-14  # round-off of a few operations only
    # scipy solves (I - A) z = B by LU: its own round-off is up to ~1e-12 of the states at cut-offs near 1e-3 fs
    assert _relative(sps.sosfilt_zi(sos), exact) <= 5e-12
    # a constant record started in steady state stays constant through every section, forward and backward (to
    # the recursion's round-off: ~1e-11 at f_c = 1e-3 f_s, where 1 + a1 + a2 ~ 1e-5; scipy's is the same size)
    steady = S.sosfiltfilt(sos, np.full(200, 3.5))
    assert np.allclose(steady, 3.5, rtol=2e-11, atol=0)
    assert np.allclose(sps.sosfiltfilt(sos, np.full(200, 3.5)), 3.5, rtol=2e-11, atol=0)


@pytest.mark.parametrize("order, frac", FILTER_CASES)
def test_sosfiltfilt_equals_scipy(order, frac, kernel_path):
    rng = np.random.default_rng(order * 1000 + int(frac * 1000))
    sos = S.butter_sos(order, frac * FS_HZ, FS_HZ)
    x2 = rng.normal(size=(700, 3)).cumsum(axis=0) + 40.0 * np.sin(np.arange(700) / 50.0)[:, None]
    out2 = S.sosfiltfilt(sos, x2)
    assert out2.shape == x2.shape
    assert _relative(out2, sps.sosfiltfilt(sos, x2, axis=0)) <= 1e-12
    x1 = x2[:, 1].copy()
    out1 = S.sosfiltfilt(sos, x1)
    assert out1.shape == x1.shape
    assert _relative(out1, sps.sosfiltfilt(sos, x1)) <= 1e-12
    assert np.array_equal(out1, out2[:, 1])  # columns are filtered independently


@pytest.mark.parametrize("order, frac", [(8, 1e-3), (10, 1e-3), (3, 1e-3)])
def test_sosfiltfilt_equals_scipy_at_very_low_cutoff(order, frac, kernel_path):
    # At f_c = 1e-3 f_s the section states are ill-conditioned; the difference from scipy is scipy's round-off in
    # sosfilt_zi (see test_sosfilt_zi_is_the_steady_state), hence the looser bound.
    rng = np.random.default_rng(7)
    sos = S.butter_sos(order, frac * FS_HZ, FS_HZ)
    x = rng.normal(size=(3000, 2)).cumsum(axis=0)
    assert _relative(S.sosfiltfilt(sos, x), sps.sosfiltfilt(sos, x, axis=0)) <= 1e-11


@pytest.mark.parametrize("order, frac", [(1, 0.2), (2, 5 / 32), (3, 0.1), (4, 0.3), (5, 0.05), (8, 0.45), (10, 0.2)])
def test_short_records_at_the_padding_limit(order, frac, kernel_path):
    sos = S.butter_sos(order, frac * FS_HZ, FS_HZ)
    padlen = S.sosfiltfilt_padlen(sos)
    need = _min_samples(order, frac * FS_HZ, FS_HZ)
    assert need == padlen + 1
    rng = np.random.default_rng(order)
    for n in (need, need + 1, need + 5):
        x = rng.normal(size=(n, 2))
        assert _relative(S.sosfiltfilt(sos, x), sps.sosfiltfilt(sos, x, axis=0)) <= 1e-12
    short = rng.normal(size=need - 1)
    with pytest.raises(ValueError, match="pad length"):
        S.sosfiltfilt(sos, short)
    with pytest.raises(ValueError, match="padlen"):
        sps.sosfiltfilt(sos, short)  # the reference refuses the same record


@pytest.mark.parametrize("order", range(1, 11))
def test_min_samples_rule_is_scipys_padlen(order):
    for frac in (0.01, 5 / 32, 0.45):
        sos = sps.butter(order, frac * FS_HZ, output="sos", fs=FS_HZ)
        # scipy's documented default: 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
        padlen = 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
        assert _min_samples(order, frac * FS_HZ, FS_HZ) == padlen + 1


def test_compiled_and_reference_paths_agree(monkeypatch):
    rng = np.random.default_rng(3)
    sos = S.butter_sos(4, 2.0, FS_HZ)
    x = rng.normal(size=(500, 3))
    monkeypatch.setenv("EDLPIPE_JIT", "1")
    compiled_out = S.sosfiltfilt(sos, x)
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    reference_out = S.sosfiltfilt(sos, x)
    assert np.array_equal(compiled_out, reference_out)  # the same operations in the same order


def test_bad_sections_and_order_refused():
    with pytest.raises(ValueError, match="a0 = 1"):
        S.sosfiltfilt(np.ones((1, 6)) * 2.0, np.zeros(50))
    with pytest.raises(ValueError, match="order"):
        S.butter_sos(0, 5.0, FS_HZ)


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


def test_filtering_does_not_import_scipy_signal():
    # the reason the design and the filter live here: scipy.signal's import costs 0.6-1.3 s of every cold run
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from edlpipe.science.signal import lowpass_filtfilt\n"
            "lowpass_filtfilt(np.random.default_rng(0).normal(size=(300, 3)), 32.0, 3, 5.0)\n"
            "assert 'scipy.signal' not in sys.modules, 'scipy.signal imported'\n")
    subprocess.run([sys.executable, "-c", code], check=True)
