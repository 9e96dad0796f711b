"""Pre-flight dispersed atmosphere, blending and flow angles (Karlgaard & Tynis 3.6, 5.2-5.3): analytic checks."""

from __future__ import annotations

import numpy as np
import pytest

from edlpipe.science import flow_angles as fa
from edlpipe.science import atmosphere_blend as ab
from edlpipe.science.atmosphere_blend import blend_ln_density, rank_members, top_down_pressure
from edlpipe.science.atmosphere_profile import R_UNIVERSAL_J_KMOL_K
from edlpipe.science.dispersed_atmosphere import DispersedAtmosphere, gauss_markov_draws


def _model(seed=3, n=400):
    h = np.arange(-5e3, 200e3 + 1, 500.0)
    T = 200.0 - 0.3e-3 * np.clip(h, 0, 100e3)
    return DispersedAtmosphere(h, T, np.full(h.size, 5.0), np.zeros(h.size), np.full(h.size, 3.7), 700.0, 0.0,
                               43.34, 1.33, sigma_T_k=np.full(h.size, 5.0), sigma_wind_m_s=np.full(h.size, 8.0),
                               sigma_p_fraction=0.02, corr_T_m=6e3, corr_wind_m=10e3, n_profiles=n, seed=seed)


def test_gauss_markov_draws_have_the_stated_correlation():
    h = np.arange(0.0, 100e3 + 1, 1e3)
    z = gauss_markov_draws(h, 6e3, 20000, np.random.default_rng(1))
    assert np.allclose(z.std(axis=0), 1.0, atol=0.03)
    for lag in (1, 3, 6, 12):
        d = lag * 1e3 / 6e3
        assert np.mean(z[:, 50] * z[:, 50 + lag]) == pytest.approx((1 + d) * np.exp(-d), abs=0.03)


def test_dispersed_profiles_are_deterministic_hydrostatic_and_dispersed_as_stated():
    a, b, c = _model(seed=3), _model(seed=3), _model(seed=4)
    assert np.array_equal(a.members_ln_rho, b.members_ln_rho)
    assert not np.array_equal(a.members_ln_rho, c.members_ln_rho)
    # every member: ideal gas and hydrostatic (d ln p / dh = -g M / (R T)) on the grid
    p = np.exp(a.members_ln_p)
    rho = np.exp(a.members_ln_rho)
    assert np.allclose(p / (rho * a.members_T_k), R_UNIVERSAL_J_KMOL_K / 43.34, rtol=1e-12)
    dlnp = np.diff(a.members_ln_p, axis=1) / 500.0
    f = 3.7 * 43.34 / (R_UNIVERSAL_J_KMOL_K * a.members_T_k)
    assert np.allclose(dlnp, -0.5 * (f[:, 1:] + f[:, :-1]), rtol=1e-9)
    assert np.std(a.members_T_k - a.nominal.T_k, axis=0).mean() == pytest.approx(5.0, rel=0.1)
    assert np.std(a.members_wind_east_m_s, axis=0).mean() == pytest.approx(8.0, rel=0.1)
    sel = [0, 7]
    assert np.allclose(a.members_density([1e3, 5e4], sel), a.members_density([1e3, 5e4])[sel])


def test_the_member_that_matches_the_band_is_chosen_and_blending_is_continuous():
    m = _model()
    h = np.linspace(90e3, 10e3, 800)
    j = 123
    ln_true = m.members_ln_density(h, [j])[0]
    band = (h <= 80e3) & (h >= 20e3)
    order, rms = rank_members(h[band], ln_true[band], m.members_ln_density)
    assert order[0] == j and rms[j] < 1e-4  # the resampling to the fit grid
    side = np.where(h > 80e3, 1, np.where(h < 20e3, -1, 0))
    # the reconstruction is the member times 1.05 in the band: anchoring carries the factor outside
    blended = blend_ln_density(h, (ln_true + np.log(1.05))[None, :], ln_true[None, :], side)[0]
    assert np.allclose(blended, ln_true + np.log(1.05))


def test_top_down_pressure_of_an_isothermal_layer_is_analytic():
    H, g, rho0, top = 8000.0, 3.7, 0.02, 200e3
    h = np.linspace(top, 0.0, 4001)
    rho = rho0 * np.exp(-h / H)
    p = top_down_pressure(h, rho[None, :], np.full(h.size, g), top, 0.0)[0]
    exact = rho0 * g * H * (np.exp(-h / H) - np.exp(-top / H))
    assert np.allclose(p, exact, rtol=2e-5)
    assert p[-1] == pytest.approx(rho0 * g * H, rel=2e-5)


