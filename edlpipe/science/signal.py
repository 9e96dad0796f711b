"""Sampling-grid checks, resampling onto a uniform grid, and zero-phase Butterworth low-pass filtering.

The low-pass filter follows Karlgaard & Tynis (2019, NASA TM-2019-220282, section on IMU data processing): a
second-order Butterworth filter with a 5 Hz cut-off run forward and backward (zero phase). Filtering is for the
quantities that need smooth accelerations (attitude ratios, atmosphere); the trajectory integration uses the
unfiltered data, as in Karlgaard & Tynis. The filter is applied as second-order sections
(:func:`scipy.signal.butter` with ``output="sos"``, :func:`scipy.signal.sosfiltfilt`), which is numerically
robust for low cut-off/sample-rate ratios.

A digital filter assumes uniform sampling. A record that is not uniform (Pathfinder's first 10 s are at 1 Hz, the
rest at 32 Hz; Withers et al. 2003 section 3.1) or has gaps must be resampled first (:func:`resample_uniform`),
or refused (:class:`NonUniformSamplingError`); it is never filtered as if it were uniform.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "NonUniformSamplingError",
    "low_rate_mask",
    "is_uniform",
    "check_uniform",
    "uniform_grid",
    "resample_uniform",
    "butter_sos",
    "butter_magnitude",
    "lowpass_filtfilt",
]


class NonUniformSamplingError(ValueError):
    """The samples are not on a uniform time grid (message gives the spacing found and where)."""


def low_rate_mask(t_s, factor: float = 1.5) -> np.ndarray:
    """Which samples belong to a low-rate segment of a record.

    A sample is low-rate when the interval that *precedes* it is longer than ``factor`` times the median interval
    of the record (the first sample: the interval that follows it). For Pathfinder's ASI/MET record this marks the
    eleven 1 Hz samples from -0.594 s to 9.406 s (file clock), the last of which closes the final 1 s interval.

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Strictly increasing sample times, s.
    factor : float
        Threshold on interval / median interval.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    t = np.asarray(t_s, dtype=float)
    if t.size < 3:
        return np.zeros(t.size, dtype=bool)
    dt = np.diff(t)
    med = np.median(dt)
    prev = np.concatenate(([dt[0]], dt))
    return prev > factor * med


def is_uniform(t_s, rtol: float = 1e-3) -> bool:
    """True when all sample intervals equal their median to relative tolerance ``rtol`` (and there are no gaps)."""
    t = np.asarray(t_s, dtype=float)
    if t.size < 3:
        return True
    dt = np.diff(t)
    med = np.median(dt)
    return bool(med > 0 and np.all(np.abs(dt - med) <= rtol * med))


def check_uniform(t_s, rtol: float = 1e-3) -> float:
    """Return the sample interval (s) of a uniform record, or raise :class:`NonUniformSamplingError`."""
    t = np.asarray(t_s, dtype=float)
    dt = np.diff(t)
    if t.size >= 3 and not is_uniform(t, rtol):
        med = np.median(dt)
        bad = np.flatnonzero(np.abs(dt - med) > rtol * med)
        i = bad[0]
        raise NonUniformSamplingError(
            f"samples are not uniformly spaced: median interval {med:.6g} s but {bad.size} interval(s) differ, "
            f"first at t = {t[i]:.6g} s (interval {dt[i]:.6g} s); enable resampling (resample_hz) or resample "
            "the record first"
        )
    return float(np.median(dt)) if t.size >= 2 else float("nan")


def uniform_grid(t_start_s: float, t_end_s: float, rate_hz: float, anchor_s: float | None = None) -> np.ndarray:
    """Uniform time grid with spacing ``1/rate_hz`` covering [t_start_s, t_end_s].

    With ``anchor_s`` the grid contains that instant (so a 32 Hz record resampled at 32 Hz keeps its own sample
    times); otherwise it starts at ``t_start_s``.
    """
    dt = 1.0 / rate_hz
    anchor = t_start_s if anchor_s is None else anchor_s
    k0 = np.ceil((t_start_s - anchor) / dt - 1e-9)
    k1 = np.floor((t_end_s - anchor) / dt + 1e-9)
    return anchor + dt * np.arange(k0, k1 + 1)


