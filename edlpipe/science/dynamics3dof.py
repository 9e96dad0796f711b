"""Three-degree-of-freedom entry dynamics over a rotating planet (Christian, Verges & Braun, Eq. 1-10).

State vector and conventions
----------------------------
``X = (r, theta, phi, V_r, gamma, psi)`` with

======== ============================================================================================
``r``     radius from the planet's centre (m)
``theta`` planetocentric east longitude (rad)
``phi``   planetocentric latitude (rad)
``V_r``   speed relative to the rotating planet (atmosphere fixed to the surface, no winds) (m/s)
``gamma`` Mars-relative flight-path angle, **POSITIVE DOWN** (below the local horizontal), as in the paper (rad)
``psi``   Mars-relative heading, measured **counter-clockwise from east** (rad); Eq. 10 converts from azimuth
          (clockwise from north): ``psi = 90 deg + (360 deg - Az)``
======== ============================================================================================

Arrays are stacked along the first axis: ``X`` has shape ``(6,)`` or ``(6, N)`` (one column per sample), and every
function broadcasts over the trailing axes. Accelerations ``D`` and ``L`` are *specific* forces (``D/m``, ``L/m``,
m/s^2), ``g`` is the radial gravity magnitude (m/s^2, positive toward the centre), ``sigma`` the bank angle (rad).
Lift with ``sigma = 0`` points "up" in the vertical plane containing the velocity and reduces ``gamma``; positive
``sigma`` rotates the heading counter-clockwise, as in the paper's Eq. 5-6.

Deviation from the paper (Eq. 5)
--------------------------------
Eq. 5 as transcribed carries a stray partial term ``- omega^2 r cos(phi) cos(phi) - sin(gamma) sin(phi) sin(psi))``
before the centrifugal term (an unbalanced duplicate of it). Deriving the rotating-frame equations from
``dv/dt = a_aero + g - 2 omega x v - omega x (omega x r)`` resolved on the (v, gamma, psi) directions gives (gamma
positive down)::

    V gamma_dot = -L cos(sigma) + g cos(gamma) - V^2/r cos(gamma) - 2 omega V cos(phi) cos(psi)
                  - omega^2 r cos(phi) (cos(gamma) cos(phi) - sin(gamma) sin(phi) sin(psi))

i.e. the centrifugal term appears exactly once. Eq. 1-4 and 6 agree with the derivation as printed. The module's
tests check the equations against an independent Cartesian integration in the rotating and inertial frames.

Eq. 8 as printed, ``gamma = pi/2 - atan(horizontal / |V_i sin gamma_i|)``, always returns a downward angle; we use
``atan2`` with the sign of the vertical component, identical for descending flight and correct otherwise.

Validity: point mass, radial gravity only (the J2 latitude component is neglected in the 3-DOF form, as in the
paper), spherical coordinates singular at the poles (``cos(phi) = 0``) and at ``V_r = 0`` or ``gamma = +-90 deg``.

References
----------
Christian, J. A., Verges, A. M., Braun, R. D. Statistical reconstruction of Mars entry, descent, and landing
trajectories and atmospheric profiles. AIAA Space 2007. Section III.A, Eq. 1-10.
"""

from __future__ import annotations

import numpy as np

from .frames import (
    cartesian_to_spherical,
    enu_basis,
    fixed_to_inertial_state,
    inertial_to_fixed_state,
    rotation_angle,
    spherical_to_cartesian,
)

__all__ = [
    "STATE_NAMES",
    "R",
    "THETA",
    "PHI",
    "V",
    "GAMMA",
    "PSI",
    "eom",
    "jacobian",
    "azimuth_to_heading",
    "heading_to_azimuth",
    "inertial_to_relative",
    "relative_to_inertial",
    "state_to_cartesian",
    "cartesian_to_state",
]

STATE_NAMES = ("r_m", "theta_rad", "phi_rad", "v_rel_m_s", "gamma_rad", "psi_rad")
"""Names (with units) of the components of ``X``."""
R, THETA, PHI, V, GAMMA, PSI = range(6)


