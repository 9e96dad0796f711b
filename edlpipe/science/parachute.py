"""Parachute drag coefficient from the terminal-descent force balance (Christian, Verges & Braun, Sec. VI).

Model (Eq. 33-40): vertical descent of a non-gliding parachute + backshell + lander at height ``h`` above ground,

    F_D + F_B - W = m d2h/dt2                                   (Eq. 33 / 39)
    F_D = 1/2 rho v^2 (C_D,par A_par + C_D,bs A_bs + C_D,lan A_lan)   (Eq. 35)
    F_B = rho g Vol  (buoyancy of the inflated canopy volume)   (Eq. 36)
    W   = m g                                                   (Eq. 37)

so that (Eq. 40; Eq. 38 is the quasi-steady special case d2h/dt2 = 0)

    C_D,par = 2 (m d2h/dt2 + m g - rho g Vol) / (rho v^2 A_par) - (C_D,bs A_bs + C_D,lan A_lan) / A_par.

Sign of the deceleration term: with ``h`` positive up, ``v = -dh/dt`` (Eq. 34) and the descent slowing down, dh/dt
is negative and rising toward zero, so d2h/dt2 > 0 (0.240 m/s^2 for Pathfinder at 1,000 m, Eq. 41); by Eq. 39 the
net upward force is then positive and the drag needed is LARGER than the weight, so the term adds to C_D.

Density at the evaluation height: isothermal hydrostatic atmosphere with the sampled surface pressure p_s and
temperature T (the temperature is taken constant over the lowest km),

    rho(h) = p_s / (R T) * exp(-g h / (R T)),   R = R_u / M.

Gas constant: R_u = 8314.34 J/(kmol K) (Christian Sec. IV). Mean molecular mass M = 43.49 kg/kmol, the
lower-atmosphere value of Withers et al. (2003, Sec. 5) -- the paper cited as Ref. 18 for the parachute inputs;
this reproduces Tables 7-8 (quasi-steady 0.4108, with deceleration 0.4419: see docs/parachute_mc.md). Christian's
own atmosphere reconstruction uses M = 43.2685 kg/kmol (Sec. IV), which gives means 0.0027-0.0031 higher
(0.4136 / 0.4450), five standard errors of a 1,000-sample mean away from Tables 7-8; both are available through
``molar_mass_kg_kmol``. g is the same Table 6 value (3.7245 m/s^2) in the hydrostatic relation and in Eq. 36-37.

References
----------
Christian, J. A., Verges, A. M., Braun, R. D., "Statistical Reconstruction of Mars Entry, Descent, and Landing
Trajectories and Atmospheric Profiles", AIAA 2007-6192, Sec. VI, Eq. 33-40, Tables 6-8.
Withers, P., Towner, M. C., Hathi, B., Zarnecki, J. C., "Analysis of entry accelerometer data: a case study of
Mars Pathfinder", Planet. Space Sci. 51 (2003) 541-561.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "R_UNIVERSAL_J_KMOL_K",
    "M_MARS_WITHERS_KG_KMOL",
    "M_MARS_CHRISTIAN_KG_KMOL",
    "INPUT_NAMES",
    "density_isothermal",
    "drag_force",
    "cd_parachute",
    "cd_estimates",
]

R_UNIVERSAL_J_KMOL_K = 8314.34
"""Universal gas constant, J/(kmol K) (Christian, Verges & Braun, Sec. IV)."""
M_MARS_WITHERS_KG_KMOL = 43.49
"""Mean molecular mass of the lower Martian atmosphere, kg/kmol (Withers et al. 2003, Sec. 5)."""
M_MARS_CHRISTIAN_KG_KMOL = 43.2685
"""Mean molecular mass used in Christian, Verges & Braun's atmosphere reconstruction (Sec. IV), kg/kmol."""

INPUT_NAMES = ("m_kg", "g_m_s2", "A_bs_m2", "A_lan_m2", "A_par_m2", "vol_m3", "C_D_bs", "C_D_lan", "T_k",
               "p_surface_pa", "v_m_s")
"""Inputs of :func:`cd_estimates` (Christian Table 6, in SI: surface pressure in Pa)."""


