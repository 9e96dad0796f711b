"""Tests of published entry state <-> inertial Cartesian conversions (Withers Eq. 15-16)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edlpipe.science import dynamics3dof as d3
from edlpipe.science.entry_state import PublishedEntryState, inertial_to_published, published_to_inertial
from edlpipe.science.planet import OMEGA_MARS_RAD_S as W

RNG = np.random.default_rng(4)


@pytest.mark.parametrize("frame", ["relative", "inertial"])
@pytest.mark.parametrize("t_s", [0.0, -38.202, 500.0])
def test_roundtrip(frame, t_s):
    for _ in range(20):
        p = (RNG.uniform(3.4e6, 3.7e6), RNG.uniform(-1.4, 1.4), RNG.uniform(0, 2 * np.pi), RNG.uniform(100, 8e3),
             RNG.uniform(-1.0, 1.4), RNG.uniform(0, 2 * np.pi))
        r, v = published_to_inertial(t_s, *p, frame, W, 0.2)
        back = inertial_to_published(t_s, r, v, frame, W, 0.2)
        got = [back[k] for k in ("r_m", "lat_rad", "lon_rad", "speed_m_s", "fpa_down_rad", "azimuth_rad")]
        np.testing.assert_allclose(got[0], p[0], rtol=1e-14)
        np.testing.assert_allclose([got[1], got[4]], [p[1], p[4]], atol=1e-12)
        np.testing.assert_allclose(np.angle(np.exp(1j * (np.array([got[2], got[5]]) - [p[2], p[5]]))), 0,
                                   atol=1e-11)
        np.testing.assert_allclose(got[3], p[3], rtol=1e-12)


def test_relative_and_inertial_frames_differ_by_omega_r_coslat():
    p = (3.5e6, 0.4, 1.0, 7000.0, 0.25, 4.4)
    _, v_rel_frame = published_to_inertial(0.0, *p, "relative", W)
    _, v_in_frame = published_to_inertial(0.0, *p, "inertial", W)
    east = np.array([-math.sin(1.0), math.cos(1.0), 0.0])
    np.testing.assert_allclose(v_rel_frame - v_in_frame, W * 3.5e6 * math.cos(0.4) * east, atol=1e-9)


def test_epoch_offset_rotates_position():
    """A state published at t_s is placed in the inertial frame with the Mars-fixed longitude advanced by w t_s."""
    p = (3.5e6, 0.4, 1.0, 7000.0, 0.25, 4.4)
    r0, _ = published_to_inertial(0.0, *p, "relative", W)
    r1, _ = published_to_inertial(-38.202, *p, "relative", W)
    ang = math.atan2(r1[1], r1[0]) - math.atan2(r0[1], r0[0])
    assert ang == pytest.approx(-38.202 * W, abs=1e-14)


def test_relative_covariance_mapping():
    sig = {"r_m": 1700.0, "lat_rad": 7e-4, "lon_rad": 1.7e-4, "speed_m_s": 0.7, "fpa_rad": 3.5e-4,
           "azimuth_rad": 3.5e-4}
    base = dict(t_s=0.0, r_m=3.5222e6, lat_rad=0.395, lon_rad=5.899, speed_m_s=7264.2, fpa_down_rad=0.2454,
                azimuth_rad=4.418, sigma=sig, omega_rad_s=W)
    rel = PublishedEntryState(name="a", velocity_frame="relative", **base).relative_covariance()
    # relative velocity published: identity mapping except psi = 450 deg - Az (same variance)
    want = np.array([sig[k] for k in ("r_m", "lon_rad", "lat_rad", "speed_m_s", "fpa_rad", "azimuth_rad")])
    np.testing.assert_allclose(np.sqrt(np.diag(rel)), want, rtol=1e-6)
    ine = PublishedEntryState(name="b", velocity_frame="inertial", **base).relative_covariance()
    assert np.allclose(ine, ine.T)
    assert np.all(np.linalg.eigvalsh(ine) > -1e-18)
    # the velocity rows mix through Eq. 7-9: relative speed depends on the inertial heading
    assert abs(ine[d3.V, d3.PSI]) > 0.0
    assert math.sqrt(ine[d3.V, d3.V]) == pytest.approx(0.7, rel=0.05)
