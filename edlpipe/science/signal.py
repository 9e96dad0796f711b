"""Sampling-grid checks, resampling onto a uniform grid, and zero-phase Butterworth low-pass filtering.

The low-pass filter follows Karlgaard & Tynis (2019, NASA TM-2019-220282, section on IMU data processing): a
second-order Butterworth filter with a 5 Hz cut-off run forward and backward (zero phase). Filtering is for the
quantities that need smooth accelerations (attitude ratios, atmosphere); the trajectory integration uses the
unfiltered data, as in Karlgaard & Tynis. The filter is applied as cascaded second-order sections, which is
numerically robust for low cut-off/sample-rate ratios.

Why this module designs and runs the filter itself
--------------------------------------------------
The design (:func:`butter_sos`) and the zero-phase filter (:func:`sosfiltfilt`) compute exactly what
:func:`scipy.signal.butter` (``output="sos"``) and :func:`scipy.signal.sosfiltfilt` compute, with the same
section pairing, gain placement, odd-extension padding, pad length and initial conditions. They are written here
only because of import cost: ``import scipy.signal`` takes 0.6-1.3 s (since scipy 1.17 its array-API
capability decorator re-parses some 800 docstrings at import, scipy PR #24024, and it pulls in scipy.stats,
scipy.interpolate and scipy.optimize), the largest single cost of a cold pipeline run, for ~60 lines of
well-defined arithmetic. scipy.signal stays the independent reference: tests/science/test_signal.py compares
both functions with it to ~1e-12 relative over orders 1-10, many cut-offs and rates, 1-D and (N, k) input and
records at the padding limit. The run time never imports scipy.signal. The per-sample recursion is a compiled
kernel (:mod:`edlpipe.science.compiled`) with a pure-numpy reference path (``EDLPIPE_JIT=0``).

A digital filter assumes uniform sampling. A record that is not uniform (Pathfinder's first 10 s are at 1 Hz, the
rest at 32 Hz; Withers et al. 2003 section 3.1) or has gaps must be resampled first (:func:`resample_uniform`),
or refused (:class:`NonUniformSamplingError`); it is never filtered as if it were uniform.

References
----------
Oppenheim, A. V., Schafer, R. W. (2010), Discrete-Time Signal Processing, 3rd ed., Pearson: sec. 7.2.2 (the
bilinear transformation and its frequency warping), sec. 6.3.3-6.3.4 and 6.5 (cascade of second-order sections,
transposed direct form II), Appendix B.1 (Butterworth low-pass poles).
Gustafsson, F. (1996), Determining the initial states in forward-backward filtering, IEEE Trans. Signal
Processing 44(4), 988-992 (why forward-backward filtering needs matched initial states at both ends).
SciPy documentation of ``scipy.signal.sosfiltfilt`` (padtype="odd", the default ``padlen`` rule),
``scipy.signal.sosfilt_zi`` / ``lfilter_zi`` (steady-state initial conditions) and ``scipy.signal.zpk2sos``
(``pairing="nearest"``: the pole closest to the unit circle in the last section).
"""

from __future__ import annotations

import numpy as np

from edlpipe.science import compiled