def eom(X, D_m_s2, L_m_s2, bank_rad, g_m_s2, omega_rad_s: float):
    """Time derivative of the 3-DOF state (Christian Eq. 1-6, Eq. 5 corrected; see the module docstring).

    Parameters
    ----------
    X : array_like, shape (6,) or (6, N)
        State ``(r, theta, phi, V_r, gamma, psi)`` (m, rad, rad, m/s, rad, rad); gamma positive down.
    D_m_s2, L_m_s2 : array_like
        Drag and lift specific forces ``D/m``, ``L/m`` (m/s^2), broadcastable to ``X[0]``.
    bank_rad : array_like
        Bank angle sigma (rad).
    g_m_s2 : array_like
        Radial gravity, positive toward the centre (m/s^2).
    omega_rad_s : float
        Planet rotation rate (rad/s).

    Returns
    -------
    ndarray, shape like X
        ``(r_dot, theta_dot, phi_dot, V_dot, gamma_dot, psi_dot)`` (m/s, rad/s, rad/s, m/s^2, rad/s, rad/s).

    Notes
    -----
    ::

        r_dot     = -V sin(gamma)                                                        (1)
        theta_dot = V cos(gamma) cos(psi) / (r cos(phi))                                  (2)
        phi_dot   = V cos(gamma) sin(psi) / r                                             (3)
        V_dot     = -D + g sin(gamma) - w^2 r cos(phi)(sin(gamma) cos(phi) + cos(gamma) sin(phi) sin(psi))  (4)
        gamma_dot = [-L cos(s) + g cos(gamma) - V^2/r cos(gamma) - 2 w V cos(phi) cos(psi)
                     - w^2 r cos(phi)(cos(gamma) cos(phi) - sin(gamma) sin(phi) sin(psi))] / V               (5)
        psi_dot   = [L sin(s)/cos(gamma) - V^2/r cos(gamma) cos(psi) tan(phi)
                     - 2 w V (tan(gamma) cos(phi) sin(psi) + sin(phi))
                     - w^2 r sin(phi) cos(phi) cos(psi) / cos(gamma)] / V                                    (6)
    """
    X = np.asarray(X, dtype=float)
    r, _, phi, v, gam, psi = X
    w = omega_rad_s
    sg, cg = np.sin(gam), np.cos(gam)
    sf, cf = np.sin(phi), np.cos(phi)
    sp, cp = np.sin(psi), np.cos(psi)
    sb, cb = np.sin(bank_rad), np.cos(bank_rad)
    D, L, g = D_m_s2, L_m_s2, g_m_s2
    w2rc = w * w * r * cf
    r_dot = -v * sg
    theta_dot = v * cg * cp / (r * cf)
    phi_dot = v * cg * sp / r
    v_dot = -D + g * sg - w2rc * (sg * cf + cg * sf * sp)
    gam_dot = (-L * cb + g * cg - v * v / r * cg - 2 * w * v * cf * cp - w2rc * (cg * cf - sg * sf * sp)) / v
    psi_dot = (
        L * sb / cg - v * v / r * cg * cp * sf / cf - 2 * w * v * (sg / cg * cf * sp + sf) - w2rc * sf * cp / cg
    ) / v
    return np.stack(np.broadcast_arrays(r_dot, theta_dot, phi_dot, v_dot, gam_dot, psi_dot), axis=0)


