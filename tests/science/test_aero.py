"""edlpipe.science.aero: scattered-table interpolation, clamping, symmetry, rarefied bridge, Knudsen number."""

import numpy as np
import pytest

from edlpipe.science.aero import AeroTable, bridge_weight, knudsen_number, mean_free_path_m

K_BOLTZMANN_J_K = 1.380649e-23
R_GAS_J_MOL_K = 8.314462618


def _plane_table(scattered=True):
    """Table of C_A = 1.6 + 0.01 M - 0.5 alpha, C_N = 0.2 alpha + 0.001 M alpha: linear in M at fixed alpha."""
    rows = []
    machs = {0.0: [2, 10, 30], 0.1: [5, 20, 40], 0.2: [2, 12, 25, 40]} if scattered else {
        a: [2, 10, 20, 40] for a in (0.0, 0.1, 0.2)}
    for a, ms in machs.items():
        for m in ms:
            rows.append((a, m, 1.6 + 0.01 * m - 0.5 * a, 0.2 * a + 0.001 * m * a))
    return np.array(rows)


def test_linear_mode_reproduces_function_linear_in_mach_and_alpha():
    r = _plane_table(scattered=False)
    tab = AeroTable(r[:, 0], r[:, 1], r[:, 2], r[:, 3], mach_interp="linear")
    a = np.array([0.03, 0.15, 0.2]); m = np.array([3.0, 17.0, 39.0])
    ca, cn = tab.coefficients(a, m)
    assert np.allclose(ca, 1.6 + 0.01 * m - 0.5 * a, atol=1e-14)
    # C_N is bilinear in (alpha, M): exactly reproduced by linear-in-M then linear-in-alpha.
    assert np.allclose(cn, 0.2 * a + 0.001 * m * a, atol=1e-14)


def test_pchip_reproduces_linear_data_and_nodes_of_scattered_table():
    r = _plane_table(scattered=True)
    tab = AeroTable(r[:, 0], r[:, 1], r[:, 2], r[:, 3])
    ca, cn = tab.coefficients(r[:, 0], r[:, 1])
    assert np.allclose(ca, r[:, 2], atol=1e-14) and np.allclose(cn, r[:, 3], atol=1e-14)
    # PCHIP reproduces data linear in M exactly inside each alpha's Mach range.
    ca, _ = tab.coefficients(0.1, np.array([6.0, 33.0]))
    assert np.allclose(ca, 1.6 + 0.01 * np.array([6.0, 33.0]) - 0.05, atol=1e-14)


def test_mach_clamped_per_alpha():
    r = _plane_table(scattered=True)
    tab = AeroTable(r[:, 0], r[:, 1], r[:, 2], r[:, 3])
    ca_hi, _ = tab.coefficients(0.0, 39.0)  # alpha = 0 rows stop at Mach 30
    assert ca_hi == pytest.approx(1.6 + 0.01 * 30)
    ca_lo, _ = tab.coefficients(0.1, 1.0)  # alpha = 0.1 rows start at Mach 5
    assert ca_lo == pytest.approx(1.6 + 0.05 - 0.05)


def test_alpha_symmetry_and_clamp():
    r = _plane_table(scattered=False)
    tab = AeroTable(r[:, 0], r[:, 1], r[:, 2], r[:, 3])
    ca_p, cn_p = tab.coefficients(0.13, 15.0)
    ca_m, cn_m = tab.coefficients(-0.13, 15.0)
    assert ca_m == pytest.approx(ca_p) and cn_m == pytest.approx(-cn_p)
    assert tab.coefficients(0.5, 15.0)[0] == pytest.approx(tab.coefficients(0.2, 15.0)[0])


def test_pchip_no_overshoot_on_pathfinder_table():
    from edlpipe_pathfinder.aero import load_table4, pathfinder_table4
    t = load_table4()
    tab = pathfinder_table4()
    for a in (2, 5):
        rows = t[t.alpha_deg == a].sort_values("mach")
        m = rows.mach.to_numpy(); y = rows.C_A.to_numpy()
        for i in range(m.size - 1):
            mm = np.linspace(m[i], m[i + 1], 50)
            ca, _ = tab.coefficients(np.radians(a), mm)
            assert ca.min() >= min(y[i], y[i + 1]) - 1e-12 and ca.max() <= max(y[i], y[i + 1]) + 1e-12


def test_broadcasting_shapes():
    r = _plane_table()
    tab = AeroTable(r[:, 0], r[:, 1], r[:, 2], r[:, 3])
    ca, cn = tab.coefficients(np.linspace(0, 0.2, 5)[None, :], np.linspace(2, 40, 7)[:, None])
    assert ca.shape == cn.shape == (7, 5)


@pytest.mark.parametrize("kn, w", [(1e-5, 0.0), (1e-3, 0.0), (1e-1, 0.5), (10.0, 1.0), (1e3, 1.0),
                                   (1.0, np.sin(np.pi * 3 / 8) ** 2), (1e-2, np.sin(np.pi / 8) ** 2)])
def test_bridge_weight_closed_form(kn, w):
    # w = sin^2(pi (3/8 + log10(Kn)/8)) between Kn 1e-3 and 10.
    assert bridge_weight(kn) == pytest.approx(w, abs=1e-14)


def test_bridge_limits_and_ratio_preserved():
    r = _plane_table()
    tab = AeroTable(r[:, 0], r[:, 1], r[:, 2], r[:, 3], ca_free_molecular=2.0)
    ca0, cn0 = tab.coefficients(0.1, 20.0)
    ca_fm, cn_fm = tab.coefficients(0.1, 20.0, knudsen=100.0)
    ca_mid, cn_mid = tab.coefficients(0.1, 20.0, knudsen=0.1)
    assert ca_fm == pytest.approx(2.0)
    assert ca_mid == pytest.approx(0.5 * (ca0 + 2.0))
    assert cn_fm / ca_fm == pytest.approx(cn0 / ca0) and cn_mid / ca_mid == pytest.approx(cn0 / ca0)


def test_mean_free_path_matches_kinetic_theory_pressure_form():
    # lambda = k T / (sqrt(2) pi d^2 p) with p = rho R T / M must equal the density form for any T.
    rho, T, M, d = 2.0e-7, 150.0, 44.0095e-3, 4.6e-10
    p = rho * R_GAS_J_MOL_K * T / M
    lam_p = K_BOLTZMANN_J_K * T / (np.sqrt(2) * np.pi * d**2 * p)
    assert mean_free_path_m(rho, M, d) == pytest.approx(lam_p, rel=1e-8)
    assert knudsen_number(rho, 2.65, M, d) == pytest.approx(lam_p / 2.65, rel=1e-8)


def test_knudsen_scales_inversely_with_density():
    kn = knudsen_number(np.array([1e-8, 1e-6]), 2.65)
    assert kn[0] / kn[1] == pytest.approx(100.0)
