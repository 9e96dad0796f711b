"""The parachute-phase ln-density shape (edlpipe.science.parachute_density) on analytic atmospheres.

A parachute system descends through an isothermal or a linear-lapse atmosphere, drifting with a horizontal wind; its
sensed specific force is the drag of a parachute whose drag coefficient is ``k`` times the nominal one. The shape
observation must give ln rho + ln k exactly (the wind does not enter: the air velocity comes from the drag
direction), the scale height / temperature must come out of its slope whatever ``k``, and the profiled misfit must
pick the right temperature among candidate profiles for any ``k``.
"""

import numpy as np
import pytest

from edlpipe.science import atmosphere_blend as ab
from edlpipe.science import parachute_density as pdn

R_GAS = 8314.46  # J/(kmol K)
M_CO2 = 43.34
G = 3.71


def isothermal(z, T=210.0, rho0=0.015):
    return rho0 * np.exp(-z * M_CO2 * G / (R_GAS * T))


def linear_lapse(z, T0=230.0, lapse=2.5e-3, rho0=0.015):
    """rho(z) of T = T0 - lapse z in hydrostatic balance: rho ~ (T / T0)^(g M / (R lapse) - 1)."""
    T = T0 - lapse * z
    return rho0 * (T / T0) ** (G * M_CO2 / (R_GAS * lapse) - 1.0), T


def descent(rho, z, k, *, wind=(8.0, -3.0), v_down=60.0, mass=510.0, area=70.0):
    """Sensed force and planet-relative velocity of a system drifting with the wind (air velocity vertical plus a
    small horizontal part) whose drag is k * rho V^2 area / 2."""
    n = z.size
    v_air = np.stack([np.full(n, 2.0), np.full(n, -1.0), np.full(n, v_down)], axis=-1)  # NED, 2.2 m/s sideways
    V = np.linalg.norm(v_air, axis=-1)
    D = k * 0.5 * rho * V**2 * area / mass
    f = -D[:, None] * v_air / V[:, None]
    v_ned = v_air + np.array([wind[1], wind[0], 0.0])[None, :]
    return f, v_ned, v_air


