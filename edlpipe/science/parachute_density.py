"""The shape of the density profile under the parachute, from the sensed drag (the lower constraint of blending).

Model
-----
Under a deployed parachute the sensed specific force ``f`` (non-gravitational acceleration, here rotated to
north-east-down by the reconstructed attitude) is the drag of the parachute along the air-relative velocity ``-u``
plus the aerodynamics of the body below it (capsule, backshell + lander; body axes ``C_A``, ``C_N`` at the total
angle of attack alpha). Its component along the air velocity is

    D = -f . u = q / m [k S_0 C_D(M) + S (C_A(alpha, M) cos alpha + C_N(alpha, M) sin alpha)],   q = rho V^2 / 2

(the normal force of the body, opposite the lateral air velocity, projects on ``u`` with ``sin alpha``; buoyancy,
~rho g Vol / m ~ 1e-4 of the drag for a 12 m canopy on Mars, is neglected). ``k`` is the unknown factor of the
parachute's flight drag coefficient over its nominal table ``C_D(M)``. With the parachute's share of the drag
area dominant (Phoenix: 109 m^2 x 0.6 against 5.5 m^2 x 1.0) and nearly constant,

    ln rho = ln(2 m D / (V^2 [S_0 C_D(M) + S C_body])) - ln k_eff                               (1)

is known up to an additive constant: the SHAPE of ln rho(z), hence the scale height and, through hydrostatics and
the ideal gas law, the temperature, does not depend on ``k`` (:func:`ln_density_shape`).

The air velocity (:func:`air_velocity_from_drag`): the total aerodynamic force of a parachute system points (to
within the body's normal force, ~1 deg) against the air-relative velocity, so ``u = -f / |f|``; with no vertical
wind the vertical component of the air velocity is the vertical component of the planet-relative velocity, so

    V = v_down / u_down,    v_air = V u                                                          (2)

and the horizontal wind drops out: once the system drifts with the wind (the air velocity within ~10-20 deg of the
vertical) a direction error ``d theta`` changes V by ``tan(theta) d theta`` only (second order in the tilt), where
a wind error would change it to first order in the horizontal air speed.

Error model (:func:`ln_density_covariance`; of ln rho in altitude bins): accelerometer noise
``sigma_a / D / sqrt(n_bin)``, the direction error ``2 tan(theta) sigma_theta`` (the body's normal force and the
attitude error) and the vertical velocity error ``2 sigma_vz / v_down``, independent between bins; the vertical
wind ``2 sigma_w / V``, correlated in altitude (exponential, a correlation length). The constant factors (``k``,
the mass, an accelerometer bias or scale factor while D is nearly constant) are absorbed by the profiled
constant; the uncertain Mach dependence of ``C_D`` enters as a nuisance regressor ``(M - mean M)`` with a
Gaussian prior on its coefficient (:func:`profiled_misfit`).

References
----------
Christian, Verges & Braun, section VI (Eq. 33-40: the same force balance, solved for C_D with a known density).
Karlgaard & Tynis, NASA TM-2019-220282, section 5.3 (the best-fitting dispersed profile used below 14.4 km).
"""

from __future__ import annotations

import numpy as np

__all__ = ["air_velocity_from_drag", "ln_density_shape", "ln_density_covariance", "profiled_misfit"]


def air_velocity_from_drag(f_ned, v_ned):
    """Air-relative velocity from the drag direction and the vertical velocity, Eq. (2) of the module docstring.

    Parameters
    ----------
    f_ned : ndarray (n, 3)
        Sensed specific force in north-east-down axes, m/s^2 (the drag: against the air velocity).
    v_ned : ndarray (n, 3)
        Planet-relative velocity in north-east-down axes, m/s (down positive while descending).

    Returns
    -------
    v_air_ned : ndarray (n, 3)
        ``V u`` with ``u = -f / |f|`` and ``V = v_down / u_down`` (no vertical wind), m/s.
    tan_theta : ndarray (n,)
        Tangent of the air velocity's angle from the vertical, ``|u_horizontal| / u_down``.
    """
    f = np.asarray(f_ned, float)
    u = -f / np.linalg.norm(f, axis=-1)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        V = np.asarray(v_ned, float)[..., 2] / u[..., 2]
        tan_theta = np.hypot(u[..., 0], u[..., 1]) / u[..., 2]
    return V[..., None] * u, tan_theta


def ln_density_shape(f_ned, v_air_ned, mass_kg, drag_area_m2):
    """ln density up to an additive constant (``-ln k``), Eq. (1) of the module docstring.

    Parameters
    ----------
    f_ned : ndarray (n, 3)
        Sensed specific force, m/s^2 (any frame shared with ``v_air_ned``).
    v_air_ned : ndarray (n, 3)
        Air-relative velocity, m/s.
    mass_kg : ndarray (n,) or float
        Mass of the descending system, kg.
    drag_area_m2 : ndarray (n,)
        Nominal drag area along the air velocity, ``S_0 C_D(M) + S (C_A cos alpha + C_N sin alpha)``, m^2.

    Returns
    -------
    ndarray (n,)
        ``ln(2 m D / (V^2 drag_area))`` with ``D = -f . u``: ln(rho / (kg/m^3)) + ln k (NaN where D <= 0).
    """
    va = np.asarray(v_air_ned, float)
    V = np.linalg.norm(va, axis=-1)
    D = -np.einsum("...i,...i->...", np.asarray(f_ned, float), va) / V
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(D > 0, np.log(2.0 * np.asarray(mass_kg, float) * D / (V**2 * drag_area_m2)), np.nan)


