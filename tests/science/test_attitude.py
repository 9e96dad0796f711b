"""edlpipe.science.attitude: truth tests on simulated accelerations (Christian et al. Eq. 25-26)."""

import numpy as np
import pytest

from edlpipe.science import attitude as A
from edlpipe.science import quaternion as Q
from edlpipe.science.aero import AeroTable
from edlpipe_pathfinder.aero import pathfinder_table4

FS_HZ = 32.0


def _flight(model):
    """Simulated entry: alpha(t) in [0.5, 10.5] deg, Mach 39 -> 2, a deceleration pulse from ~0 to ~150 m/s^2."""
    t = np.arange(0, 170, 1 / FS_HZ)
    alpha = np.radians(5.5 + 5.0 * np.sin(2 * np.pi * t / 37.0))
    mach = 39.0 - 37.0 * t / t[-1]
    clock = 0.3 * t
    k = 90.0 * np.exp(-(((t - 80) / 25) ** 2))  # q S / m, m/s^2
    ca, cn = model.coefficients(alpha, mach)
    a_ax, a_n = k * ca, k * cn
    return t, alpha, mach, clock, a_ax, a_n * np.cos(clock), a_n * np.sin(clock)


@pytest.mark.parametrize("interp", ["pchip", "linear"])
def test_ratios_recover_prescribed_alpha_pathfinder_table(interp):
    model = pathfinder_table4(mach_interp=interp)
    t, alpha, mach, clock, a_z, a_x, a_y = _flight(model)
    a_n = np.hypot(a_x, a_y)  # Eq. 26
    est, sat = A.alpha_from_force_ratio(a_n / a_z, mach, model.coefficients, np.radians(11.0))  # Eq. 25
    strong = np.sqrt(a_x**2 + a_y**2 + a_z**2) > 1.0
    assert strong.sum() > 2000
    assert np.degrees(np.max(np.abs(est - alpha)[strong])) < 0.2
    assert not sat[strong].any()


def test_ratios_exact_inversion_on_synthetic_monotone_table():
    al = np.radians([0, 4, 8, 12, 0, 4, 8, 12])
    ma = np.array([2, 2, 2, 2, 30, 30, 30, 30.0])
    tab = AeroTable(al, ma, 1.6 - 0.5 * al, 0.4 * al + 0.001 * ma * al)
    alpha = np.radians(np.linspace(0.1, 11.9, 500))
    mach = np.linspace(2, 30, 500)
    ca, cn = tab.coefficients(alpha, mach)
    est, _ = A.alpha_from_force_ratio(cn / ca, mach, tab.coefficients, np.radians(12.0))
    assert np.max(np.abs(est - alpha)) < 1e-8


def test_ratio_outside_table_saturates():
    model = pathfinder_table4()
    est, sat = A.alpha_from_force_ratio(np.array([0.5, 0.0]), np.array([20.0, 20.0]), model.coefficients,
                                        np.radians(11.0))
    assert est[0] == pytest.approx(np.radians(11.0)) and sat[0]
    assert est[1] == pytest.approx(0.0, abs=1e-12) and not sat[1]


def test_wind_components_preserve_magnitude_and_head_on_limit():
    rng = np.random.default_rng(0)
    A_ax, N, al = rng.uniform(1, 100, 50), rng.uniform(0, 5, 50), rng.uniform(0, 0.3, 50)
    d, l = A.wind_components(A_ax, N, al)
    assert np.allclose(d**2 + l**2, A_ax**2 + N**2)
    d0, l0 = A.wind_components(A_ax, 0 * N, 0 * al)
    assert np.allclose(d0, A_ax) and np.allclose(l0, 0)
    # C_D = C_A cos a + C_N sin a for the Table 4 coefficients themselves
    model = pathfinder_table4()
    ca, cn = model.coefficients(np.radians(5.0), 22.3)
    assert A.wind_components(ca, cn, np.radians(5.0))[0] == pytest.approx(
        1.6877 * np.cos(np.radians(5)) + 0.01425 * np.sin(np.radians(5)), abs=1e-4)


def test_head_on_and_drag_only():
    a = np.array([[0.0, 3.0, 4.0], [1.0, 0.0, 0.0]])
    assert np.allclose(A.drag_only(a)[0], [5.0, 1.0])
    assert np.allclose(A.head_on(a[:, 2])[0], [4.0, 0.0])


def test_flow_angles_known_geometry():
    # body z along inertial x after rotating +90 deg about y; flow from -v_rel = +x inertial hits along +z body
    q = np.tile(Q.from_axis_angle([0, 1, 0], np.pi / 2), (2, 1))
    v = np.array([[-1.0, 0, 0], [-np.cos(0.1), 0.0, np.sin(0.1)]]) * 7000
    alpha, clock = A.flow_angles(q, v)
    assert alpha[0] == pytest.approx(0.0, abs=1e-7) and np.isnan(clock[0])
    assert alpha[1] == pytest.approx(0.1)