def test_air_velocity_from_drag_removes_the_wind():
    z = np.linspace(0.0, 8000.0, 50)
    f, v_ned, v_air = descent(isothermal(z), z, 1.0, wind=(15.0, -7.0))
    est, tan_theta = pdn.air_velocity_from_drag(f, v_ned)
    np.testing.assert_allclose(est, v_air, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(tan_theta, np.hypot(2.0, 1.0) / 60.0, rtol=1e-12)


@pytest.mark.parametrize("k", [0.8, 1.0, 1.25])
def test_isothermal_scale_height_recovered_and_k_cancels(k):
    z = np.linspace(-1500.0, 9000.0, 400)
    rho = isothermal(z, T=210.0)
    f, v_ned, _ = descent(rho, z, k)
    v_air, _ = pdn.air_velocity_from_drag(f, v_ned)
    y = pdn.ln_density_shape(f, v_air, 510.0, np.full(z.size, 70.0))
    np.testing.assert_allclose(y - np.log(rho), np.log(k), atol=1e-12)  # a constant: ln k
    slope = np.polyfit(z, y, 1)[0]
    T = -M_CO2 * G / (R_GAS * slope)
    assert T == pytest.approx(210.0, abs=1e-6)


@pytest.mark.parametrize("k", [0.85, 1.1])
def test_linear_lapse_profile_chosen_among_candidates_whatever_k(k):
    z = np.linspace(-1500.0, 9000.0, 600)
    rho, _ = linear_lapse(z, T0=232.0, lapse=2.5e-3)
    f, v_ned, _ = descent(rho, z, k)
    v_air, _ = pdn.air_velocity_from_drag(f, v_ned)
    y = pdn.ln_density_shape(f, v_air, 510.0, np.full(z.size, 70.0))
    h, yb, cnt = ab.binned_profile(z, y, 250.0)
    assert cnt.sum() == z.size and np.all(np.diff(h) > 0)
    # candidates: surface temperatures 220-244 K (and other densities: the level is free), lapse 2.5 K/km
    T0s = np.arange(220.0, 244.5, 1.0)
    members = np.stack([np.log(linear_lapse(h, T0=T0, lapse=2.5e-3, rho0=0.012 + 0.0002 * i)[0])
                        for i, T0 in enumerate(T0s)])
    sigma = np.full(h.size, 0.002)
    J, beta = pdn.profiled_misfit(yb, sigma, members, np.ones((h.size, 1)), [np.inf])
    best = int(np.argmin(J))
    assert T0s[best] == 232.0
    assert J[best] < 1e-3 * h.size  # binning a smooth profile: tiny residual
    rho0_best = 0.012 + 0.0002 * best
    assert beta[best, 0] == pytest.approx(np.log(k) + np.log(0.015 / rho0_best), abs=1e-3)
    # a prior on ln k centred on 0 penalises the same member by about (ln k_hat / prior)^2
    J2, _ = pdn.profiled_misfit(yb, sigma, members, np.ones((h.size, 1)), [0.1])
    assert J2[best] == pytest.approx(J[best] + (beta[best, 0] / 0.1) ** 2, rel=0.02)
    # the same with a full covariance: a diagonal one gives the same misfit
    J3, _ = pdn.profiled_misfit(yb, np.diag(sigma**2), members, np.ones((h.size, 1)), [np.inf])
    np.testing.assert_allclose(J3, J, rtol=1e-9)


def test_a_mach_slope_nuisance_absorbs_a_drag_shape_error_within_its_prior():
    h = np.linspace(0.0, 9000.0, 37)
    truth = np.log(isothermal(h))
    mach = 0.23 + 0.3 * h / 9000.0  # Mach falls with height under the parachute: nearly linear in altitude
    obs = truth + 0.05 + 0.04 * (mach - mach.mean())  # ln k and a C_D Mach-slope error of 0.04 per unit Mach
    members = np.stack([truth, np.log(isothermal(h, T=200.0))])
    X = np.stack([np.ones_like(h), mach - mach.mean()], axis=1)
    sig = np.full(h.size, 0.003)
    J, beta = pdn.profiled_misfit(obs, sig, members, X, [np.inf, 0.05])
    assert J[0] < J[1] / 5  # the right temperature wins with a prior of 0.05 / Mach
    assert beta[0, 0] == pytest.approx(0.05, abs=1e-3) and 0.02 < beta[0, 1] <= 0.04
    # ... but a loose prior (1 per Mach) makes the slope degenerate with a 10 K temperature change: a shape that is
    # linear in altitude cannot tell a drag-curve slope from a scale height
    J_loose, _ = pdn.profiled_misfit(obs, sig, members, X, [np.inf, 1.0])
    assert J_loose[1] < 1e-2 * h.size


def test_covariance_terms():
    h = np.array([0.0, 250.0, 5000.0])
    one = np.ones(3)
    C = pdn.ln_density_covariance(4.0 * one, 60.0 * one, 59.0 * one, 0.2 * one, np.array([100, 100, 25]), h,
                                  accel_sigma_m_s2=0.004, direction_sigma_rad=0.01, vertical_wind_sigma_m_s=0.3,
                                  vertical_wind_correlation_m=1000.0)
    a2 = (2 * 0.3 / 60.0) ** 2
    white = (0.004 / 4.0) ** 2 / np.array([100, 100, 25]) + (2 * 0.2 * 0.01) ** 2
    np.testing.assert_allclose(np.diag(C), white + a2, rtol=1e-12)
    assert C[0, 1] == pytest.approx(a2 * np.exp(-0.25), rel=1e-12)
    assert C[0, 2] == pytest.approx(a2 * np.exp(-5.0), rel=1e-12)
    np.testing.assert_allclose(C, C.T)
    with pytest.raises(ValueError):
        pdn.profiled_misfit(np.zeros(3), np.ones(3), np.zeros((1, 3)), np.ones((3, 1)), [0.0])


def test_correlated_errors_weigh_less_than_independent_ones():
    """The same residual (a slow wiggle) costs less chi-square when the errors are correlated over its scale."""
    h = np.arange(0.0, 10000.0, 250.0)
    obs = 0.01 * np.sin(2 * np.pi * h / 8000.0)
    members = np.zeros((1, h.size))
    white = np.full(h.size, 0.01)
    C = np.diag(np.full(h.size, 1e-6)) + 1e-4 * np.exp(-np.abs(h[:, None] - h[None, :]) / 3000.0)
    J_ind, _ = pdn.profiled_misfit(obs, white, members, np.ones((h.size, 1)), [np.inf])
    J_cor, _ = pdn.profiled_misfit(obs, C, members, np.ones((h.size, 1)), [np.inf])
    assert J_cor[0] < J_ind[0]
