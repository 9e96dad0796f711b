"""Tests of Mars gravity (Withers et al. 2003 Eq. 5-6, GMM-1 constants Eq. 17)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edlpipe.science.frames import enu_basis, spherical_to_cartesian
from edlpipe.science.gravity import CentralGravity, J2Gravity
from edlpipe.science.planet import C20_MARS_GMM1, GM_MARS_GMM1_M3_S2, J2_MARS_GMM1, OMEGA_MARS_RAD_S

# Withers et al. 2003 Eq. 17a-c and Sect. 4.2
GM_EQ17A = 4.282828e13
R_REF_EQ17B_M = 3394.2e3
C20_EQ17C = -8.75977e-4
SIDEREAL_DAY_H = 24.6229

RNG = np.random.default_rng(1997)


def _positions(n=64):
    r = RNG.uniform(3.39e6, 4.0e6, n)
    lat = RNG.uniform(-1.5, 1.5, n)
    lon = RNG.uniform(0, 2 * np.pi, n)
    return spherical_to_cartesian(r, lat, lon), r, lat, lon


def test_constants_match_withers_eq17():
    assert GM_MARS_GMM1_M3_S2 == GM_EQ17A
    assert C20_MARS_GMM1 == C20_EQ17C
    assert J2_MARS_GMM1 == pytest.approx(-math.sqrt(5) * C20_EQ17C, rel=1e-15)
    assert J2Gravity().r_ref_m == R_REF_EQ17B_M
    assert 2 * math.pi / OMEGA_MARS_RAD_S / 3600 == pytest.approx(SIDEREAL_DAY_H, rel=1e-12)


def test_central_is_gm_over_r2():
    xyz, r, lat, _ = _positions()
    g = CentralGravity().acceleration(xyz)
    np.testing.assert_allclose(np.linalg.norm(g, axis=-1), GM_EQ17A / r**2, rtol=1e-14)
    np.testing.assert_allclose(np.sum(g * xyz, axis=-1) / (np.linalg.norm(g, axis=-1) * r), -1.0, rtol=1e-14)
    np.testing.assert_allclose(CentralGravity().radial(r, lat), GM_EQ17A / r**2, rtol=1e-15)


@pytest.mark.parametrize("model", [CentralGravity(), J2Gravity(), J2Gravity(c20=-0.05)])
def test_acceleration_is_gradient_of_potential(model):
    """g = grad U (Eq. 4) by central differences of the Eq. 5 potential."""
    xyz, *_ = _positions()
    h = 1.0  # m
    grad = np.empty_like(xyz)
    for k in range(3):
        dx = np.zeros(3)
        dx[k] = h
        grad[:, k] = (model.potential(xyz + dx) - model.potential(xyz - dx)) / (2 * h)
    np.testing.assert_allclose(model.acceleration(xyz), grad, rtol=0, atol=1e-8 * np.abs(grad).max())


def test_j2_radial_and_north_components_match_cartesian():
    xyz, r, lat, lon = _positions()
    model = J2Gravity()
    g = model.acceleration(xyz)
    east, north, up = enu_basis(lat, lon)
    np.testing.assert_allclose(-np.sum(g * up, axis=-1), model.radial(r, lat), rtol=1e-13)
    np.testing.assert_allclose(np.sum(g * north, axis=-1), model.north(r, lat), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(np.sum(g * east, axis=-1), 0.0, atol=1e-14)


def test_j2_known_values_at_equator_and_pole():
    """Closed form: g_r = GM/r^2 (1 + 3/2 J2 (R/r)^2) at the equator and (1 - 3 J2 (R/r)^2) at the pole."""
    j2 = -math.sqrt(5) * C20_EQ17C
    r = R_REF_EQ17B_M
    model = J2Gravity()
    assert model.radial(r, 0.0) == pytest.approx(GM_EQ17A / r**2 * (1 + 1.5 * j2), rel=1e-14)
    assert model.radial(r, math.pi / 2) == pytest.approx(GM_EQ17A / r**2 * (1 - 3 * j2), rel=1e-14)
    assert np.linalg.norm(model.acceleration([0.0, 0.0, r])) == pytest.approx(GM_EQ17A / r**2 * (1 - 3 * j2))


def test_radial_gradient_finite_difference():
    for model in (CentralGravity(), J2Gravity()):
        r = np.array([3.4e6, 3.5e6, 3.6e6])
        lat = np.array([0.1, 0.4, -0.9])
        fd = (model.radial(r + 1.0, lat) - model.radial(r - 1.0, lat)) / 2.0
        np.testing.assert_allclose(model.radial_gradient(r, lat), fd, rtol=1e-7)


def test_registered_gravity_models_build_with_gmm1_defaults():
    from edlpipe.models import ModelRegistry
    from edlpipe.stages import gravity as stage_module

    reg = ModelRegistry((spec, "gravity") for spec in stage_module.edlpipe_register_gravity_models())
    j2 = reg.build("gravity", "mars_gmm1_j2")
    assert isinstance(j2, J2Gravity) and j2.c20 == C20_EQ17C and j2.r_ref_m == R_REF_EQ17B_M
    central = reg.build("gravity", "mars_central", {"gm_m3_s2": 4.0e13})
    assert central.gm_m3_s2 == 4.0e13