def ln_density_covariance(drag_m_s2, v_air_m_s, v_down_m_s, tan_theta, count, alt_m, *, accel_sigma_m_s2: float,
                          direction_sigma_rad: float, vertical_wind_sigma_m_s: float,
                          vertical_wind_correlation_m: float, v_down_sigma_m_s=0.0):
    """Error covariance of the binned ln-density shape observations (module docstring, "Error model").

    Parameters
    ----------
    drag_m_s2, v_air_m_s, v_down_m_s, tan_theta : ndarray (b,)
        Bin means of the drag D, the air speed, the vertical (down) speed and tan(theta).
    count : ndarray (b,)
        Samples per bin (the accelerometer noise averages over them).
    alt_m : ndarray (b,)
        Bin altitudes, m (for the vertical wind's correlation).
    accel_sigma_m_s2 : float
        Accelerometer noise per sample, m/s^2.
    direction_sigma_rad : float
        1-sigma of the drag direction as the air-velocity direction (body normal force, attitude), rad;
        independent between bins (the body's coning, 4 s at 0.25 Hz, is about one bin).
    vertical_wind_sigma_m_s : float
        1-sigma of the vertical wind (taken as zero in Eq. 2), m/s.
    vertical_wind_correlation_m : float
        Its correlation length (exponential in altitude), m.
    v_down_sigma_m_s : float or ndarray (b,)
        1-sigma of the trajectory's vertical velocity, m/s (independent between bins: conservative for the shape).

    Returns
    -------
    ndarray (b, b)
        ``diag(white^2) + a a^T exp(-|dz| / L)`` with ``white^2 = (sigma_a / D)^2 / n + (2 tan(theta)
        sigma_theta)^2 + (2 sigma_vz / v_down)^2`` and ``a = 2 sigma_w / V``: ln rho = ln D - 2 ln V + const, so a
        relative speed error counts twice.
    """
    c = np.maximum(np.asarray(count, float), 1.0)
    white2 = ((accel_sigma_m_s2 / np.asarray(drag_m_s2, float)) ** 2 / c
              + (2.0 * np.asarray(tan_theta, float) * direction_sigma_rad) ** 2
              + (2.0 * np.asarray(v_down_sigma_m_s, float) / np.asarray(v_down_m_s, float)) ** 2)
    a = 2.0 * vertical_wind_sigma_m_s / np.asarray(v_air_m_s, float)
    z = np.asarray(alt_m, float)
    corr = np.exp(-np.abs(z[:, None] - z[None, :]) / max(float(vertical_wind_correlation_m), 1e-9))
    return np.diag(white2) + np.outer(a, a) * corr


def profiled_misfit(obs, cov, members, regressors, prior_sigmas):
    """Misfit of each candidate profile to an observation known up to nuisance terms, the nuisances profiled out.

    For member ``j`` the residual ``r = obs - members[j]`` is modelled as ``X beta + e``, ``e ~ N(0, C)``, with a
    Gaussian prior ``beta_i ~ N(0, prior_sigmas[i]^2)`` (``inf``: free, e.g. the constant ``ln k``). The misfit is
    the minimum over beta of the penalised chi-square (generalised least squares after whitening by the Cholesky
    factor of C):

        J_j = (r - X beta)^T C^-1 (r - X beta) + sum(beta^2 / prior^2),
        beta = (X^T C^-1 X + P)^-1 X^T C^-1 r,   P = diag(1 / prior^2).

    Parameters
    ----------
    obs : ndarray (b,)
        Observations (e.g. binned ln density up to a constant).
    cov : ndarray (b,) or (b, b)
        Their 1-sigma (independent) or their covariance.
    members : ndarray (N, b)
        The candidates at the observations' abscissae.
    regressors : ndarray (b, p)
        Nuisance columns (a column of ones for an unknown constant).
    prior_sigmas : sequence of p floats
        Prior 1-sigma of each nuisance coefficient (``np.inf``: free).

    Returns
    -------
    J : ndarray (N,)
        Penalised chi-square (not divided by b).
    beta : ndarray (N, p)
    """
    y = np.asarray(obs, float)
    C = np.asarray(cov, float)
    C = np.diag(C**2) if C.ndim == 1 else C
    X = np.asarray(regressors, float).reshape(y.size, -1)
    ps = np.asarray(prior_sigmas, float)
    if np.any(ps <= 0):
        raise ValueError("prior_sigmas must be positive (np.inf for a free coefficient)")
    P = np.diag(1.0 / ps**2)  # 0 for a free coefficient
    L = np.linalg.cholesky(C)
    Xw = np.linalg.solve(L, X)
    Rw = np.linalg.solve(L, (y[None, :] - np.asarray(members, float)).T).T
    A = Xw.T @ Xw + P
    beta = np.linalg.solve(A, Xw.T @ Rw.T).T
    res = Rw - beta @ Xw.T
    J = np.sum(res * res, axis=1) + np.einsum("ni,ij,nj->n", beta, P, beta)
    return J, beta
