"""Parachute force balance and hydrostatic density (edlpipe.science.parachute; Christian Eq. 33-40).

Closure tests: Eq. 38/40 solved back through Eq. 35-37 must satisfy Eq. 39; the isothermal density against a
numerical integration of the hydrostatic equation; the sign and size of the deceleration term.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from edlpipe.science import parachute as pc

NOMINAL = dict(m=520.9, g=3.7245, vol=135.0, v=65.5, A_par=127.6, C_D_bs=1.33, A_bs=5.39, C_D_lan=1.072,
               A_lan=1.76)  # Christian Table 6 means


def test_force_balance_closure_eq39():
    rng = np.random.default_rng(7)
    rho = rng.uniform(0.010, 0.020, 50)
    a = rng.uniform(-0.5, 0.5, 50)
    cd = pc.cd_parachute(rho=rho, decel=a, **NOMINAL)
    n = NOMINAL
    f_d = pc.drag_force(rho, n["v"], cd, n["A_par"], n["C_D_bs"], n["A_bs"], n["C_D_lan"], n["A_lan"])
    f_b = rho * n["g"] * n["vol"]  # Eq. 36
    w = n["m"] * n["g"]  # Eq. 37
    np.testing.assert_allclose(f_d + f_b - w, n["m"] * a, rtol=0, atol=1e-9)


def test_deceleration_term_sign_and_size():
    rho = 0.0146
    qs = pc.cd_parachute(rho=rho, decel=0.0, **NOMINAL)
    wd = pc.cd_parachute(rho=rho, decel=0.240, **NOMINAL)
    assert wd > qs  # slowing descent (d2h/dt2 > 0) needs more drag than the weight
    assert wd - qs == pytest.approx(2 * 520.9 * 0.240 / (rho * 65.5 ** 2 * 127.6), rel=1e-12)


def test_isothermal_density_matches_hydrostatic_integration():
    p0, T, g, M = 676.0, 221.0, 3.7245, 43.49
    R = pc.R_UNIVERSAL_J_KMOL_K / M
    sol = solve_ivp(lambda h, p: -p / (R * T) * g, (0.0, 1000.0), [p0], rtol=1e-12, atol=1e-12)
    rho_num = sol.y[0, -1] / (R * T)
    assert pc.density_isothermal(p0, T, 1000.0, g, M) == pytest.approx(rho_num, rel=1e-9)
    assert pc.density_isothermal(p0, T, 0.0, g, M) == pytest.approx(p0 / (R * T), rel=1e-15)


def test_cd_estimates_vectorised_and_consistent():
    x = {"m_kg": np.full(3, 520.9), "g_m_s2": np.full(3, 3.7245), "A_bs_m2": np.full(3, 5.39),
         "A_lan_m2": np.full(3, 1.76), "A_par_m2": np.array([120.0, 127.6, 135.0]), "vol_m3": np.full(3, 135.0),
         "C_D_bs": np.full(3, 1.33), "C_D_lan": np.full(3, 1.072), "T_k": np.array([212.0, 221.0, 230.0]),
         "p_surface_pa": np.array([661.0, 676.0, 691.0]), "v_m_s": np.array([64.0, 65.5, 67.0])}
    out = pc.cd_estimates(x, h_eval_m=1000.0, decel_m_s2=0.24)
    for i in range(3):
        rho = pc.density_isothermal(x["p_surface_pa"][i], x["T_k"][i], 1000.0, 3.7245)
        assert out["rho_kg_m3"][i] == pytest.approx(rho, rel=1e-15)
        assert out["cd_quasi_steady"][i] == pytest.approx(
            pc.cd_parachute(rho=rho, **{**NOMINAL, "A_par": x["A_par_m2"][i], "v": x["v_m_s"][i]}), rel=1e-14)
    assert np.all(out["cd_with_deceleration"] > out["cd_quasi_steady"])
