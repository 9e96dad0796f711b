"""Reference frames: Mars-equatorial inertial <-> Mars-fixed, spherical <-> Cartesian, local bases.

Frames (Withers et al. 2003, Sect. 2.3-2.4)
--------------------------------------------
- **inertial** (Withers' *inertial Cartesian*): origin at Mars' centre of mass, z along the spin axis, x through
  the prime meridian at the epoch ``t = 0`` (the pipeline's entry epoch) when ``angle0_rad = 0``.
- **Mars-fixed** (Withers' *momentary Cartesian*): rotates with Mars; x through 0 deg E, z along the spin axis.
  The two frames are related by a rotation about z by the angle ``angle0_rad + omega * t`` (Withers Eq. 2a-c):
  ``v_inertial = Rz(angle) @ v_fixed``.
- **spherical**: radius ``r`` (m), planetocentric latitude ``lat`` (rad, north positive) and east longitude
  ``lon`` (rad, in [0, 2 pi)). Withers writes colatitude; we use latitude throughout (colatitude = pi/2 - lat).
- **local basis** at (lat, lon): unit vectors east, north, up (ENU) or north, east, down (NED), expressed in the
  frame in which (lat, lon) are given.

Velocities given as (speed, flight-path angle, azimuth) use the flight-path angle **positive below the local
horizontal** (Withers Sect. 4.2, Christian et al.) and the azimuth **clockwise from north**.

All functions are vectorised: vectors are arrays of shape ``(..., 3)`` (last axis = x, y, z); angles and radii are
broadcastable arrays.

References
----------
Withers, P. et al. (2003). Planetary and Space Science 51, 541-561, Sect. 2.3-2.4, Eq. 1-2, 15-16.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "rotation_angle",
    "rot_z",
    "fixed_to_inertial",
    "inertial_to_fixed",
    "fixed_to_inertial_state",
    "inertial_to_fixed_state",
    "spherical_to_cartesian",
    "cartesian_to_spherical",
    "enu_basis",
    "ned_basis",
    "velocity_from_angles",
    "angles_from_velocity",
]


def rotation_angle(t_s, omega_rad_s: float, angle0_rad: float = 0.0):
    """Angle of the Mars-fixed x axis from the inertial x axis at time ``t_s``.

    Parameters
    ----------
    t_s : array_like
        Time from the frame epoch (s).
    omega_rad_s : float
        Mars rotation rate (rad/s).
    angle0_rad : float
        Prime-meridian angle at the epoch (rad); 0 in Withers' definition of the inertial frame.

    Returns
    -------
    ndarray
        ``angle0_rad + omega_rad_s * t_s`` (rad), Withers Eq. 2 with ``omega t``.
    """
    return angle0_rad + omega_rad_s * np.asarray(t_s, dtype=float)


def rot_z(vec, angle_rad):
    """Rotate vectors ``(..., 3)`` about +z by ``angle_rad`` (broadcast over the leading axes)."""
    vec = np.asarray(vec, dtype=float)
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    x, y, z = vec[..., 0], vec[..., 1], vec[..., 2]
    return np.stack(np.broadcast_arrays(c * x - s * y, s * x + c * y, z), axis=-1)


def fixed_to_inertial(vec_fixed, angle_rad):
    """Components of a vector in the inertial frame from its Mars-fixed components (Withers Eq. 2a-c).

    Parameters
    ----------
    vec_fixed : array_like, shape (..., 3)
        Vector in the Mars-fixed frame (any unit).
    angle_rad : array_like
        Frame angle from :func:`rotation_angle` (rad).
    """
    return rot_z(vec_fixed, angle_rad)


def inertial_to_fixed(vec_inertial, angle_rad):
    """Inverse of :func:`fixed_to_inertial`."""
    return rot_z(vec_inertial, -np.asarray(angle_rad, dtype=float))


def _omega_cross(omega_rad_s: float, r):
    r = np.asarray(r, dtype=float)
    return np.stack([-omega_rad_s * r[..., 1], omega_rad_s * r[..., 0], np.zeros_like(r[..., 0])], axis=-1)


def fixed_to_inertial_state(r_fixed_m, v_rel_m_s, angle_rad, omega_rad_s: float):
    """Position and Mars-relative velocity in the Mars-fixed frame -> inertial position and velocity.

    ``r_i = R r_f`` and ``v_i = R (v_rel + omega x r_f)`` with ``R = Rz(angle)`` (transport theorem).

    Parameters
    ----------
    r_fixed_m : array_like, shape (..., 3)
        Position in the Mars-fixed frame (m).
    v_rel_m_s : array_like, shape (..., 3)
        Velocity relative to the rotating planet, Mars-fixed components (m/s).
    angle_rad : array_like
        Frame angle (rad).
    omega_rad_s : float
        Rotation rate about +z (rad/s).

    Returns
    -------
    r_inertial_m, v_inertial_m_s : ndarray, shape (..., 3)
    """
    r_fixed_m = np.asarray(r_fixed_m, dtype=float)
    v_i_fixed = np.asarray(v_rel_m_s, dtype=float) + _omega_cross(omega_rad_s, r_fixed_m)
    return rot_z(r_fixed_m, angle_rad), rot_z(v_i_fixed, angle_rad)


def inertial_to_fixed_state(r_inertial_m, v_inertial_m_s, angle_rad, omega_rad_s: float):
    """Inverse of :func:`fixed_to_inertial_state`: returns Mars-fixed position and Mars-relative velocity."""
    r_f = inertial_to_fixed(r_inertial_m, angle_rad)
    v_f = inertial_to_fixed(v_inertial_m_s, angle_rad) - _omega_cross(omega_rad_s, r_f)
    return r_f, v_f


def spherical_to_cartesian(r_m, lat_rad, lon_rad):
    """(radius, planetocentric latitude, east longitude) -> Cartesian ``(..., 3)`` in the same frame."""
    r_m, lat_rad, lon_rad = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (r_m, lat_rad, lon_rad)))
    cl = np.cos(lat_rad)
    return np.stack([r_m * cl * np.cos(lon_rad), r_m * cl * np.sin(lon_rad), r_m * np.sin(lat_rad)], axis=-1)


def cartesian_to_spherical(xyz_m):
    """Cartesian ``(..., 3)`` -> (r, planetocentric latitude in [-pi/2, pi/2], east longitude in [0, 2 pi))."""
    xyz_m = np.asarray(xyz_m, dtype=float)
    x, y, z = xyz_m[..., 0], xyz_m[..., 1], xyz_m[..., 2]
    rho = np.hypot(x, y)
    return np.hypot(rho, z), np.arctan2(z, rho), np.mod(np.arctan2(y, x), 2.0 * np.pi)


def enu_basis(lat_rad, lon_rad):
    """Local east, north, up unit vectors at (lat, lon), each ``(..., 3)``, in the frame of (lat, lon)."""
    lat_rad, lon_rad = np.broadcast_arrays(np.asarray(lat_rad, dtype=float), np.asarray(lon_rad, dtype=float))
    sl, cl = np.sin(lat_rad), np.cos(lat_rad)
    so, co = np.sin(lon_rad), np.cos(lon_rad)
    east = np.stack([-so, co, np.zeros_like(so)], axis=-1)
    north = np.stack([-sl * co, -sl * so, cl], axis=-1)
    up = np.stack([cl * co, cl * so, sl], axis=-1)
    return east, north, up


def ned_basis(lat_rad, lon_rad):
    """Local north, east, down unit vectors at (lat, lon), each ``(..., 3)``."""
    east, north, up = enu_basis(lat_rad, lon_rad)
    return north, east, -up


def velocity_from_angles(speed_m_s, fpa_down_rad, azimuth_rad, lat_rad, lon_rad):
    """Velocity vector from speed, flight-path angle (positive down) and azimuth (clockwise from north).

    ``v = V [cos(gamma) sin(Az) e + cos(gamma) cos(Az) n - sin(gamma) u]``; this is Withers Eq. 15a-b / 16
    (``v_r = -V sin gamma``, ``v_colat = -V cos gamma cos Az``, ``v_lon = V cos gamma sin Az``) written with
    latitude instead of colatitude. The rotation term of Eq. 15c is added by :func:`fixed_to_inertial_state`.

    Returns
    -------
    ndarray, shape (..., 3)
        Velocity (m/s) in the frame of (lat, lon).
    """
    east, north, up = enu_basis(lat_rad, lon_rad)
    V = np.asarray(speed_m_s, dtype=float)[..., None]
    g = np.asarray(fpa_down_rad, dtype=float)[..., None]
    a = np.asarray(azimuth_rad, dtype=float)[..., None]
    return V * (np.cos(g) * (np.sin(a) * east + np.cos(a) * north) - np.sin(g) * up)


def angles_from_velocity(v_m_s, lat_rad, lon_rad):
    """Inverse of :func:`velocity_from_angles`.

    Returns
    -------
    speed_m_s, fpa_down_rad, azimuth_rad : ndarray
        Speed (m/s), flight-path angle positive below the horizontal (rad), azimuth clockwise from north in
        [0, 2 pi) (rad).
    """
    v_m_s = np.asarray(v_m_s, dtype=float)
    east, north, up = enu_basis(lat_rad, lon_rad)
    ve = np.sum(v_m_s * east, axis=-1)
    vn = np.sum(v_m_s * north, axis=-1)
    vu = np.sum(v_m_s * up, axis=-1)
    return np.sqrt(ve**2 + vn**2 + vu**2), np.arctan2(-vu, np.hypot(ve, vn)), np.mod(np.arctan2(ve, vn), 2 * np.pi)
