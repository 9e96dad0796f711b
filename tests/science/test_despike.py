"""edlpipe.science.despike on clean synthetic records with injected artefacts (Withers et al. 2003 sec. 3.1)."""

import numpy as np
import pytest

from edlpipe.science import despike as D

FS_HZ = 32.0
NOISE_M_S2 = 0.0147  # 1500 micro-g rms, the ASI/MET accelerometer noise (Christian et al. Table 5)


def _clean(seed=0, t_end=180.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, 1 / FS_HZ)
    truth = 100.0 * np.exp(-(((t - 90.0) / 20.0) ** 2)) + 3.0
    return t, truth, truth + rng.normal(0, NOISE_M_S2, t.size)


def _bounces(t0, n=4, period_s=2.0, width_s=0.5, peak=98.0665):
    t = t0 + np.arange(0.0, n * period_s, 1 / FS_HZ)
    phase = (t - t0) % period_s
    a = 3.7 + np.where(phase < width_s, peak * np.sin(np.pi * phase / width_s) ** 2, 0.0)
    return t, a


def test_runs():
    s, n = D.runs(np.array([0, 1, 1, 0, 1, 0, 1, 1, 1], bool))
    assert s.tolist() == [1, 4, 6] and n.tolist() == [2, 1, 3]


def test_zero_dropout_found_and_consistent_zeros_kept():
    t, truth, y = _clean()
    y[3000] = 0.0
    assert np.flatnonzero(D.zero_dropout_mask(y)).tolist() == [3000]
    quiet = np.zeros(50)
    quiet[::3] = 1e-4  # zeros consistent with near-zero neighbours (Withers: the y-axis zeros were kept)
    assert not D.zero_dropout_mask(quiet).any()


def test_zero_fill_within_noise():
    t, truth, y = _clean()
    orig = y.copy()
    y[3000] = 0.0
    filled = D.fill_linear(t, y, D.zero_dropout_mask(y))
    # mean of two noisy neighbours vs a noisy sample: sd = NOISE * sqrt(1.5); 5 sd bound
    assert abs(filled[3000] - orig[3000]) < 5 * NOISE_M_S2 * np.sqrt(1.5)
    assert np.array_equal(np.delete(filled, 3000), np.delete(orig, 3000))


def test_switch_window_mask_interval():
    t = np.arange(0, 10, 1 / FS_HZ)
    m = D.switch_window_mask(t, [2.0, 7.0], 0.5)
    assert m.sum() == 32 and t[m].min() == 2.0 and t[m].max() < 7.5 and np.all((t[m] < 2.5) | (t[m] >= 7.0))
    assert not D.switch_window_mask(t, [], 0.5).any()


def test_switch_window_fill_within_noise_and_curvature():
    t, truth, y = _clean()
    ts = 60.0
    m = D.switch_window_mask(t, [ts], 1.0)
    y[m] += 5.0 * np.exp(-(t[m] - ts) / 0.1)  # range-switch transient
    filled = D.fill_linear(t, y, m)
    # linear fill over 1 s of the pulse: curvature error <= max|a''| * 1^2 / 8 ~ 0.06 m/s^2, plus endpoint noise
    assert np.max(np.abs(filled[m] - truth[m])) < 0.07 + 5 * NOISE_M_S2


def test_hampel_finds_injected_spikes_only():
    t, truth, y = _clean(seed=1)
    idx = np.array([500, 2100, 2900, 3500, 5000])
    y[idx] += np.array([20.0, -15.0, 8.0, 30.0, -2.0])
    found = D.hampel_mask(y)
    assert np.flatnonzero(found).tolist() == idx.tolist()
    filled = D.fill_linear(t, y, found)
    assert np.max(np.abs(filled[idx] - truth[idx])) < 5 * NOISE_M_S2


def test_hampel_no_false_positive_on_clean_record():
    for seed in range(3):
        assert not D.hampel_mask(_clean(seed)[2]).any()


def test_hampel_keeps_multi_sample_event():
    t, truth, y = _clean()
    y[4000:4005] -= np.array([3.0, 7.0, 6.0, 2.0, 1.0])  # a real 5-sample shock (mortar-like)
    assert not D.hampel_mask(y)[3990:4015].any()
    y[4100] += 10.0
    assert D.hampel_mask(y)[4100]


def test_hampel_is_median_filter_based_not_loop():
    # Two implementations must agree: rolling median by sliding_window_view
    rng = np.random.default_rng(3)
    y = rng.normal(0, 1, 400)
    y[[50, 200]] += 30
    hw = 5
    pad = np.pad(y, hw, mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * hw + 1)
    med = np.median(win, axis=1)
    dev = np.abs(y - med)
    mad = np.median(np.lib.stride_tricks.sliding_window_view(np.pad(dev, hw, mode="edge"), 2 * hw + 1), axis=1)
    ref = dev > np.maximum(3 * D.MAD_TO_SIGMA * mad, 0.0)
    s, n = D.runs(ref)
    ref_iso = ref.copy()
    for a, b in zip(s, n):
        if b > 2:
            ref_iso[a:a + b] = False
    assert np.array_equal(D.hampel_mask(y, hw, 3.0, 0.0, 2), ref_iso)


def test_impact_detected_at_first_bounce_and_peak_pulse_ignored():
    t, truth, y = _clean()
    assert D.detect_impact(t, y) is None  # 100 m/s^2 pulse lasting tens of seconds is not a spike
    tb, ab = _bounces(t[-1] + 1 / FS_HZ + 3.0)
    t_gap = np.arange(t[-1] + 1 / FS_HZ, tb[0] - 1e-9, 1 / FS_HZ)
    tt = np.concatenate([t, t_gap, tb])
    aa = np.concatenate([y, np.full(t_gap.size, 3.7), ab])
    t_imp = D.detect_impact(tt, aa)
    assert t_imp is not None and abs(t_imp - tb[0]) <= 1.5 / FS_HZ


def test_impact_single_spike_is_not_impact():
    t, truth, y = _clean()
    tb, ab = _bounces(t[-1] + 1.0, n=1)
    assert D.detect_impact(np.concatenate([t, tb]), np.concatenate([y, ab])) is None


def test_fill_linear_requires_good_samples():
    with pytest.raises(ValueError):
        D.fill_linear(np.arange(3.0), np.full(3, np.nan), np.zeros(3, bool))


@pytest.mark.parametrize("n, size", [(1, 3), (2, 17), (5, 9), (16, 17), (17, 17), (18, 17), (500, 1), (500, 9),
                                     (6000, 17), (6000, 101)])
def test_rolling_median_equals_scipy_median_filter(n, size):
    # the independent reference: scipy.ndimage.median_filter with the ends padded by the edge values
    from scipy.ndimage import median_filter

    rng = np.random.default_rng(n + size)
    y = rng.normal(size=n)
    q = np.round(rng.normal(size=n) * 4) / 4  # quantised record: many ties
    for x in (y, q, np.abs(q)):
        assert np.array_equal(D.rolling_median(x, size), median_filter(x, size=size, mode="nearest"))
    assert np.array_equal(D.rolling_median(y, size, block=7), median_filter(y, size=size, mode="nearest"))


def test_rolling_median_refuses_even_size():
    with pytest.raises(ValueError, match="odd"):
        D.rolling_median(np.zeros(10), 4)
