"""Tests of frame transformations (Withers et al. 2003 Sect. 2.3-2.4, Eq. 2, 15-16)."""

from __future__ import annotations

import numpy as np
import pytest

from edlpipe.science import frames as fr
from edlpipe.science.planet import OMEGA_MARS_RAD_S

RNG = np.random.default_rng(7)


def test_spherical_cartesian_roundtrip_and_ranges():
    r = RNG.uniform(1e6, 4e6, 100)
    lat = RNG.uniform(-np.pi / 2, np.pi / 2, 100)
    lon = RNG.uniform(0, 2 * np.pi, 100)
    xyz = fr.spherical_to_cartesian(r, lat, lon)
    assert xyz.shape == (100, 3)
    r2, lat2, lon2 = fr.cartesian_to_spherical(xyz)
    np.testing.assert_allclose(r2, r, rtol=1e-14)
    np.testing.assert_allclose(lat2, lat, atol=1e-13)
    np.testing.assert_allclose(np.angle(np.exp(1j * (lon2 - lon))), 0, atol=1e-13)
    assert lon2.min() >= 0 and lon2.max() < 2 * np.pi
    _, _, lon_w = fr.cartesian_to_spherical([1.0, -1.0, 0.0])
    assert np.rad2deg(lon_w) == pytest.approx(315.0)


def test_enu_and_ned_bases_are_right_handed_orthonormal():
    lat = RNG.uniform(-1.5, 1.5, 20)
    lon = RNG.uniform(0, 6.28, 20)
    e, n, u = fr.enu_basis(lat, lon)
    for a in (e, n, u):
        np.testing.assert_allclose(np.linalg.norm(a, axis=-1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(np.cross(e, n), u, atol=1e-15)
    np.testing.assert_allclose(u, fr.spherical_to_cartesian(1.0, lat, lon), atol=1e-15)
    nn, ee, d = fr.ned_basis(lat, lon)
    np.testing.assert_allclose(np.cross(nn, ee), d, atol=1e-15)
    # north points toward increasing latitude
    dlat = fr.spherical_to_cartesian(1.0, lat + 1e-6, lon) - fr.spherical_to_cartesian(1.0, lat, lon)
    np.testing.assert_allclose(dlat / 1e-6, n, atol=1e-6)


def test_withers_eq2_rotation():
    """Eq. 2a-c: x_inert = x_mom cos(wt) - y_mom sin(wt) -> the Mars-fixed x axis has inertial angle +wt."""
    t = 3600.0
    ang = fr.rotation_angle(t, OMEGA_MARS_RAD_S)
    x_fixed_in_inertial = fr.fixed_to_inertial([1.0, 0.0, 0.0], ang)
    np.testing.assert_allclose(x_fixed_in_inertial, [np.cos(ang), np.sin(ang), 0.0], atol=1e-15)
    v = RNG.normal(size=(10, 3))
    angs = RNG.uniform(0, 7, 10)
    np.testing.assert_allclose(fr.inertial_to_fixed(fr.fixed_to_inertial(v, angs), angs), v, atol=1e-14)


def test_state_transform_is_transport_theorem():
    """A point fixed on Mars (v_rel = 0) moves inertially with speed omega r cos(lat) toward east."""
    r, lat, lon = 3.4e6, np.deg2rad(20.0), np.deg2rad(300.0)
    rf = fr.spherical_to_cartesian(r, lat, lon)
    ri, vi = fr.fixed_to_inertial_state(rf, np.zeros(3), 0.0, OMEGA_MARS_RAD_S)
    e, _, _ = fr.enu_basis(lat, lon)
    np.testing.assert_allclose(vi, OMEGA_MARS_RAD_S * r * np.cos(lat) * e, atol=1e-12)
    # numerical derivative of the rotating point equals the transformed velocity
    dt = 1e-3
    rp = fr.fixed_to_inertial(rf, fr.rotation_angle(dt, OMEGA_MARS_RAD_S))
    rm = fr.fixed_to_inertial(rf, fr.rotation_angle(-dt, OMEGA_MARS_RAD_S))
    np.testing.assert_allclose((rp - rm) / (2 * dt), vi, rtol=1e-8)
    rf2, vrel2 = fr.inertial_to_fixed_state(ri, vi, 0.0, OMEGA_MARS_RAD_S)
    np.testing.assert_allclose(vrel2, 0.0, atol=1e-12)
    np.testing.assert_allclose(rf2, rf, rtol=1e-15)


def test_velocity_from_angles_matches_withers_eq15_components():
    """Eq. 15a-c: v_r = -V sin(g), v_colat = -V cos(g) cos(Az), v_lon = V cos(g) sin(Az) + w r sin(colat)."""
    V, g, az = 7444.7, np.deg2rad(16.85), np.deg2rad(255.41)
    r, lat, lon = 3597.2e3, np.deg2rad(23.0), np.deg2rad(343.67)
    v = fr.velocity_from_angles(V, g, az, lat, lon)
    e, n, u = fr.enu_basis(lat, lon)
    assert v @ u == pytest.approx(-V * np.sin(g), rel=1e-14)
    assert -(v @ n) == pytest.approx(-V * np.cos(g) * np.cos(az), rel=1e-14)  # colatitude direction = -north
    _, vi = fr.fixed_to_inertial_state(fr.spherical_to_cartesian(r, lat, lon), v, 0.0, OMEGA_MARS_RAD_S)
    colat = np.pi / 2 - lat
    assert vi @ e == pytest.approx(V * np.cos(g) * np.sin(az) + OMEGA_MARS_RAD_S * r * np.sin(colat), rel=1e-14)
    speed, g2, az2 = fr.angles_from_velocity(v, lat, lon)
    assert (speed, g2, az2) == pytest.approx((V, g, az), rel=1e-14)
