"""Golden tests: Pathfinder entry states of Withers et al. (2003) Sect. 4.2 (Eq. 15-16) and Christian Table 1.

Published values (printed precision in the tolerance):
- PDS entry state, Withers Sect. 4.2 / Eq. 15, 1997-07-04 16:51:12.28 UTC, Mars-relative velocity:
  r 3597.2 km, lat 23.0 N, lon 343.67 E, speed 7444.7 m/s, fpa 16.85 deg below, azimuth 255.41 deg.
- Engineering entry state, Withers Sect. 4.2 / Eq. 16 and Christian Table 1, 16:51:50.482 UTC, inertial velocity:
  r 3522.2 km, lat 22.6303 N, lon 337.9976 E, speed 7264.2 m/s, fpa 14.0614 deg below, azimuth 253.1481 deg.
- Christian Table 1, 1-sigma: r 1.7 km, lat 0.04 deg, lon 0.01 deg, V 0.7 m/s, gamma 0.02 deg, azimuth 0.02 deg.
- Withers Sect. 4.2: the PDS epoch is 38.202 s before the engineering epoch; altitudes above the 3389.715 km
  landing-site radius "about 210 km" (PDS) and "about 130 km" (engineering).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from edlpipe.models import ModelRegistry
from edlpipe.science import dynamics3dof as d3
from edlpipe.science.entry_state import inertial_to_published
from edlpipe.science.planet import OMEGA_MARS_RAD_S
from edlpipe_pathfinder import entry_states

# (model, key, published value, half a unit of the last printed digit, unit conversion to SI)
PDS = ("pathfinder_pds", "relative", -38.202,
       {"r_m": (3597.2, 0.05, 1e3), "lat_rad": (23.0, 0.05, math.pi / 180), "lon_rad": (343.67, 0.005, math.pi / 180),
        "speed_m_s": (7444.7, 0.05, 1.0), "fpa_down_rad": (16.85, 0.005, math.pi / 180),
        "azimuth_rad": (255.41, 0.005, math.pi / 180)})
ENGINEERING = ("pathfinder_engineering", "inertial", 0.0,
               {"r_m": (3522.2, 0.05, 1e3), "lat_rad": (22.6303, 0.00005, math.pi / 180),
                "lon_rad": (337.9976, 0.00005, math.pi / 180), "speed_m_s": (7264.2, 0.05, 1.0),
                "fpa_down_rad": (14.0614, 0.00005, math.pi / 180), "azimuth_rad": (253.1481, 0.00005, math.pi / 180)})
TABLE1_SIGMA = {"r_m": 1.7e3, "lat_rad": math.radians(0.04), "lon_rad": math.radians(0.01), "speed_m_s": 0.7,
                "fpa_rad": math.radians(0.02), "azimuth_rad": math.radians(0.02)}
LANDING_RADIUS_M = 3389.715e3
ALT_ABOUT_KM = {"pathfinder_pds": 210.0, "pathfinder_engineering": 130.0}


@pytest.fixture(scope="module")
def registry():
    return ModelRegistry((s, "pathfinder") for s in entry_states.edlpipe_register_entry_states())


CASES = [(m, frame, t, key, *vals) for (m, frame, t, table) in (PDS, ENGINEERING) for key, vals in table.items()]


@pytest.mark.parametrize("model, frame, t_s, key, printed, half_ulp, to_si", CASES)
def test_inverse_conversion_reproduces_published_values(registry, model, frame, t_s, key, printed, half_ulp, to_si):
    """Published state -> inertial Cartesian (Eq. 15/16) -> back: equal to the printed precision."""
    es = registry.build("entry_state", model)
    st = es.state()
    assert st["t_s"] == pytest.approx(t_s, abs=5e-4)
    back = inertial_to_published(st["t_s"], st["r_eci_m"], st["v_eci_m_s"], frame, OMEGA_MARS_RAD_S)
    assert back[key] / to_si == pytest.approx(printed, abs=half_ulp)


@pytest.mark.parametrize("model", ["pathfinder_pds", "pathfinder_engineering"])
def test_table1_sigma_and_altitude(registry, model):
    es = registry.build("entry_state", model)
    for k, v in TABLE1_SIGMA.items():
        assert es.state()["sigma"][k] == pytest.approx(v, rel=1e-12)
    alt_km = (np.linalg.norm(es.state()["r_eci_m"]) - LANDING_RADIUS_M) / 1e3
    assert alt_km == pytest.approx(ALT_ABOUT_KM[model], abs=5.0)  # "about 210 km" / "about 130 km"


def test_engineering_state_relative_values_follow_christian_eq7_9(registry):
    """Inertial engineering state -> Mars-relative via Cartesian (v - omega x r) equals Christian Eq. 7-9 and 10."""
    es = registry.build("entry_state", "pathfinder_engineering")
    r, lat = 3522.2e3, math.radians(22.6303)
    Vr, gam, psi = d3.inertial_to_relative(r, lat, 7264.2, math.radians(14.0614),
                                           d3.azimuth_to_heading(math.radians(253.1481)), OMEGA_MARS_RAD_S)
    X = es.relative_state()
    assert X[d3.V] == pytest.approx(Vr, abs=1e-6)
    assert X[d3.GAMMA] == pytest.approx(gam, abs=1e-12)
    assert X[d3.PSI] == pytest.approx(psi, abs=1e-12)
    assert X[d3.PHI] == pytest.approx(lat, abs=1e-12) and X[d3.R] == pytest.approx(r, rel=1e-14)
    assert X[d3.THETA] == pytest.approx(math.radians(337.9976), abs=1e-12)
    # the planet's rotation (~ 230 m/s eastward) opposes the westward flight: relative speed is larger
    assert 7264.2 + 200 < X[d3.V] < 7264.2 + 240


def test_pds_state_velocity_is_eq15_with_rotation(registry):
    """Eq. 15c: the inertial east velocity exceeds the relative one by omega r cos(lat); Eq. 16 has no such term."""
    pds = registry.build("entry_state", "pathfinder_pds")
    Vi, gi, psii = pds.inertial_angles()
    r, lat = 3597.2e3, math.radians(23.0)
    Vi2, gi2, psii2 = d3.relative_to_inertial(r, lat, 7444.7, math.radians(16.85),
                                              d3.azimuth_to_heading(math.radians(255.41)), OMEGA_MARS_RAD_S)
    assert (Vi, gi, psii) == pytest.approx((Vi2, gi2, psii2), rel=1e-12)
    eng = registry.build("entry_state", "pathfinder_engineering")
    assert eng.inertial_angles()[0] == pytest.approx(7264.2, abs=1e-9)


# Withers Sect. 4.3: the engineering state integrated backwards under gravity only "appears identical to Fig. 2
# of Magalhaes et al." which shows, at 210 km altitude, latitude 23.8-24.0 N and east longitude 342.5-343.0 E;
# it does not pass through the PDS position (23.0 N, 343.67 E). Its velocity there is the PDS one within the PDS
# 1-sigma (Withers Sect. 4.2: 7444.7 +- 0.7 m/s, 16.85 +- 0.02 deg, 255.41 +- 0.02 deg).
MAGALHAES_FIG2_LAT_DEG = (23.8, 24.0)
MAGALHAES_FIG2_LON_DEG = (342.5, 343.0)
PDS_VELOCITY_1SIGMA = {"speed_m_s": (7444.7, 0.7), "fpa_down_rad": (16.85, 0.02), "azimuth_rad": (255.41, 0.02)}


def test_engineering_state_back_integrated_to_pds_epoch_matches_withers_sect43(registry):
    from scipy.integrate import solve_ivp

    from edlpipe.science.gravity import J2Gravity

    st = registry.build("entry_state", "pathfinder_engineering").state()
    g = J2Gravity()
    sol = solve_ivp(lambda _, y: np.concatenate([y[3:], g.acceleration(y[:3])]), (0.0, -38.202),
                    np.concatenate([st["r_eci_m"], st["v_eci_m_s"]]), method="DOP853", rtol=1e-13, atol=1e-9)
    back = inertial_to_published(-38.202, sol.y[:3, -1], sol.y[3:, -1], "relative", OMEGA_MARS_RAD_S)
    assert MAGALHAES_FIG2_LAT_DEG[0] <= math.degrees(back["lat_rad"]) <= MAGALHAES_FIG2_LAT_DEG[1]
    assert MAGALHAES_FIG2_LON_DEG[0] <= math.degrees(back["lon_rad"]) <= MAGALHAES_FIG2_LON_DEG[1]
    assert back["r_m"] / 1e3 == pytest.approx(3597.2, abs=1.7)
    for key, (value, sigma) in PDS_VELOCITY_1SIGMA.items():
        got = back[key] if key == "speed_m_s" else math.degrees(back[key])
        assert got == pytest.approx(value, abs=sigma)
    # the reviewer's paradox (engineering speed < PDS speed at lower altitude) is a frame mix-up: in inertial
    # terms the PDS state is slower (7227.9 m/s) than the engineering one (7264.2 m/s)
    pds_inertial_speed = registry.build("entry_state", "pathfinder_pds").inertial_angles()[0]
    assert pds_inertial_speed < 7264.2