def test_flow_angles_and_their_jacobians():
    rng = np.random.default_rng(2)
    v = np.column_stack([rng.uniform(100, 5000, 50), rng.normal(0, 80, 50), rng.normal(0, 80, 50)])
    a, b, at = fa.angles_from_body_velocity(v)
    assert np.allclose(np.tan(a), v[:, 2] / v[:, 0])
    assert np.allclose(np.sin(b), v[:, 1] / np.linalg.norm(v, axis=1))
    assert np.allclose(np.cos(at), v[:, 0] / np.linalg.norm(v, axis=1))
    J = fa.angle_jacobians(v)
    for k in range(3):
        dv = np.zeros(3)
        dv[k] = 1e-3
        num = [(x - y) / 2e-3 for x, y in zip(fa.angles_from_body_velocity(v + dv), fa.angles_from_body_velocity(v - dv))]
        for i in range(3):
            assert np.allclose(J[i][:, k], num[i], rtol=1e-5, atol=1e-12)


def test_dcm_ned_to_body_is_the_3_2_1_sequence():
    from scipy.spatial.transform import Rotation

    r, p, y = 0.3, -0.7, 2.1
    C = fa.dcm_ned_to_body(np.array(r), np.array(p), np.array(y))
    ref = Rotation.from_euler("ZYX", [y, p, r]).as_matrix().T  # body axes in NED, transposed: NED -> body
    assert np.allclose(C, ref)


def test_adb_inversion_recovers_the_angle_of_attack_from_the_acceleration_ratio():
    from edlpipe_phoenix.aero import phoenix_nominal

    aero = phoenix_nominal()
    alpha = np.radians(np.array([0.5, 1.0, 2.0, 3.5, 6.0, 9.0]))
    mach = np.array([25.0, 18.0, 10.0, 5.0, 3.0, 2.0])
    ca, cn = aero.coefficients(alpha, mach)

    def ratio(A, M):
        c_a, c_n = aero.coefficients(A, M)
        return c_n / c_a

    got, slope = fa.adb_total_alpha(cn / ca, mach, ratio, float(aero.alpha_nodes_rad.max()), n_grid=221)
    assert np.allclose(np.degrees(got), np.degrees(alpha), atol=0.02)
    assert np.all(slope > 0)
    # the direction of the normal acceleration splits alpha_total into alpha and beta
    a_b = np.column_stack([-np.ones(6), 0.3 * np.ones(6), -0.4 * np.ones(6)])
    al, be = fa.adb_angles(a_b, alpha)
    vb = np.column_stack([np.cos(alpha), -0.6 * np.sin(alpha), 0.8 * np.sin(alpha)])
    a_ref, b_ref, _ = fa.angles_from_body_velocity(vb)
    assert np.allclose(al, a_ref) and np.allclose(be, b_ref)


def test_adb_angle_sigmas_are_the_first_order_propagation():
    rng = np.random.default_rng(5)
    at = np.radians(rng.uniform(1.0, 8.0, 30))
    a_b = np.column_stack([-np.ones(30), rng.normal(0, 0.05, 30), rng.normal(0, 0.05, 30)])
    s_at, s_a = np.radians(0.2), 1e-3
    sa, sb = fa.adb_angle_sigmas(a_b, at, s_at, s_a)
    # central differences in alpha_total and in the direction of the normal acceleration
    n = np.hypot(a_b[:, 1], a_b[:, 2])
    phi = np.arctan2(-a_b[:, 2], -a_b[:, 1])

    def angles(at_, phi_):
        ab = np.column_stack([-np.ones(30), -n * np.cos(phi_), -n * np.sin(phi_)])
        return fa.adb_angles(ab, at_)

    h = 1e-6
    d_at = [(x - y) / (2 * h) for x, y in zip(angles(at + h, phi), angles(at - h, phi))]
    d_phi = [(x - y) / (2 * h) for x, y in zip(angles(at, phi + h), angles(at, phi - h))]
    for got, i in ((sa, 0), (sb, 1)):
        assert np.allclose(got, np.hypot(d_at[i] * s_at, d_phi[i] * s_a / n), rtol=1e-5)


def test_local_linear_smoothing_keeps_lines_and_long_waves_and_averages_noise():
    h = np.linspace(14.4e3, 86.6e3, 3000)  # 24 m spacing: ~41 samples per 1 km window
    line = -h / 7000.0 + 3.0
    assert np.allclose(ab.local_linear_smooth(h, line, 1000.0), line, atol=1e-10)  # also at both (one-sided) ends
    wave = 0.02 * np.sin(2 * np.pi * h / 10e3)  # lambda = 10 windows: attenuated by ~sinc(0.1) = 1.6 %
    assert np.max(np.abs(ab.local_linear_smooth(h, line + wave, 1000.0) - line - wave)) < 0.02 * 0.025
    noise = np.random.default_rng(1).standard_normal((200, h.size))
    inner = (h > 16e3) & (h < 85e3)
    sm = ab.local_linear_smooth(h[::-1], noise[:, ::-1], 1000.0)[:, ::-1]  # any sample order
    assert np.std(sm[:, inner]) == pytest.approx(1 / np.sqrt(1000.0 / (h[1] - h[0])), rel=0.05)