__all__ = [
    "NonUniformSamplingError",
    "low_rate_mask",
    "is_uniform",
    "check_uniform",
    "uniform_grid",
    "resample_uniform",
    "butter_sos",
    "butter_magnitude",
    "sosfilt_zi",
    "sosfiltfilt_padlen",
    "sosfiltfilt",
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
    """Second-order sections of a digital low-pass Butterworth filter.

    The same sections as ``scipy.signal.butter(order, cutoff_hz, fs=fs_hz, output="sos")`` (to round-off):

    1. analog prototype poles on the unit circle's left half, s_m = -exp(i pi m / (2 N)), m = -N+1, -N+3, ..., N-1
       (Oppenheim & Schafer, App. B.1), no finite zeros, gain 1;
    2. pre-warped cut-off Omega_c = 2 f_s' tan(pi W / f_s') with the normalised frequency W = f_c / (f_s / 2) and
       f_s' = 2 (so Omega_c = 4 tan(pi W / 2)); poles scaled by Omega_c, gain Omega_c^N (O&S sec. 7.2.2,
       frequency warping: the digital filter's -3 dB point lands exactly at f_c);
    3. bilinear transform z = (2 f_s' + s) / (2 f_s' - s) of each pole; the N zeros at infinity map to z = -1; the
       gain is multiplied by Re(1 / prod(2 f_s' - s_m));
    4. pairing into sections as scipy's ``zpk2sos(pairing="nearest")``: for odd N a pole and a zero at the origin
       are added; repeatedly the remaining pole closest to the unit circle (with its conjugate, or a real pole with
       the next real pole closest to the circle) is paired with the nearest remaining zero and the next nearest
       real zero, filling the sections from the last one (the poles closest to the unit circle come last); the
       gain goes into the first section's numerator.

    Parameters
    ----------
    order : int
        Filter order N >= 1 (one pass).
    cutoff_hz : float
        -3 dB frequency f_c, Hz; 0 < f_c < f_s / 2.
    fs_hz : float
        Sample rate f_s, Hz.

    Returns
    -------
    ndarray, shape (ceil(N / 2), 6)
        Rows [b0, b1, b2, 1, a1, a2] of H_k(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2).
    """
    nyq = 0.5 * fs_hz
    if not 0 < cutoff_hz < nyq:
        raise ValueError(f"cutoff_hz must be in (0, Nyquist = {nyq:g} Hz) for a {fs_hz:g} Hz record; got {cutoff_hz:g}")
    if int(order) != order or order < 1:
        raise ValueError(f"order must be an integer >= 1; got {order!r}")
    n = int(order)
    wn = cutoff_hz / (fs_hz / 2)  # normalised to Nyquist, as scipy.signal.butter(fs=...)
    fs2 = 4.0  # 2 f_s' with scipy's internal f_s' = 2
    warped = fs2 * np.tan(np.pi * wn / 2.0)
    m = np.arange(-n + 1, n, 2, dtype=float)
    s_poles = warped * -np.exp(1j * np.pi * m / (2 * n))
    gain = warped**n * np.real(1.0 / np.prod(fs2 - s_poles))
    z_poles = (fs2 + s_poles) / (fs2 - s_poles)

    # one entry per conjugate pair (Im > 0) plus the real poles; zeros: N at z = -1 (+ one at 0 for odd N)
    complex_poles = [complex(p) for p in z_poles[m < 0]]
    real_poles = [float(np.real(p)) for p in z_poles[m == 0]]
    zeros = [-1.0] * n
    if n % 2:
        real_poles.append(0.0)
        zeros.append(0.0)
    poles: list[complex | float] = complex_poles + real_poles
    n_sections = (n + 1) // 2
    sos = np.zeros((n_sections, 6))
    for si in range(n_sections - 1, -1, -1):
        i1 = int(np.argmin([abs(1.0 - abs(p)) for p in poles]))
        p1 = poles.pop(i1)
        if isinstance(p1, float):  # real: pair with the remaining real pole closest to the unit circle
            reals = [i for i, p in enumerate(poles) if isinstance(p, float)]
            p2 = poles.pop(reals[int(np.argmin([abs(1.0 - abs(poles[i])) for i in reals]))])
            a1, a2 = -(p1 + p2), p1 * p2
        else:  # complex pair p1, conj(p1): (1 - p1 z^-1)(1 - conj(p1) z^-1)
            a1, a2 = -(p1.real + p1.real), p1.real * p1.real + p1.imag * p1.imag
        z1 = zeros.pop(int(np.argmin([abs(z - p1) for z in zeros])))
        z2 = zeros.pop(int(np.argmin([abs(z - p1) for z in zeros])))
        sos[si] = (1.0, -(z1 + z2), z1 * z2, 1.0, a1, a2)
    sos[0, :3] *= gain
    return sos


def butter_magnitude(f_hz, order: int, cutoff_hz: float, fs_hz: float, zero_phase: bool = True) -> np.ndarray:
    """Analytic magnitude response of the digital (bilinear-transform) Butterworth low-pass filter.

    |H(f)| = 1 / sqrt(1 + (tan(pi f / fs) / tan(pi f_c / fs))^(2 n)); the forward-backward filter applies it
    twice, so its gain is |H|^2 (``zero_phase=True``).
    """
    f = np.asarray(f_hz, dtype=float)
    w = np.tan(np.pi * f / fs_hz) / np.tan(np.pi * cutoff_hz / fs_hz)
    h = 1.0 / np.sqrt(1.0 + w ** (2 * order))
    return h**2 if zero_phase else h


def sosfilt_zi(sos) -> np.ndarray:
    """Steady-state initial states of a cascade of second-order sections for a unit step (``scipy.signal.sosfilt_zi``).

    For one section in transposed direct form II (y = b0 x + z0; z0' = b1 x - a1 y + z1; z1' = b2 x - a2 y) a
    constant input x = 1 gives the constant output G = (b0 + b1 + b2) / (1 + a1 + a2) when the states are
    z1 = b2 - a2 G and z0 = b1 - a1 G + z1 (the solution of z = A z + B that ``lfilter_zi`` solves). Section k's
    input is the DC gain product of the sections before it, so its states are scaled by that product.

    Returns
    -------
    ndarray, shape (n_sections, 2)
        Multiply by the first sample to start a filter in steady state.
    """
    sos = np.asarray(sos, dtype=float)
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for k, (b0, b1, b2, a0, a1, a2) in enumerate(sos):
        g = (b0 + b1 + b2) / (a0 + a1 + a2)
        z1 = b2 - a2 * g
        zi[k] = scale * (b1 - a1 * g + z1), scale * z1
        scale *= g
    return zi


def sosfiltfilt_padlen(sos) -> int:
    """The default odd-extension length of ``scipy.signal.sosfiltfilt``.

    3 (2 n_sections + 1 - min(#sections with b2 = 0, #sections with a2 = 0)): three times the number of filter
    taps, less the pole/zero pairs at the origin of odd-order designs. A record needs more samples than this.
    """
    sos = np.asarray(sos, dtype=float)
    ntaps = 2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * ntaps


@compiled.kernel(inline="always")
def _cascade_pass(sos, zi, ext, start, stop, step, z):
    """One pass of the section cascade over rows start, start+step, ... (not stop) of ext (M, K) in place, each
    column started in the steady state ``zi * ext[start]`` (transposed direct form II per section)."""
    n_sec = sos.shape[0]
    n_cols = ext.shape[1]
    for j in range(n_cols):
        for s in range(n_sec):
            z[s, 0, j] = zi[s, 0] * ext[start, j]
            z[s, 1, j] = zi[s, 1] * ext[start, j]
    for n in range(start, stop, step):
        for j in range(n_cols):
            x = ext[n, j]
            for s in range(n_sec):
                y = sos[s, 0] * x + z[s, 0, j]
                z[s, 0, j] = sos[s, 1] * x - sos[s, 4] * y + z[s, 1, j]
                z[s, 1, j] = sos[s, 2] * x - sos[s, 5] * y
                x = y
            ext[n, j] = x


@compiled.kernel
def _filtfilt_kernel(sos, zi, ext):
    """Forward then backward pass of a section cascade over ext (M, K) in place; zi (S, 2) unit-step states."""
    m_samples, n_cols = ext.shape
    z = np.empty((sos.shape[0], 2, n_cols))
    _cascade_pass(sos, zi, ext, 0, m_samples, 1, z)  # forward, from the steady state of the first sample
    _cascade_pass(sos, zi, ext, m_samples - 1, -1, -1, z)  # backward, from the forward pass's last sample


def _filtfilt_reference(sos, zi, ext):
    """Numpy reference of :func:`_filtfilt_kernel` (the same recursion, vectorised over the columns)."""
    for idx in (range(ext.shape[0]), range(ext.shape[0] - 1, -1, -1)):
        first = ext[idx[0]]
        z0 = [zi[s, 0] * first for s in range(sos.shape[0])]
        z1 = [zi[s, 1] * first for s in range(sos.shape[0])]
        for n in idx:
            x = ext[n]
            for s, (b0, b1, b2, _, a1, a2) in enumerate(sos):
                y = b0 * x + z0[s]
                z0[s] = b1 * x - a1 * y + z1[s]
                z1[s] = b2 * x - a2 * y
                x = y
            ext[n] = x


def sosfiltfilt(sos, x) -> np.ndarray:
    """Zero-phase forward-backward filtering with second-order sections along axis 0 (``scipy.signal.sosfiltfilt``).

    As scipy's default (``padtype="odd"``, ``padlen=None``): the record is extended at each end by
    ``L = sosfiltfilt_padlen(sos)`` samples of its odd (point-symmetric) reflection, 2 x[0] - x[L:0:-1] before
    and 2 x[-1] - x[-2:-L-2:-1] after; it is filtered forward from the steady state of its first sample
    (``sosfilt_zi(sos) * ext[0]``), the result backward from the steady state of its last sample, and the
    extension is cut off again. Each section is a transposed direct form II recursion.

    Parameters
    ----------
    sos : array_like, shape (n_sections, 6)
        Sections with a0 = 1 (:func:`butter_sos`).
    x : array_like, shape (N,) or (N, k)
        Uniformly sampled data; N must exceed the pad length.

    Returns
    -------
    ndarray, same shape as ``x``
    """
    sos = compiled.as_array(sos)
    if sos.ndim != 2 or sos.shape[1] != 6 or not np.all(sos[:, 3] == 1.0):
        raise ValueError(f"sos must have shape (n_sections, 6) with a0 = 1; got shape {sos.shape}")
    x = np.asarray(x, dtype=float)
    cols = x.reshape(x.shape[0], -1)
    edge = sosfiltfilt_padlen(sos)
    if cols.shape[0] <= edge:
        raise ValueError(f"the input must have more samples than the filter's pad length {edge}; "
                         f"got {cols.shape[0]}")
    ext = np.concatenate((2 * cols[:1] - cols[edge:0:-1], cols, 2 * cols[-1:] - cols[-2:-(edge + 2):-1]))
    ext = compiled.as_array(ext)
    zi = sosfilt_zi(sos)
    if compiled.enabled():
        _filtfilt_kernel(sos, zi, ext)
    else:
        _filtfilt_reference(sos, zi, ext)
    return ext[edge:ext.shape[0] - edge].reshape(x.shape)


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
    return sosfiltfilt(butter_sos(order, cutoff_hz, fs_hz), y)
