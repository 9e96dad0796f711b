"""Tests of the 3-DOF equations of motion (Christian, Verges & Braun Eq. 1-10) and their Jacobian."""

from __future__ import annotations

import numpy as np
import pytest

from edlpipe.science import dynamics3dof as d3
from edlpipe.science.frames import cartesian_to_spherical
from edlpipe.science.planet import GM_MARS_GMM1_M3_S2, OMEGA_MARS_RAD_S

GM = GM_MARS_GMM1_M3_S2
W = OMEGA_MARS_RAD_S

RNG = np.random.default_rng(20070918)


def _random_states(n):
    return np.array([
        RNG.uniform(3.39e6, 3.60e6, n),  # r
        RNG.uniform(0, 2 * np.pi, n),  # theta
        RNG.uniform(-1.2, 1.2, n),  # phi
        RNG.uniform(300.0, 7500.0, n),  # V
        RNG.uniform(-1.0, 1.3, n),  # gamma (positive down)
        RNG.uniform(0, 2 * np.pi, n),  # psi
    ])


def _rotating_frame_xdot(X, D, L, bank, omega):
    """Independent X_dot: Cartesian acceleration in the rotating frame, mapped through the state definition.

    dv/dt = a_aero + g - 2 w x v - w x (w x r) (central gravity); X_dot = dF/d(r, v) . (v, a) by central
    differences of F = cartesian_to_state (with omega = 0 the frames coincide, so F is the pure geometry).
    """
    r_f, v_f = d3.state_to_cartesian(X, 0.0)
    r = np.linalg.norm(r_f, axis=-1, keepdims=True)
    vhat = v_f / np.linalg.norm(v_f, axis=-1, keepdims=True)
    up = r_f / r
    # lift: sigma = 0 -> in the vertical plane, perpendicular to v, on the "up" side; +sigma toward +psi
    l_up = up - np.sum(up * vhat, axis=-1, keepdims=True) * vhat
    l_up /= np.linalg.norm(l_up, axis=-1, keepdims=True)
    l_side = np.cross(l_up, vhat)  # toward increasing heading psi (left of the velocity, seen from above)
    w = np.array([0.0, 0.0, omega])
    a = (-D[:, None] * vhat + L[:, None] * (np.cos(bank)[:, None] * l_up + np.sin(bank)[:, None] * l_side)
         - GM * r_f / r**3 - 2 * np.cross(w, v_f) - np.cross(w, np.cross(w, r_f)))
    eps = 1e-3
    Xp = d3.cartesian_to_state(r_f + eps * v_f, v_f + eps * a, 0.0)
    Xm = d3.cartesian_to_state(r_f - eps * v_f, v_f - eps * a, 0.0)
    dX = Xp - Xm
    dX[d3.THETA] = np.angle(np.exp(1j * dX[d3.THETA]))
    dX[d3.PSI] = np.angle(np.exp(1j * dX[d3.PSI]))
    return dX / (2 * eps)


@pytest.mark.parametrize("omega", [0.0, W, 50 * W])
def test_eom_matches_rotating_frame_newton(omega):
    """Eq. 1-6 (Eq. 5 corrected) equal Newton's law in the rotating frame, incl. Coriolis and centrifugal terms.

    The exaggerated rotation rate (50 w) makes any wrong rotation term visible above the finite-difference error.
    """
    X = _random_states(200)
    D = RNG.uniform(0, 150, 200)
    L = RNG.uniform(0, 30, 200)
    bank = RNG.uniform(-np.pi, np.pi, 200)
    g = GM / X[0] ** 2
    xdot = d3.eom(X, D, L, bank, g, omega)
    ref = _rotating_frame_xdot(X, D, L, bank, omega)
    scale = np.abs(ref).max(axis=1, keepdims=True)
    np.testing.assert_allclose(xdot / scale, ref / scale, atol=1e-7)


def test_eom_paper_eq5_typo_would_fail():
    """The printed Eq. 5 (with the stray centrifugal term) disagrees with Newton's law: the check can fail."""
    X = _random_states(50)
    z = np.zeros(50)
    g = GM / X[0] ** 2
    omega = 50 * W
    ref = _rotating_frame_xdot(X, z, z, z, omega)
    r, _, phi, v, gam, psi = X
    stray = omega**2 * r * np.cos(phi) * (np.cos(gam) * np.cos(phi) - np.sin(gam) * np.sin(phi) * np.sin(psi)) / v
    printed = d3.eom(X, z, z, z, g, omega)[d3.GAMMA] - stray
    assert np.max(np.abs(printed - ref[d3.GAMMA])) > 1e3 * np.max(np.abs(d3.eom(X, z, z, z, g, omega)[d3.GAMMA]
                                                                         - ref[d3.GAMMA]))


def test_eom_scalar_and_column_shapes():
    X = _random_states(5)
    g = GM / X[0] ** 2
    cols = d3.eom(X, 10.0, 1.0, 0.3, g, W)
    assert cols.shape == (6, 5)
    one = d3.eom(X[:, 2], 10.0, 1.0, 0.3, g[2], W)
    assert one.shape == (6,)
    np.testing.assert_allclose(one, cols[:, 2], rtol=1e-14)


