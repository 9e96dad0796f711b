"""Mars Pathfinder (1997) mission constants: published entry states, epochs, landing site, events.

Values are as printed in the sources (degrees, km); the entry-state models convert them to SI/radians.

References
----------
Withers, P. et al. (2003). Planetary and Space Science 51, 541-561: Sect. 4.2 (PDS entry state, engineering entry
state, landing-site radius), Sect. 4.4 (head-on landed position).
Christian, J. A., Verges, A. M., Braun, R. D. (2007). AIAA 2007-6192: Table 1 (engineering entry state and 1-sigma),
Table 2 (events).
"""

from __future__ import annotations


__all__ = [
    "ENTRY_EPOCH_UTC",
    "PDS_EPOCH_UTC",
    "PDS_EPOCH_FROM_ENTRY_S",
    "ENGINEERING_ENTRY_STATE",
    "PDS_ENTRY_STATE",
    "ENTRY_STATE_SIGMA",
    "R_LANDING_SITE_PATHFINDER_M",
    "MORTAR_FIRE_FROM_ENTRY_S",
    "WITHERS_HEAD_ON_LANDING",
    "PDS_LANDED_POSITION",
    "FLIGHT_SEGMENTS",
    "STAGE_CONSTANTS",
]

R_LANDING_SITE_PATHFINDER_M = 3389.715e3  # Withers et al. 2003 Sect. 4.2: radius of the landing site (altitude 0)

ENTRY_EPOCH_UTC = "1997-07-04T16:51:50.482"  # Christian Table 1, Withers Sect. 4.2: entry interface
PDS_EPOCH_UTC = "1997-07-04T16:51:12.28"  # Withers Sect. 4.2: epoch of the PDS entry state
PDS_EPOCH_FROM_ENTRY_S = -38.202  # 16:51:12.280 - 16:51:50.482 UTC

# Engineering entry state (Spencer et al. 1999 via Withers Sect. 4.2 / Eq. 16 and Christian Table 1).
# Position Mars-fixed; velocity INERTIAL. Christian Table 1 prints r = 3,522.2 km (Withers' text: 3522 km).
ENGINEERING_ENTRY_STATE = {
    "r_km": 3522.2,
    "lat_deg": 22.6303,  # areocentric, N
    "lon_deg": 337.9976,  # E
    "speed_m_s": 7264.2,  # inertial (Christian Table 1: 7.2642 km/s)
    "fpa_deg": 14.0614,  # inertial, below the horizontal (Christian prints -14.0614 deg)
    "azimuth_deg": 253.1481,  # inertial, clockwise from north
    "velocity_frame": "inertial",
}

# PDS entry state (Withers Sect. 4.2, Eq. 15): Mars-fixed position, Mars-RELATIVE velocity.
PDS_ENTRY_STATE = {
    "r_km": 3597.2,
    "lat_deg": 23.0,
    "lon_deg": 343.67,
    "speed_m_s": 7444.7,
    "fpa_deg": 16.85,
    "azimuth_deg": 255.41,
    "velocity_frame": "relative",
}

# 1-sigma: Christian Table 1 (PDS uncertainties propagated to entry interface; equal at the printed precision),
# identical to the PDS state's +- values in Withers Sect. 4.2.
ENTRY_STATE_SIGMA = {
    "r_km": 1.7,
    "lat_deg": 0.04,
    "lon_deg": 0.01,
    "speed_m_s": 0.7,
    "fpa_deg": 0.02,
    "azimuth_deg": 0.02,
}

MORTAR_FIRE_FROM_ENTRY_S = 171.4  # Christian Table 2

# Withers Sect. 4.4: head-on reconstruction from the engineering state, through the parachute phase, at landing.
WITHERS_HEAD_ON_LANDING = {"alt_m": -502.7, "lat_deg": 19.054, "lon_deg": 326.445}
PDS_LANDED_POSITION = {"alt_m": 0.0, "lat_deg": 19.09, "lon_deg": 326.48}  # Withers Sect. 4.4

# Flight segments, Christian Table 3 (reference area: the PDS value 5.526 m^2, Withers Sect. 6.2).
FLIGHT_SEGMENTS = [
    {"start_s": 0.0, "end_s": 172.2, "mass_kg": 585.3, "ref_area_m2": 5.526, "aero": "capsule"},
    {"start_s": 172.2, "end_s": 192.1, "mass_kg": 585.3, "ref_area_m2": 5.526, "aero": "capsule+parachute"},
    {"start_s": 192.1, "end_s": 297.0, "mass_kg": 520.9, "ref_area_m2": 5.526, "aero": "capsule+parachute"},
]

# The mission values the common stages take as parameters; pipelines/pathfinder.toml sets the same values in its
# [constants] table (a test checks they agree).
STAGE_CONSTANTS = {
    "landing_radius_m": R_LANDING_SITE_PATHFINDER_M,
    "mass_kg": 585.3,  # entry mass (Christian V)
    "ref_area_m2": 5.526,  # PDS reference area (Withers 6.2)
    "t_cut_s": 171.0,  # end of the usable deceleration profile, parachute events after (Christian V.D-E)
    "surface_density_kg_m3": 0.0176,  # measured after landing (Christian V.D)
    "segments": FLIGHT_SEGMENTS,
    "parachute_area_m2": 127.6,  # Christian Table 6
    "inflation_start_s": 172.2,  # Christian Table 2
    "full_inflation_s": 172.7,  # Christian Table 2
    "accel_sigma_m_s2": 0.01469,  # ASI/MET QA-3000: 1,500 micro-g rms, 1 g = 9.795 m/s^2 (Christian Table 5, V.A)
}
