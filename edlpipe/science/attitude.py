"""Attitude options for turning body-frame sensed accelerations into drag and lift (Withers et al. 2003,
sections 3.3-3.6; Christian, Verges & Braun section IV.A, Eq. 25-26).

Body frame: z is the symmetry axis, and aerodynamic deceleration is positive along +z (the axial acceleration
A_A = a_z); x and y span the normal plane.

- ``head_on``: the axis points along the flow (alpha = 0): a_drag = a_z, no lift (:func:`head_on`).
- ``drag_only``: the whole sensed acceleration is drag: a_drag = |a| (:func:`drag_only`).
- ``ratios``: the total angle of attack from C_N/C_A = A_N/A_A (Eq. 25) with A_N = sqrt(A_X^2 + A_Y^2) (Eq. 26),
  by inverting an aero model's C_N/C_A(alpha, Mach) in alpha (:func:`alpha_from_force_ratio`); clock angle
  phi = atan2(A_Y, A_X) when x and y are measured. Then drag and lift follow from the body-to-wind rotation:
  a_drag = A_A cos(alpha) + A_N sin(alpha), a_lift = |A_N cos(alpha) - A_A sin(alpha)| (:func:`wind_components`).
- ``gyro``: attitude from body rates (:mod:`edlpipe.science.quaternion`); with a relative velocity the angle of
  attack is the angle between the flow (-v_rel in body axes) and +z (:func:`flow_angles`).
"""

from __future__ import annotations

import numpy as np

from . import quaternion as Q

__all__ = ["head_on", "drag_only", "wind_components", "alpha_from_force_ratio", "flow_angles"]


def head_on(a_z):
    """Head-on option: (a_drag, a_lift) = (a_z, 0), m/s^2 (Withers et al. 2003 section 3.4)."""
    a = np.asarray(a_z, dtype=float)
    return a.copy(), np.zeros_like(a)


def drag_only(A):
    """Drag-only option: a_drag = |a| over the available axes (N, k), no lift, m/s^2."""
    A = np.asarray(A, dtype=float)
    a = np.linalg.norm(A.reshape(A.shape[0], -1), axis=1)
    return a, np.zeros_like(a)


def wind_components(a_axial, a_normal, alpha_rad):
    """Drag (along -v_rel) and lift magnitude from body axial/normal accelerations and total angle of attack.

    a_drag = A_A cos(alpha) + A_N sin(alpha); a_lift = |A_N cos(alpha) - A_A sin(alpha)| (rotation of the
    body (axial, normal) components into the wind frame; the same relation as C_D = C_A cos a + C_N sin a).
    """
    A, N, a = (np.asarray(x, dtype=float) for x in (a_axial, a_normal, alpha_rad))
    return A * np.cos(a) + N * np.sin(a), np.abs(N * np.cos(a) - A * np.sin(a))


def alpha_from_force_ratio(ratio, mach, coefficients, alpha_max_rad: float, n_grid: int = 221,
                           n_refine: int = 4):
    """Total angle of attack with C_N/C_A(alpha, Mach) = ratio (Christian et al. Eq. 25), vectorised.

    The model's ratio is evaluated on a uniform alpha grid over [0, alpha_max_rad] at every sample's Mach; the
    first grid cell whose ends bracket the measured ratio is taken (the smallest alpha, if the ratio is not
    monotone in alpha), then refined by ``n_refine`` regula-falsi (Illinois) steps inside the cell.

    Parameters
    ----------
    ratio : array_like, shape (N,)
        Measured A_N / A_A.
    mach : array_like, shape (N,)
        Mach number at each sample.
    coefficients : callable
        ``coefficients(alpha_rad, mach) -> (C_A, C_N)``, broadcasting (an aero model's method).
    alpha_max_rad : float
        Upper end of the search (the aero table's largest alpha).
    n_grid : int
        Grid points in alpha.

    Returns
    -------
    alpha_rad : ndarray, shape (N,)
        NaN where the ratio is not finite; 0 below the model's ratio at alpha = 0 and ``alpha_max_rad`` above its
        ratio at ``alpha_max_rad`` (saturated).
    saturated : ndarray of bool
        Where the measured ratio was outside the model's range.
    """
    r = np.asarray(ratio, dtype=float)
    m = np.asarray(mach, dtype=float)
    grid = np.linspace(0.0, alpha_max_rad, n_grid)
    ca, cn = coefficients(grid[None, :], m[:, None])
    g = cn / ca - r[:, None]  # (N, n_grid), increasing in alpha for a monotone table
    above = g >= 0
    k = np.argmax(above, axis=1)  # first grid point at or above the measured ratio
    none = ~above.any(axis=1)
    below0 = above[:, 0] & (g[:, 0] > 0)
    kk = np.clip(k, 1, n_grid - 1)
    lo, hi = grid[kk - 1], grid[kk]
    rows = np.arange(r.size)
    flo, fhi = g[rows, kk - 1], g[rows, kk]
    for _ in range(n_refine):  # Illinois regula falsi, all samples at once
        x = lo - flo * (hi - lo) / np.where(fhi != flo, fhi - flo, 1.0)
        ca_x, cn_x = coefficients(x, m)
        fx = cn_x / ca_x - r
        left = np.sign(fx) == np.sign(flo)
        lo, flo, fhi = np.where(left, x, lo), np.where(left, fx, flo), np.where(left, fhi * 0.5, fhi)
        hi, fhi, flo = np.where(left, hi, x), np.where(left, fhi, fx), np.where(left, flo, flo * 0.5)
    alpha = lo - flo * (hi - lo) / np.where(fhi != flo, fhi - flo, 1.0)
    alpha = np.where(none, alpha_max_rad, np.where(below0, 0.0, alpha))
    alpha = np.where(np.isfinite(r) & np.isfinite(m), alpha, np.nan)
    return alpha, (none | below0) & np.isfinite(r)


def flow_angles(q_body_to_inertial, v_rel_inertial):
    """Total angle of attack and clock angle of the flow in body axes.

    The flow direction is w = -v_rel rotated into the body frame; alpha = angle between w and +z (the axis along
    which drag is sensed), clock = atan2(w_y, w_x) (NaN when alpha = 0).

    Parameters
    ----------
    q_body_to_inertial : array_like, shape (N, 4)
    v_rel_inertial : array_like, shape (N, 3)
        Atmosphere-relative velocity in the inertial frame, m/s.

    Returns
    -------
    alpha_rad, clock_rad : ndarray, shape (N,)
    """
    w = -Q.rotate(Q.conjugate(q_body_to_inertial), v_rel_inertial)
    w = w / np.linalg.norm(w, axis=-1, keepdims=True)
    alpha = np.arccos(np.clip(w[:, 2], -1.0, 1.0))
    clock = np.where(np.hypot(w[:, 0], w[:, 1]) > 1e-12, np.arctan2(w[:, 1], w[:, 0]), np.nan)
    return alpha, clock