def jacobian(X, D_m_s2, L_m_s2, bank_rad, g_m_s2, omega_rad_s: float, *, dD_dr=0.0, dD_dV=0.0, dL_dr=0.0,
             dL_dV=0.0, dg_dr=None):
    """Analytic Jacobian ``A = d(X_dot)/dX`` of :func:`eom`.

    The force model enters through its partial derivatives: drag and lift may depend on radius (through the
    density) and speed (``D = rho V^2 C_D A / 2m`` gives ``dD_dV = 2 D / V`` at constant C_D), gravity on
    radius (default ``dg_dr = -2 g / r``, inverse-square). Bank angle is a parameter, not a state.

    Parameters
    ----------
    X, D_m_s2, L_m_s2, bank_rad, g_m_s2, omega_rad_s
        As for :func:`eom`.
    dD_dr, dD_dV, dL_dr, dL_dV : array_like
        Partials of the specific drag and lift (1/s^2 per m, 1/s).
    dg_dr : array_like, optional
        Partial of the radial gravity (1/s^2); default ``-2 g / r``.

    Returns
    -------
    ndarray, shape (6, 6) + X.shape[1:]
        ``A[i, j] = d X_dot[i] / d X[j]``; the theta column is zero (axisymmetric model).
    """
    X = np.asarray(X, dtype=float)
    r, _, phi, v, gam, psi = X
    w = omega_rad_s
    D, L, g = D_m_s2, L_m_s2, g_m_s2
    if dg_dr is None:
        dg_dr = -2.0 * g / r
    sg, cg = np.sin(gam), np.cos(gam)
    tg = sg / cg
    sf, cf = np.sin(phi), np.cos(phi)
    tf = sf / cf
    sp, cp = np.sin(psi), np.cos(psi)
    sb, cb = np.sin(bank_rad), np.cos(bank_rad)
    s2f, c2f = 2 * sf * cf, cf * cf - sf * sf
    w2 = w * w
    zero = np.zeros(np.broadcast(r, D, L, g, bank_rad).shape)
    A = np.zeros((6, 6) + zero.shape)

    def put(i, j, val):
        A[i, j] = val + zero

    # (1) r_dot = -V sin(gamma)
    put(0, V, -sg)
    put(0, GAMMA, -v * cg)
    # (2) theta_dot = V cos(gamma) cos(psi) / (r cos(phi))
    f2 = v * cg * cp / (r * cf)
    put(1, R, -f2 / r)
    put(1, PHI, f2 * tf)
    put(1, V, cg * cp / (r * cf))
    put(1, GAMMA, -v * sg * cp / (r * cf))
    put(1, PSI, -v * cg * sp / (r * cf))
    # (3) phi_dot = V cos(gamma) sin(psi) / r
    f3 = v * cg * sp / r
    put(2, R, -f3 / r)
    put(2, V, cg * sp / r)
    put(2, GAMMA, -v * sg * sp / r)
    put(2, PSI, v * cg * cp / r)
    # (4) V_dot
    put(3, R, -dD_dr + dg_dr * sg - w2 * cf * (sg * cf + cg * sf * sp))
    put(3, PHI, -w2 * r * (-sg * s2f + cg * sp * c2f))
    put(3, V, -dD_dV)
    put(3, GAMMA, g * cg - w2 * r * cf * (cg * cf - sg * sf * sp))
    put(3, PSI, -w2 * r * cf * cg * sf * cp)
    # (5) gamma_dot = N5 / V
    n5 = -L * cb + g * cg - v * v / r * cg - 2 * w * v * cf * cp - w2 * r * cf * (cg * cf - sg * sf * sp)
    put(4, R, (-dL_dr * cb + dg_dr * cg + v * v / (r * r) * cg - w2 * cf * (cg * cf - sg * sf * sp)) / v)
    put(4, PHI, (2 * w * v * sf * cp + w2 * r * (cg * s2f + sg * sp * c2f)) / v)
    put(4, V, -n5 / (v * v) + (-dL_dV * cb - 2 * v / r * cg - 2 * w * cf * cp) / v)
    put(4, GAMMA, (-g * sg + v * v / r * sg + w2 * r * cf * (sg * cf + cg * sf * sp)) / v)
    put(4, PSI, (2 * w * v * cf * sp + w2 * r * cf * sg * sf * cp) / v)
    # (6) psi_dot = N6 / V
    n6 = L * sb / cg - v * v / r * cg * cp * tf - 2 * w * v * (tg * cf * sp + sf) - w2 * r * sf * cf * cp / cg
    put(5, R, (dL_dr * sb / cg + v * v / (r * r) * cg * cp * tf - w2 * sf * cf * cp / cg) / v)
    put(5, PHI, (-v * v / r * cg * cp / (cf * cf) - 2 * w * v * (-tg * sf * sp + cf) - w2 * r * c2f * cp / cg) / v)
    put(5, V, -n6 / (v * v) + (dL_dV * sb / cg - 2 * v / r * cg * cp * tf - 2 * w * (tg * cf * sp + sf)) / v)
    put(5, GAMMA, (L * sb * sg / cg**2 + v * v / r * sg * cp * tf - 2 * w * v * cf * sp / cg**2
                   - w2 * r * sf * cf * cp * sg / cg**2) / v)
    put(5, PSI, (v * v / r * cg * sp * tf - 2 * w * v * tg * cf * cp + w2 * r * sf * cf * sp / cg) / v)
    return A


def azimuth_to_heading(azimuth_rad):
    """Heading (CCW from east) from azimuth (CW from north), Christian Eq. 10, wrapped to [0, 2 pi)."""
    return np.mod(2.5 * np.pi - np.asarray(azimuth_rad, dtype=float), 2.0 * np.pi)


def heading_to_azimuth(heading_rad):
    """Inverse of :func:`azimuth_to_heading` (Eq. 10 solved for the azimuth), wrapped to [0, 2 pi)."""
    return np.mod(2.5 * np.pi - np.asarray(heading_rad, dtype=float), 2.0 * np.pi)


