"""Blending a reconstructed density profile with a pre-flight dispersed atmosphere (Karlgaard & Tynis section 5.3).

Model
-----
Inside an altitude band where the vehicle aerodynamics are well known (Phoenix: 86.6 to 14.4 km) the density is the
deceleration-derived one. Outside it, the dispersed pre-flight profile that fits the reconstructed density best in
the band (least squares in ln rho on a uniform altitude grid, :func:`rank_members`) is used, anchored to the
reconstruction: above the band it is scaled by the mean ratio reconstructed / member over the top ``window`` of the
band, below by the same over the bottom ``window`` (continuity at both edges, :func:`blend_ln_density`). Pressure
follows from the hydrostatic equation integrated top-down from ``p = 0`` at a top altitude (200 km for Phoenix;
the missing column above it is negligible), temperature from the ideal gas law (:func:`top_down_pressure`).

Everything is vectorised over rows (``(S, n)`` arrays), so the same functions give the best estimate (one row) and
the Monte Carlo samples of its uncertainty (each row its own perturbed reconstruction and its own choice among the
best-fitting members).

Assumptions: the profile is a function of altitude alone (horizontally uniform, as the reconstruction itself); the
anchoring factors are constant outside the band.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rank_members", "binned_profile", "conditional_prediction", "predictive_choice",
           "local_linear_smooth", "blend_ln_density", "top_down_pressure", "temperature_blend_below"]


def rank_members(alt_band_m, ln_rho_band, members_ln_rho_at, grid_step_m: float = 250.0):
    """Dispersed profiles ordered by their fit to the reconstructed density in the band.

    Parameters
    ----------
    alt_band_m, ln_rho_band : ndarray (k,)
        Reconstructed ln density at the band samples (any order).
    members_ln_rho_at : callable
        ``members_ln_rho_at(alt_m (g,)) -> (n_profiles, g)`` ln density of every dispersed profile.
    grid_step_m : float
        Uniform altitude grid of the fit (so a slow descent does not weigh more than a fast one), m.

    Returns
    -------
    order : ndarray (n_profiles,)
        Member indices, best fit first.
    rms : ndarray (n_profiles,)
        Root-mean-square ln-density residual of each member (in member order).
    """
    h = np.asarray(alt_band_m, float)
    y = np.asarray(ln_rho_band, float)
    srt = np.argsort(h)
    grid = np.arange(h[srt][0], h[srt][-1], grid_step_m)
    if grid.size < 2:
        grid = np.array([h.min(), h.max()])
    target = np.interp(grid, h[srt], y[srt])
    res = members_ln_rho_at(grid) - target[None, :]
    rms = np.sqrt(np.mean(res * res, axis=1))
    return np.argsort(rms, kind="stable"), rms


def binned_profile(alt_m, values, step_m: float):
    """Means of ``values`` (rows of a (k, n) array, or one (n,) series) in ``step_m``-thick altitude bins.

    Returns ``(alt_mean (b,), values_mean (k, b) or (b,), count (b,))``; bins without samples are dropped and NaN
    samples are ignored (a bin of NaNs only is dropped)."""
    h = np.asarray(alt_m, float)
    Y = np.atleast_2d(np.asarray(values, float))
    ok = np.isfinite(h) & np.all(np.isfinite(Y), axis=0)
    h, Y = h[ok], Y[:, ok]
    if h.size == 0:
        empty = np.zeros((Y.shape[0], 0)) if np.ndim(values) > 1 else np.zeros(0)
        return np.zeros(0), empty, np.zeros(0, int)
    idx = np.floor((h - h.min()) / float(step_m)).astype(int)
    uniq, inv, cnt = np.unique(idx, return_inverse=True, return_counts=True)
    hm = np.bincount(inv, weights=h) / cnt
    Ym = np.stack([np.bincount(inv, weights=y) / cnt for y in Y])
    return hm, (Ym if np.ndim(values) > 1 else Ym[0]), cnt


def conditional_prediction(features, outside, obs, obs_cov):
    """Gaussian conditioning over the ensemble: what the band says about the profile outside it.

    The ensemble (N members) gives the joint mean and covariance of the band features ``f`` (ln density on the
    band grid) and the outside quantities ``x`` (e.g. temperature below the band, ln density above it). With the
    reconstruction ``y = f + e``, ``e ~ N(0, obs_cov)``, the best linear (for a Gaussian ensemble: conditional)
    estimate of the outside profile and its 1-sigma are

        x_hat = mean_x + C_xf (C_ff + obs_cov)^-1 (y - mean_f),
        var   = diag(C_xx - C_xf (C_ff + obs_cov)^-1 C_fx)

    (the Kalman update with the ensemble covariance; Evensen 2003).

    Parameters
    ----------
    features : ndarray (N, k)
    outside : ndarray (N, m)
    obs : ndarray (k,)
    obs_cov : ndarray (k, k)

    Returns
    -------
    x_hat, sd : ndarray (m,)
    """
    F = np.asarray(features, float)
    X = np.asarray(outside, float)
    dF = F - F.mean(axis=0)
    dX = X - X.mean(axis=0)
    n = F.shape[0] - 1
    S = dF.T @ dF / n + np.asarray(obs_cov, float)
    Cxf = dX.T @ dF / n
    G = np.linalg.solve(S, Cxf.T).T
    x_hat = X.mean(axis=0) + G @ (np.asarray(obs, float) - F.mean(axis=0))
    var = np.sum(dX * dX, axis=0) / n - np.sum(G * Cxf, axis=1)
    return x_hat, np.sqrt(np.clip(var, 1e-30, None))


def predictive_choice(candidates, outside, x_hat, sd, groups=None):
    """Among ``candidates`` (member indices, e.g. the best band fits), the one whose outside profile is nearest
    the conditional prediction: the smallest mean of ``((x_j - x_hat) / sd)^2`` per group of outside quantities
    (``groups``: an integer label per column, e.g. 0 below the band, 1 above; each group weighs equally).

    Returns the candidates ordered nearest first and their distances."""
    c = np.asarray(candidates, int)
    z = (np.asarray(outside, float)[c] - x_hat[None, :]) / sd[None, :]
    g = np.zeros(z.shape[1], int) if groups is None else np.asarray(groups, int)
    d = sum(np.mean(z[:, g == k] ** 2, axis=1) for k in np.unique(g))
    o = np.argsort(d, kind="stable")
    return c[o], d[o]


def local_linear_smooth(alt_m, y, window_m: float):
    """Local-linear smoothing in altitude: at every sample, the value at its altitude of the least-squares line
    through the samples within ``window_m / 2`` of it (a boxcar-weighted local regression).

    A line is reproduced exactly, also at the ends of the data where the window is one-sided, so the exponential
    decrease of density (ln rho nearly linear in altitude) is not biased by the smoothing; structure of vertical
    wavelength lambda is attenuated by about sinc(window / lambda) (2 % at lambda = 10 window).

    Parameters
    ----------
    alt_m : ndarray (n,)
        Sample altitudes (any order), m.
    y : ndarray (S, n) or (n,)
        Values (one series per row), e.g. ln density and its Monte Carlo rows.
    window_m : float
        Full width of the window, m.

    Returns
    -------
    ndarray like ``y``
    """
    h = np.asarray(alt_m, float)
    Y = np.atleast_2d(np.asarray(y, float))
    o = np.argsort(h, kind="stable")
    hs, Ys = h[o], Y[:, o]
    x = hs - hs.mean()  # conditioning of the sums
    lo = np.searchsorted(hs, hs - 0.5 * window_m, side="left")
    hi = np.searchsorted(hs, hs + 0.5 * window_m, side="right")

    def wsum(v):  # windowed sums via cumulative sums, for v (n,) or (S, n)
        c = np.concatenate([np.zeros(v.shape[:-1] + (1,)), np.cumsum(v, axis=-1)], axis=-1)
        return c[..., hi] - c[..., lo]

    n0, s1, s2 = wsum(np.ones_like(x)), wsum(x), wsum(x * x)
    t0, t1 = wsum(Ys), wsum(Ys * x[None, :])
    det = n0 * s2 - s1 * s1
    with np.errstate(invalid="ignore", divide="ignore"):
        a = (s2 * t0 - s1 * t1) / det
        b = (n0 * t1 - s1 * t0) / det
    sm = np.where(det[None, :] > 1e-12 * n0[None, :] ** 2 * (window_m**2 + 1.0), a + b * x[None, :], t0 / n0)
    out = np.empty_like(Ys)
    out[:, o] = sm
    return out.reshape(np.shape(y))


def blend_ln_density(alt_m, ln_rho_rec, member_ln_rho, side, window_m: float = 2000.0):
    """Blended ln density: the reconstruction in the band, the anchored member outside it.

    Parameters
    ----------
    alt_m : ndarray (n,)
        Altitudes of the samples, m.
    ln_rho_rec : ndarray (S, n)
        Reconstructed ln density (used where ``side == 0``).
    member_ln_rho : ndarray (S, n)
        The chosen dispersed profile's ln density at the samples (one member per row).
    side : ndarray (n,) of int
        +1 above the band, 0 inside, -1 below.
    window_m : float
        Thickness of the band's top and bottom layers over which the anchoring ratio is averaged, m.

    Returns
    -------
    ndarray (S, n)
    """
    h = np.asarray(alt_m, float)
    inside = side == 0
    if not inside.any():
        raise ValueError("blending needs reconstructed samples inside the band")
    h_in = h[inside]
    top = inside & (h >= h_in.max() - window_m)
    bot = inside & (h <= h_in.min() + window_m)
    d = ln_rho_rec - member_ln_rho
    off_top = np.mean(d[:, top], axis=1, keepdims=True)
    off_bot = np.mean(d[:, bot], axis=1, keepdims=True)
    out = np.where(inside[None, :], ln_rho_rec, member_ln_rho)
    out = np.where((side > 0)[None, :], member_ln_rho + off_top, out)
    return np.where((side < 0)[None, :], member_ln_rho + off_bot, out)


def top_down_pressure(alt_m, rho_kg_m3, g_m_s2, alt_top_m: float, p_top_pa: float = 0.0):
    """Hydrostatic pressure integrated top-down through the samples from ``p_top_pa`` at ``alt_top_m``.

    Parameters
    ----------
    alt_m : ndarray (n,)
        Sample altitudes (any order; the profile is taken as a function of altitude), m; the highest must be
        ``alt_top_m`` or below (add profile points up to it).
    rho_kg_m3 : ndarray (S, n)
        Densities (one profile per row).
    g_m_s2 : ndarray (n,)
        Gravity at the samples, m/s^2 (positive).
    alt_top_m, p_top_pa : float
        Boundary condition (Karlgaard & Tynis 5.3: p = 0 at 200 km).

    Returns
    -------
    ndarray (S, n)
        Pressure, Pa, in the input order: p(h) = p_top + integral_h^h_top rho g dh' (trapezoids; the integrand is
        held at its highest-sample value up to ``alt_top_m``).
    """
    h = np.asarray(alt_m, float)
    order = np.argsort(-h, kind="stable")
    hs = h[order]
    f = np.atleast_2d(rho_kg_m3)[:, order] * np.asarray(g_m_s2, float)[order][None, :]
    dh = hs[:-1] - hs[1:]
    cum = np.concatenate([np.zeros((f.shape[0], 1)), np.cumsum(0.5 * (f[:, 1:] + f[:, :-1]) * dh, axis=1)], axis=1)
    p_sorted = p_top_pa + max(alt_top_m - hs[0], 0.0) * f[:, :1] + cum
    p = np.empty_like(p_sorted)
    p[:, order] = p_sorted
    return p


def temperature_blend_below(alt_m, alt_grid_m, T_member_grid_k, T_bottom_k, p_bottom_pa, alt_release_m, g_grid_m_s2,
                            molar_mass_kg_kmol: float, gas_constant: float = 8314.46261815324):
    """Below the band: the member's TEMPERATURE with the band-bottom offset released linearly to zero, integrated
    hydrostatically down from the band bottom's pressure (the alternative to the density anchoring of
    :func:`blend_ln_density`, for a member chosen by what it does lower down, e.g. under the parachute).

        T(z) = T_m(z) + (T_b - T_m(z_b)) w(z),   w = clip((z - z_r) / (z_b - z_r), 0, 1)
        ln p(z) = ln p_b + integral_z^z_b M g / (R T) dz',   rho = M p / (R T)

    so T, p and rho are continuous at the band bottom z_b (the grid's first, highest point) and the profile is the
    member's own temperature below the release altitude z_r.

    Parameters
    ----------
    alt_m : ndarray (n,)
        Altitudes to evaluate (at or below the band bottom), m.
    alt_grid_m : ndarray (G,)
        Integration grid, descending from the band bottom z_b to the lowest ``alt_m`` or below, m.
    T_member_grid_k : ndarray (S, G)
        Each row's member temperature on the grid, K.
    T_bottom_k, p_bottom_pa : ndarray (S,)
        The reconstruction's temperature and pressure at the band bottom, per row.
    alt_release_m : float
        Where the offset has decayed to zero (the top of the lower constraint's data), m.
    g_grid_m_s2 : ndarray (G,)
        Gravity on the grid, m/s^2.
    molar_mass_kg_kmol : float
    gas_constant : float
        J/(kmol K).

    Returns
    -------
    rho_kg_m3, p_pa, T_k : ndarray (S, n)
    """
    z = np.asarray(alt_grid_m, float)
    Tm = np.atleast_2d(np.asarray(T_member_grid_k, float))
    zb = z[0]
    w = np.clip((z - alt_release_m) / max(zb - alt_release_m, 1e-9), 0.0, 1.0)
    T = Tm + (np.asarray(T_bottom_k, float)[:, None] - Tm[:, :1]) * w[None, :]
    f = molar_mass_kg_kmol * np.asarray(g_grid_m_s2, float)[None, :] / (gas_constant * T)
    dz = z[:-1] - z[1:]  # positive (descending grid)
    lnp = np.log(np.asarray(p_bottom_pa, float))[:, None] + np.concatenate(
        [np.zeros((T.shape[0], 1)), np.cumsum(0.5 * (f[:, 1:] + f[:, :-1]) * dz[None, :], axis=1)], axis=1)
    za = np.asarray(alt_m, float)
    zr = z[::-1]  # ascending for interp
    T_out = np.stack([np.interp(za, zr, row[::-1]) for row in T])
    p_out = np.exp(np.stack([np.interp(za, zr, row[::-1]) for row in lnp]))
    return molar_mass_kg_kmol * p_out / (gas_constant * T_out), p_out, T_out