def density_isothermal(p_surface_pa, T_k, h_m, g_m_s2, molar_mass_kg_kmol=M_MARS_WITHERS_KG_KMOL):
    """Density at height ``h_m`` above a surface of pressure ``p_surface_pa`` in an isothermal atmosphere.

    Parameters
    ----------
    p_surface_pa : array_like
        Surface pressure, Pa.
    T_k : array_like
        Temperature (constant with height), K.
    h_m : float or array_like
        Height above the surface, m.
    g_m_s2 : float or array_like
        Gravitational acceleration (constant over ``h``), m/s^2.
    molar_mass_kg_kmol : float
        Mean molecular mass, kg/kmol; R = 8314.34 / M J/(kg K).

    Returns
    -------
    ndarray
        Density, kg/m^3: ``p_s / (R T) * exp(-g h / (R T))`` (hydrostatic dp/dh = -rho g with p = rho R T).
    """
    R = R_UNIVERSAL_J_KMOL_K / molar_mass_kg_kmol
    RT = R * np.asarray(T_k, dtype=float)
    return np.asarray(p_surface_pa, dtype=float) / RT * np.exp(-np.asarray(g_m_s2) * np.asarray(h_m) / RT)


def drag_force(rho, v, C_D_par, A_par, C_D_bs, A_bs, C_D_lan, A_lan):
    """Total drag of parachute, backshell and lander, N (Christian Eq. 35); SI inputs."""
    return 0.5 * rho * v ** 2 * (C_D_par * A_par + C_D_bs * A_bs + C_D_lan * A_lan)


def cd_parachute(m, g, rho, vol, v, A_par, C_D_bs, A_bs, C_D_lan, A_lan, decel=0.0):
    """Parachute drag coefficient from the force balance (Christian Eq. 40; Eq. 38 when ``decel = 0``).

    Parameters
    ----------
    m : array_like
        Suspended mass (parachute + backshell + lander), kg.
    g : array_like
        Gravitational acceleration, m/s^2.
    rho : array_like
        Atmospheric density, kg/m^3.
    vol : array_like
        Inflated canopy volume (buoyancy, Eq. 36), m^3.
    v : array_like
        Descent speed ``-dh/dt``, m/s.
    A_par, A_bs, A_lan : array_like
        Reference areas of parachute (nominal), backshell, lander, m^2.
    C_D_bs, C_D_lan : array_like
        Drag coefficients of backshell and lander.
    decel : array_like
        ``d2h/dt2``, m/s^2 (positive while the descent slows; Eq. 34, 39).

    Returns
    -------
    ndarray
        C_D of the parachute on its nominal area.
    """
    return (2.0 * (m * decel + m * g - rho * g * vol) / (rho * v ** 2 * A_par)
            - (C_D_bs * A_bs + C_D_lan * A_lan) / A_par)


def cd_estimates(x, h_eval_m=1000.0, decel_m_s2=0.0, molar_mass_kg_kmol=M_MARS_WITHERS_KG_KMOL):
    """Both estimates for arrays of sampled inputs (the Monte Carlo model; picklable through functools.partial).

    Parameters
    ----------
    x : dict of str to ndarray
        The :data:`INPUT_NAMES` arrays (SI).
    h_eval_m : float
        Evaluation height above ground, m (1,000 m in Christian Sec. VI).
    decel_m_s2 : float
        d2h/dt2 at that height, m/s^2 (0.240 from the altimeter fits, Sec. VI.B).
    molar_mass_kg_kmol : float
        Mean molecular mass for the density.

    Returns
    -------
    dict
        ``rho_kg_m3`` (density at ``h_eval_m``), ``cd_quasi_steady`` (Eq. 38), ``cd_with_deceleration`` (Eq. 40).
    """
    rho = density_isothermal(x["p_surface_pa"], x["T_k"], h_eval_m, x["g_m_s2"], molar_mass_kg_kmol)
    common = (x["m_kg"], x["g_m_s2"], rho, x["vol_m3"], x["v_m_s"], x["A_par_m2"], x["C_D_bs"], x["A_bs_m2"],
              x["C_D_lan"], x["A_lan_m2"])
    return {
        "rho_kg_m3": rho,
        "cd_quasi_steady": cd_parachute(*common, decel=0.0),
        "cd_with_deceleration": cd_parachute(*common, decel=decel_m_s2),
    }