def inertial_to_relative(r_m, phi_rad, V_i_m_s, gamma_i_rad, psi_i_rad, omega_rad_s: float):
    """Inertial speed, flight-path angle and heading -> Mars-relative ones (Christian Eq. 7-9).

    Parameters
    ----------
    r_m, phi_rad : array_like
        Radius (m) and latitude (rad).
    V_i_m_s, gamma_i_rad, psi_i_rad : array_like
        Inertial speed (m/s), inertial flight-path angle positive down (rad), inertial heading CCW from east (rad).
    omega_rad_s : float
        Rotation rate (rad/s); the atmosphere co-rotates, so ``v_rel = v_i - omega r cos(phi) e_east``.

    Returns
    -------
    V_r_m_s, gamma_rad, psi_rad : ndarray
        Relative speed (Eq. 7), flight-path angle positive down (Eq. 8, with atan2), heading in [0, 2 pi) (Eq. 9,
        with atan2 for the quadrant).
    """
    ve = V_i_m_s * np.cos(psi_i_rad) * np.cos(gamma_i_rad) - r_m * np.cos(phi_rad) * omega_rad_s
    vn = V_i_m_s * np.sin(psi_i_rad) * np.cos(gamma_i_rad)
    vd = V_i_m_s * np.sin(gamma_i_rad)
    vh = np.hypot(ve, vn)
    return np.hypot(vh, vd), np.arctan2(vd, vh), np.mod(np.arctan2(vn, ve), 2.0 * np.pi)


def relative_to_inertial(r_m, phi_rad, V_r_m_s, gamma_rad, psi_rad, omega_rad_s: float):
    """Inverse of :func:`inertial_to_relative` (Eq. 7-9 with ``+omega r cos(phi)`` on the east component)."""
    ve = V_r_m_s * np.cos(psi_rad) * np.cos(gamma_rad) + r_m * np.cos(phi_rad) * omega_rad_s
    vn = V_r_m_s * np.sin(psi_rad) * np.cos(gamma_rad)
    vd = V_r_m_s * np.sin(gamma_rad)
    vh = np.hypot(ve, vn)
    return np.hypot(vh, vd), np.arctan2(vd, vh), np.mod(np.arctan2(vn, ve), 2.0 * np.pi)


def state_to_cartesian(X, omega_rad_s: float, t_s=0.0, angle0_rad: float = 0.0):
    """Mars-relative 3-DOF state -> inertial Cartesian position and velocity.

    Parameters
    ----------
    X : array_like, shape (6,) or (6, N)
        Relative state (see module docstring).
    omega_rad_s : float
        Rotation rate (rad/s).
    t_s : array_like
        Time of each state from the inertial frame's epoch (s).
    angle0_rad : float
        Prime-meridian angle at the epoch (rad).

    Returns
    -------
    r_m, v_m_s : ndarray, shape (3,) or (N, 3)
        Inertial position (m) and velocity (m/s).
    """
    X = np.asarray(X, dtype=float)
    r, theta, phi, v, gam, psi = X
    east, north, up = enu_basis(phi, theta)
    c = np.cos(gam)[..., None]
    v_rel = np.asarray(v)[..., None] * (c * np.cos(psi)[..., None] * east + c * np.sin(psi)[..., None] * north
                                        - np.sin(gam)[..., None] * up)
    r_f = spherical_to_cartesian(r, phi, theta)
    return fixed_to_inertial_state(r_f, v_rel, rotation_angle(t_s, omega_rad_s, angle0_rad), omega_rad_s)


def cartesian_to_state(r_m, v_m_s, omega_rad_s: float, t_s=0.0, angle0_rad: float = 0.0):
    """Inverse of :func:`state_to_cartesian`: inertial ``(..., 3)`` position/velocity -> relative state ``(6, ...)``."""
    angle = rotation_angle(t_s, omega_rad_s, angle0_rad)
    r_f, v_rel = inertial_to_fixed_state(r_m, v_m_s, angle, omega_rad_s)
    r, lat, lon = cartesian_to_spherical(r_f)
    east, north, up = enu_basis(lat, lon)
    ve, vn, vu = (np.sum(v_rel * b, axis=-1) for b in (east, north, up))
    vh = np.hypot(ve, vn)
    return np.stack([r, lon, lat, np.hypot(vh, vu), np.arctan2(-vu, vh), np.mod(np.arctan2(vn, ve), 2 * np.pi)])
