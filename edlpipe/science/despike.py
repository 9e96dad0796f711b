"""Accelerometer artefact detection and repair (Withers et al. 2003, section 3.1).

Artefacts of entry accelerometer records and how each is found here:

- exact-zero dropouts: a sample exactly 0.0 whose neighbours are not near zero (Withers et al. found one x and one
  z sample of Pathfinder's record at 0.0 and replaced them by interpolation; the y-axis zeros consistent with
  their neighbours were kept), :func:`zero_dropout_mask`;
- corrupted data after a gain (range) change: a window of fixed length after each switch time (1 s in Withers
  et al., from the PDS calibration notes; the PDS-derived file blanks 0.5 s), :func:`switch_window_mask`;
- isolated spikes: a Hampel filter, i.e. a deviation from the rolling median larger than ``n_sigma`` robust
  standard deviations (1.4826 x rolling median absolute deviation) and larger than an absolute floor (quantised
  records have MAD = 0 on flat stretches); runs longer than ``max_run`` samples are real events and kept,
  :func:`hampel_mask`;
- impact: "the first of a series of 10 g spikes in the accelerometer data, each about half a second in duration"
  (Withers et al. 2003, section 3.1); everything from then on is removed, :func:`detect_impact`.

Removed samples are filled by linear interpolation between the nearest good samples (:func:`fill_linear`),
as Withers et al. did. Everything is vectorised: the rolling median (:func:`rolling_median`) is numpy's
``sliding_window_view`` over edge-padded data, each window's middle order statistic, the same values as
``scipy.ndimage.median_filter(y, size, mode="nearest")`` (tested equal); scipy.ndimage is not imported because its
import costs ~0.1-0.15 s of every cold run, more than the filtering.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MAD_TO_SIGMA",
    "runs",
    "rolling_median",
    "zero_dropout_mask",
    "switch_window_mask",
    "hampel_mask",
    "detect_impact",
    "fill_linear",
]

MAD_TO_SIGMA = 1.482602218505602
"""Median absolute deviation -> standard deviation for Gaussian noise, 1 / Phi^-1(3/4)."""


def runs(mask) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the runs of True in a boolean array."""
    m = np.asarray(mask, dtype=bool)
    edges = np.diff(np.concatenate(([0], m.view(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return starts, ends - starts


def rolling_median(y, size: int, block: int = 1 << 20) -> np.ndarray:
    """Centred rolling median over ``size`` (odd) samples, the ends padded with the first/last value.

    ``out[i] = median(y[i - size // 2], ..., y[i + size // 2])`` with ``y[j] = y[0]`` for j < 0 and ``y[-1]``
    beyond the end: ``scipy.ndimage.median_filter(y, size=size, mode="nearest")``. ``y`` must be finite (a NaN
    makes its windows NaN). Windows are taken in blocks of about ``block`` values to bound the memory.
    """
    y = np.asarray(y, dtype=float)
    if size < 1 or size % 2 == 0:
        raise ValueError(f"rolling_median: size must be odd and >= 1; got {size}")
    if y.size == 0 or size == 1:
        return y.copy()
    half = size // 2
    padded = np.pad(y, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, size)
    out = np.empty(y.size)
    step = max(1, block // size)
    for i in range(0, y.size, step):  # loop over blocks of ~1e6 values, not samples
        out[i:i + step] = np.sort(windows[i:i + step], axis=1)[:, half]  # the middle order statistic
    return out


def zero_dropout_mask(y, half_window: int = 4, min_level: float = 0.01) -> np.ndarray:
    """Exact-zero samples inconsistent with their neighbours.

    Parameters
    ----------
    y : array_like, shape (N,)
        One axis, m/s^2 (NaN allowed; never a dropout).
    half_window : int
        Neighbours on each side whose median is compared with zero.
    min_level : float
        A zero is a dropout when the median magnitude of its non-zero neighbours exceeds this, m/s^2.
    """
    y = np.asarray(y, dtype=float)
    zero = y == 0.0
    if not zero.any():
        return zero
    # Neighbour level without the zeros themselves: fill zeros/NaNs by interpolation first.
    good = np.isfinite(y) & ~zero
    if not good.any():
        return np.zeros_like(zero)
    idx = np.arange(y.size)
    y_f = np.interp(idx, idx[good], y[good])
    level = rolling_median(np.abs(y_f), 2 * half_window + 1)
    return zero & (level > min_level)


def switch_window_mask(t_s, switch_times_s, window_s: float) -> np.ndarray:
    """Samples with switch_time <= t < switch_time + window_s for any switch time.

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Sample times, s (same clock as ``switch_times_s``).
    switch_times_s : array_like
        Gain/range switch times, s.
    window_s : float
        Length of the corrupted interval after each switch, s.
    """
    t = np.asarray(t_s, dtype=float)
    ts = np.asarray(switch_times_s, dtype=float).reshape(-1)
    if ts.size == 0 or window_s <= 0:
        return np.zeros(t.size, dtype=bool)
    ts = np.sort(ts)
    k = np.searchsorted(ts, t, side="right") - 1  # last switch at or before each sample
    ok = k >= 0
    out = np.zeros(t.size, dtype=bool)
    out[ok] = t[ok] < ts[k[ok]] + window_s
    return out


def hampel_mask(y, half_window: int = 8, n_sigma: float = 6.0, floor: float = 0.5, max_run: int = 2):
    """Isolated spikes by the Hampel identifier.

    A sample is an outlier when ``|y - med| > max(n_sigma * 1.4826 * MAD, floor)`` with ``med`` and ``MAD`` the
    rolling median and rolling median absolute deviation over ``2 * half_window + 1`` samples; only runs of at
    most ``max_run`` consecutive outliers are reported (longer runs are real events, e.g. a mortar shock).

    Parameters
    ----------
    y : array_like, shape (N,)
        Finite samples (fill NaNs first), m/s^2.
    half_window : int
        Half-width of the rolling window, samples.
    n_sigma : float
        Threshold in robust standard deviations.
    floor : float
        Minimum deviation to call a spike, m/s^2.
    max_run : int
        Longest run of consecutive outliers still called isolated spikes.
    """
    y = np.asarray(y, dtype=float)
    size = 2 * half_window + 1
    med = rolling_median(y, size)
    dev = np.abs(y - med)
    mad = rolling_median(dev, size)
    out = dev > np.maximum(n_sigma * MAD_TO_SIGMA * mad, floor)
    starts, lengths = runs(out)
    long_runs = lengths > max_run
    keep = np.zeros(y.size + 1, dtype=np.int64)
    np.add.at(keep, starts[long_runs], 1)
    np.add.at(keep, starts[long_runs] + lengths[long_runs], -1)
    return out & (np.cumsum(keep)[:-1] == 0)


def detect_impact(t_s, a_mag, threshold: float = 49.0, min_duration_s: float = 0.1, max_duration_s: float = 1.0,
                  min_spikes: int = 2, window_s: float = 10.0) -> float | None:
    """Time of impact: onset of the first of a series of short high-acceleration spikes, or None.

    A spike is a run of samples with ``a_mag > threshold`` lasting between ``min_duration_s`` and
    ``max_duration_s`` (from its first to its last sample plus one interval). The impact is the first spike
    followed by at least ``min_spikes - 1`` further spikes starting within ``window_s`` of it (bounces). The peak
    deceleration pulse of entry lasts tens of seconds and is never a spike. The returned onset is the last sample
    before the threshold crossing at which ``a_mag`` was below a quarter of the threshold (the rise begins).

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Sample times, s.
    a_mag : array_like, shape (N,)
        Acceleration magnitude, m/s^2 (NaN counts as below threshold).
    threshold : float
        m/s^2 (default half of 10 g, so that ~10 g bounce spikes clear it).
    """
    t = np.asarray(t_s, dtype=float)
    a = np.nan_to_num(np.asarray(a_mag, dtype=float), nan=0.0)
    starts, lengths = runs(a > threshold)
    if starts.size == 0:
        return None
    dt = np.median(np.diff(t)) if t.size > 1 else 0.0
    duration = t[starts + lengths - 1] - t[starts] + dt
    spike = (duration >= min_duration_s) & (duration <= max_duration_s)
    t_spk = t[starts[spike]]
    if t_spk.size < min_spikes:
        return None
    # number of spikes starting within window_s after each spike (itself included)
    n_follow = np.searchsorted(t_spk, t_spk + window_s, side="right") - np.arange(t_spk.size)
    first = np.flatnonzero(n_follow >= min_spikes)
    if first.size == 0:
        return None
    i0 = starts[spike][first[0]]
    low = np.flatnonzero(a[:i0] < 0.25 * threshold)
    return float(t[low[-1]] if low.size else t[i0])


def fill_linear(t_s, y, bad) -> np.ndarray:
    """Replace ``bad`` (and NaN) samples by linear interpolation in time between the nearest good samples
    (held constant beyond the first/last good sample)."""
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(y, dtype=float)
    bad = np.asarray(bad, dtype=bool) | ~np.isfinite(y)
    if not bad.any():
        return y.copy()
    good = ~bad
    if not good.any():
        raise ValueError("fill_linear: no good samples to interpolate from")
    out = y.copy()
    out[bad] = np.interp(t[bad], t[good], y[good])
    return out
