"""Local polynomial fits of altimeter heights: height, descent speed and deceleration at a height crossing.

Christian, Verges & Braun (Sec. VI.B, Fig. 17, Eq. 41-42) fit the 8 Hz radar-altimeter heights over +-5 s around
the 1,000 m point with polynomials of order 2, 3 and 4 and differentiate twice to get the deceleration d2h/dt2
used in Eq. 40 (0.23988 m/s^2 quadratic, 0.23985 m/s^2 cubic and quartic).

Method: ordinary least squares in the centred time ``tau = t - t_c`` (conditioning: the paper's raw-t
coefficients of Eq. 42 span 12 orders of magnitude), ``h(tau) = sum_k c_k tau^k``. At ``tau = 0``:
``h = c_0``, ``dh/dt = c_1``, ``d2h/dt2 = 2 c_2``. Coefficient covariance ``s^2 (A^T A)^-1`` with
``s^2 = RSS / (N - p)`` (p = order + 1), so the 1-sigma of the height, speed and deceleration are
``sqrt(C_00)``, ``sqrt(C_11)``, ``2 sqrt(C_22)``. The crossing time ``t_c`` is where the samples first pass the
target height (linear interpolation between the bracketing samples), refined once as the root of the quadratic fit
over the window; the same ``t_c`` is used for every order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

__all__ = ["PolyFit", "crossing_time", "fit_local_polynomial", "fit_at_height", "to_raw_coefficients"]


@dataclass(frozen=True)
class PolyFit:
    """A local polynomial fit of h(t) (SI) evaluated at ``t_eval_s``."""

    order: int
    t_eval_s: float
    coef: np.ndarray
    """c_k of (t - t_eval_s)^k, lowest power first."""
    cov: np.ndarray
    residual_rms_m: float
    n_points: int

    @property
    def h_m(self) -> float:
        return float(self.coef[0])

    @property
    def h_sigma_m(self) -> float:
        return float(np.sqrt(self.cov[0, 0]))

    @property
    def v_m_s(self) -> float:
        """Descent speed v = -dh/dt (Christian Eq. 34), m/s."""
        return float(-self.coef[1])

    @property
    def v_sigma_m_s(self) -> float:
        return float(np.sqrt(self.cov[1, 1]))

    @property
    def decel_m_s2(self) -> float:
        """d2h/dt2 (= -dv/dt, Eq. 34), m/s^2; positive while the descent slows."""
        return float(2.0 * self.coef[2])

    @property
    def decel_sigma_m_s2(self) -> float:
        return float(2.0 * np.sqrt(self.cov[2, 2]))


def crossing_time(t_s, h_m, h_target_m) -> float:
    """First time the samples pass ``h_target_m`` (either direction), by linear interpolation, s."""
    t = np.asarray(t_s, dtype=float)
    d = np.asarray(h_m, dtype=float) - h_target_m
    ok = np.isfinite(d)
    t, d = t[ok], d[ok]
    idx = np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0)
    if idx.size == 0:
        raise ValueError(f"heights never pass {h_target_m} m (range {d.min() + h_target_m:.1f} .. "
                         f"{d.max() + h_target_m:.1f} m)")
    i = idx[0]
    if d[i] == d[i + 1]:
        return float(t[i])
    return float(t[i] + (t[i + 1] - t[i]) * d[i] / (d[i] - d[i + 1]))


def fit_local_polynomial(t_s, h_m, t_eval_s, order, half_window_s=5.0) -> PolyFit:
    """Least-squares polynomial of ``order`` to the samples within ``half_window_s`` of ``t_eval_s``.

    Parameters
    ----------
    t_s, h_m : array_like
        Sample times (s) and heights (m).
    t_eval_s : float
        Centre of the window and evaluation time, s.
    order : int
        Polynomial order (>= 2 for a deceleration).
    half_window_s : float
        Half-width of the window, s (5 s in Christian Sec. VI.B).
    """
    t = np.asarray(t_s, dtype=float)
    h = np.asarray(h_m, dtype=float)
    sel = (np.abs(t - t_eval_s) <= half_window_s) & np.isfinite(h)
    p = int(order) + 1
    if int(order) < 2:
        raise ValueError(f"order must be >= 2 for a deceleration; got {order}")
    if sel.sum() <= p:
        raise ValueError(f"{sel.sum()} samples within +-{half_window_s} s of {t_eval_s} s; need > {p}")
    tau = t[sel] - t_eval_s
    A = P.polyvander(tau, int(order))
    q, r = np.linalg.qr(A)
    coef = np.linalg.solve(r, q.T @ h[sel])
    resid = h[sel] - A @ coef
    dof = tau.size - p
    s2 = float(resid @ resid) / dof
    r_inv = np.linalg.inv(r)
    cov = s2 * (r_inv @ r_inv.T)
    return PolyFit(order=int(order), t_eval_s=float(t_eval_s), coef=coef, cov=cov,
                   residual_rms_m=float(np.sqrt(np.mean(resid ** 2))), n_points=int(tau.size))


def fit_at_height(t_s, h_m, h_target_m=1000.0, orders=(2, 3, 4), half_window_s=5.0) -> list[PolyFit]:
    """Fits of each order around the time the heights pass ``h_target_m`` (see module docstring)."""
    t_c = crossing_time(t_s, h_m, h_target_m)
    quad = fit_local_polynomial(t_s, h_m, t_c, 2, half_window_s)
    roots = P.polyroots(quad.coef - np.array([h_target_m, 0.0, 0.0]))
    roots = roots[np.isreal(roots)].real
    if roots.size:
        t_c = float(t_c + roots[np.argmin(np.abs(roots))])
    return [fit_local_polynomial(t_s, h_m, t_c, k, half_window_s) for k in orders]


def to_raw_coefficients(fit: PolyFit) -> np.ndarray:
    """Coefficients of the fit as a polynomial in absolute ``t`` (highest power first, as Christian Eq. 41-42)."""
    shifted = P.Polynomial(fit.coef)(P.Polynomial([-fit.t_eval_s, 1.0]))
    return shifted.coef[::-1]