@pytest.mark.parametrize("omega", [0.0, W])
def test_jacobian_matches_finite_differences(omega):
    """Analytic d(X_dot)/dX equals central differences of eom with a density- and speed-dependent drag/lift."""
    n = 40
    X = _random_states(n)
    bank = RNG.uniform(-np.pi, np.pi, n)
    H, rho0, k, lod = 11.1e3, 0.0176, 2.5e-3, 0.2  # exponential atmosphere, D = k rho V^2, L = lod D

    def forces(X):
        r, v = X[0], X[3]
        rho = rho0 * np.exp(-(r - 3.3897e6) / H)
        D = k * rho * v * v
        return D, lod * D, GM / r**2

    D, L, g = forces(X)
    A = d3.jacobian(X, D, L, bank, g, omega, dD_dr=-D / H, dD_dV=2 * D / X[3], dL_dr=-L / H, dL_dV=2 * L / X[3],
                    dg_dr=-2 * g / X[0])
    assert A.shape == (6, 6, n)
    steps = np.array([10.0, 1e-5, 1e-5, 1e-2, 1e-5, 1e-5])
    for j in range(6):
        Xp, Xm = X.copy(), X.copy()
        Xp[j] += steps[j]
        Xm[j] -= steps[j]
        fp = d3.eom(Xp, *forces(Xp)[:2], bank, forces(Xp)[2], omega)
        fm = d3.eom(Xm, *forces(Xm)[:2], bank, forces(Xm)[2], omega)
        fd = (fp - fm) / (2 * steps[j])
        scale = np.maximum(np.abs(fd), np.abs(A[:, j])).max(axis=1, keepdims=True) + 1e-30
        np.testing.assert_allclose(A[:, j] / scale, fd / scale, atol=2e-6, err_msg=f"column {d3.STATE_NAMES[j]}")


def test_jacobian_default_gravity_gradient_is_inverse_square():
    X = _random_states(3)
    g = GM / X[0] ** 2
    A = d3.jacobian(X, 0.0, 0.0, 0.0, g, 0.0)
    B = d3.jacobian(X, 0.0, 0.0, 0.0, g, 0.0, dg_dr=-2 * GM / X[0] ** 3)
    np.testing.assert_allclose(A, B, rtol=1e-13, atol=0)


@pytest.mark.parametrize("az_deg, psi_deg", [(0.0, 90.0), (90.0, 0.0), (180.0, 270.0), (270.0, 180.0),
                                             (253.1481, 196.8519)])
def test_azimuth_heading_eq10(az_deg, psi_deg):
    """Christian Eq. 10: psi = 90 + (360 - Az), wrapped to [0, 360)."""
    assert np.rad2deg(d3.azimuth_to_heading(np.deg2rad(az_deg))) == pytest.approx(psi_deg, abs=1e-10)
    assert np.rad2deg(d3.heading_to_azimuth(np.deg2rad(psi_deg))) == pytest.approx(az_deg, abs=1e-10)


def test_inertial_relative_roundtrip_and_cartesian_agreement():
    """Eq. 7-9 and their inverse agree with subtracting omega x r from the Cartesian inertial velocity."""
    X = _random_states(100)
    X[d3.GAMMA] = RNG.uniform(-0.5, 1.2, 100)
    r, theta, phi, v, gam, psi = X
    Vi, gi, pi_ = d3.relative_to_inertial(r, phi, v, gam, psi, W)
    back = d3.inertial_to_relative(r, phi, Vi, gi, pi_, W)
    np.testing.assert_allclose(back[0], v, rtol=1e-13)
    np.testing.assert_allclose(back[1], gam, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (back[2] - psi))), 0, atol=1e-12)
    # independent: Cartesian inertial velocity at t = 0 from the relative state
    _, v_i = d3.state_to_cartesian(X, W)
    np.testing.assert_allclose(np.linalg.norm(v_i, axis=-1), Vi, rtol=1e-13)
    Xi = d3.cartesian_to_state(*d3.state_to_cartesian(X, W), 0.0)  # omega = 0: inertial angles
    np.testing.assert_allclose(Xi[d3.GAMMA], gi, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (Xi[d3.PSI] - pi_))), 0, atol=1e-12)


@pytest.mark.parametrize("t_s", [0.0, -38.202, 1000.0])
def test_state_cartesian_roundtrip(t_s):
    X = _random_states(50)
    X[d3.GAMMA] = RNG.uniform(-1.0, 1.0, 50)
    r_i, v_i = d3.state_to_cartesian(X, W, t_s=t_s, angle0_rad=0.3)
    back = d3.cartesian_to_state(r_i, v_i, W, t_s=t_s, angle0_rad=0.3)
    for k in range(6):
        diff = back[k] - X[k]
        if k in (d3.THETA, d3.PSI):
            diff = np.angle(np.exp(1j * diff))
        np.testing.assert_allclose(diff, 0, atol=1e-9 * (X[0].max() if k in (d3.R,) else 1))
    # the inertial longitude is the fixed longitude advanced by omega t + angle0
    _, _, lon_i = cartesian_to_spherical(r_i)
    np.testing.assert_allclose(np.angle(np.exp(1j * (lon_i - X[d3.THETA] - W * t_s - 0.3))), 0, atol=1e-12)