def test_conditional_prediction_is_the_gaussian_conditional_of_the_ensemble():
    # x = 2 f1 - f2 + e (sd 0.5), f ~ N(0, I): given y = f + noise (cov R), E[x | y] and its sd are analytic
    rng = np.random.default_rng(3)
    F = rng.standard_normal((200000, 2))
    X = (2 * F[:, 0] - F[:, 1] + 0.5 * rng.standard_normal(F.shape[0]))[:, None]
    R = np.diag([0.25, 1.0])
    y = np.array([1.0, -0.5])
    x_hat, sd = ab.conditional_prediction(F, X, y, R)
    b = np.array([2.0, -1.0])
    G = b @ np.linalg.inv(np.eye(2) + R)
    assert x_hat[0] == pytest.approx(G @ y, abs=0.02)
    assert sd[0] == pytest.approx(np.sqrt(b @ b + 0.25 - G @ b), rel=0.01)
    order, dist = ab.predictive_choice([0, 1, 2], np.array([[3.0, 0.0], [1.0, 9.0], [0.0, 0.0]]),
                                       np.zeros(2), np.ones(2), groups=[0, 1])
    assert list(order) == [2, 0, 1] and np.allclose(dist, [0.0, 9.0, 82.0])


def test_monte_carlo_accelerometer_noise_has_the_low_pass_copys_correlation():
    """The Monte Carlo noise rows of method atmosphere_relative against white noise through the pipeline's own
    zero-phase Butterworth (scipy.signal.sosfiltfilt, order 2, 5 Hz at 200 Hz), sampled at the 20 Hz epochs."""
    from scipy import signal

    from edlpipe.adapters.atmosphere_relative import _noise_rows

    t = np.arange(0.0, 60.0, 0.05)
    band = (t > 5.0) & (t < 55.0)
    meta = {"lowpass_order": 2, "lowpass_cutoff_hz": 5.0, "lowpass_fs_hz": 200.0}
    rows = _noise_rows(np.random.default_rng(4), t, band, 400, meta)
    assert np.all(rows[:, ~band] == 0.0)
    r = rows[:, band]
    sos = signal.butter(2, 5.0, fs=200.0, output="sos")
    ref = signal.sosfiltfilt(sos, np.random.default_rng(5).standard_normal((50, 20000)), axis=1)[:, 1000:-1000:10]
    ref /= ref.std()
    assert r.std() == pytest.approx(1.0, rel=0.03)
    for lag in (1, 2, 3):
        expected = np.mean(ref[:, lag:] * ref[:, :-lag])
        assert np.mean(r[:, lag:] * r[:, :-lag]) == pytest.approx(expected, abs=0.03)
    assert np.mean(ref[:, 1:] * ref[:, :-1]) > 0.3  # the correlation the independent model missed
    white = _noise_rows(np.random.default_rng(4), t, band, 400, {})
    assert abs(np.mean(white[:, band][:, 1:] * white[:, band][:, :-1])) < 0.02


def test_temperature_blend_below_is_hydrostatic_continuous_and_releases_the_offset():
    """Below the band (atmosphere_blend.temperature_blend_below): an isothermal member with the band bottom's own
    temperature gives the analytic exponential profile; with an offset at the band bottom, T, p and rho are
    continuous there and T is the member's own below the release altitude."""
    from edlpipe.science.atmosphere_blend import temperature_blend_below

    M, R, g = 43.34, 8314.46261815324, 3.71
    grid = np.arange(14400.0, -2700.0, -50.0)
    z = np.array([14400.0, 10000.0, 5000.0, 0.0, -2640.0])
    T_m = np.full((2, grid.size), 200.0)
    rho, p, T = temperature_blend_below(z, grid, T_m, np.array([200.0, 212.0]), np.array([150.0, 150.0]), 9000.0,
                                        np.full(grid.size, g), M)
    H = R * 200.0 / (M * g)
    np.testing.assert_allclose(p[0], 150.0 * np.exp((14400.0 - z) / H), rtol=1e-9)
    np.testing.assert_allclose(T[0], 200.0)
    np.testing.assert_allclose(rho[0], M * p[0] / (R * 200.0), rtol=1e-12)
    # offset 12 K at the band bottom: continuous there, released linearly to 0 at 9 km
    assert T[1, 0] == pytest.approx(212.0) and p[1, 0] == pytest.approx(150.0)
    assert T[1, 1] == pytest.approx(200.0 + 12.0 * (10000.0 - 9000.0) / (14400.0 - 9000.0))
    np.testing.assert_allclose(T[1, 2:], 200.0)
    assert np.all(np.diff(p[1]) > 0)  # pressure grows downward