def resample_uniform(t_s, y, rate_hz: float, anchor_s: float | None = None):
    """Linearly interpolate samples onto a uniform grid.

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Increasing sample times, s.
    y : array_like, shape (N,) or (N, k)
        Values; NaN samples are skipped (interpolated across).
    rate_hz : float
        Output sample rate, Hz.
    anchor_s : float, optional
        A time that lies on the output grid (see :func:`uniform_grid`).

    Returns
    -------
    t_new : ndarray, shape (M,)
    y_new : ndarray, shape (M,) or (M, k)
    on_sample : ndarray of bool, shape (M,)
        True where an output time coincides (to 1e-6 of the interval) with an input sample time, so the value is
        that sample's, not an interpolation.
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(y, dtype=float)
    t_new = uniform_grid(t[0], t[-1], rate_hz, anchor_s)
    cols = y.reshape(t.size, -1)
    out = np.empty((t_new.size, cols.shape[1]))
    for j in range(cols.shape[1]):  # loop over axes (<= 3), not samples
        ok = np.isfinite(cols[:, j])
        out[:, j] = np.interp(t_new, t[ok], cols[ok, j])
    idx = np.clip(np.searchsorted(t, t_new), 1, t.size - 1)
    nearest = np.minimum(np.abs(t[idx] - t_new), np.abs(t[idx - 1] - t_new))
    on_sample = nearest <= 1e-6 / rate_hz
    return t_new, (out[:, 0] if y.ndim == 1 else out), on_sample


def butter_sos(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """Second-order sections of a digital low-pass Butterworth filter (:func:`scipy.signal.butter`)."""
    nyq = 0.5 * fs_hz
    if not 0 < cutoff_hz < nyq:
        raise ValueError(f"cutoff_hz must be in (0, Nyquist = {nyq:g} Hz) for a {fs_hz:g} Hz record; got {cutoff_hz:g}")
    from scipy import signal  # imported here: scipy.signal costs ~0.6 s, and every CLI call loads this module

    return signal.butter(order, cutoff_hz, btype="low", output="sos", fs=fs_hz)


def butter_magnitude(f_hz, order: int, cutoff_hz: float, fs_hz: float, zero_phase: bool = True) -> np.ndarray:
    """Analytic magnitude response of the digital (bilinear-transform) Butterworth low-pass filter.

    |H(f)| = 1 / sqrt(1 + (tan(pi f / fs) / tan(pi f_c / fs))^(2 n)); the forward-backward filter applies it
    twice, so its gain is |H|^2 (``zero_phase=True``).
    """
    f = np.asarray(f_hz, dtype=float)
    w = np.tan(np.pi * f / fs_hz) / np.tan(np.pi * cutoff_hz / fs_hz)
    h = 1.0 / np.sqrt(1.0 + w ** (2 * order))
    return h**2 if zero_phase else h


def lowpass_filtfilt(y, fs_hz: float, order: int = 2, cutoff_hz: float = 5.0) -> np.ndarray:
    """Zero-phase Butterworth low-pass of uniformly sampled data (forward-backward, second-order sections).

    Parameters
    ----------
    y : array_like, shape (N,) or (N, k)
        Samples on a uniform grid (filtered along axis 0); must be finite.
    fs_hz : float
        Sample rate, Hz.
    order : int
        Butterworth order of one pass (the forward-backward gain is the square of one pass's).
    cutoff_hz : float
        -3 dB frequency of one pass, Hz (-6 dB for the forward-backward filter).

    Returns
    -------
    ndarray, same shape as ``y``

    References
    ----------
    Karlgaard, C. D., Tynis, J. A. (2019), NASA TM-2019-220282: second-order, 5 Hz Butterworth, forward and
    backward.
    """
    y = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(y)):
        raise ValueError("lowpass_filtfilt: input contains NaN/inf; fill or drop those samples first")
    sos = butter_sos(order, cutoff_hz, fs_hz)
    from scipy import signal

    return signal.sosfiltfilt(sos, y, axis=0)
