"""Units from column-name suffixes."""

import pytest

from edlpipe.units import column_units, unit_from_name


@pytest.mark.parametrize("name, unit", [
    ("t_s", "s"), ("alt_m", "m"), ("v_rel_m_s", "m/s"), ("a_z_m_s2", "m/s^2"), ("rho_kg_m3", "kg/m^3"),
    ("q_pa", "Pa"), ("lat_deg", "deg"), ("omega_rad_s", "rad/s"), ("alt_sigma_m", "m"),
    ("rho_sigma_kg_m3", "kg/m^3"), ("gm_m3_s2", "m^3/s^2"), ("T_K", "K"), ("f_hz", "Hz"), ("mass_kg", "kg"),
    ("mach", "1"), ("flag", "1"), ("C_A", "1"), ("q_w", "1"), ("factor", ""), ("window", ""),
])
def test_unit_from_name(name, unit):
    assert unit_from_name(name) == unit


def test_explicit_units_win():
    assert column_units(["t_s", "x"], {"x": "V", "t_s": "ms"}) == {"t_s": "ms", "x": "V"}
    assert column_units(["t_s", "x"]) == {"t_s": "s", "x": ""}
