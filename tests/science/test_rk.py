"""edlpipe.science.rk and the finite-difference STM on it: the in-house embedded Runge-Kutta integrator agrees with
scipy's solve_ivp (same tableaux and error control) and with a tight reference solution, and the filter's
finite-difference STM built on it agrees with the solve_ivp one and with the variational STM.

Tolerances: integrate_embedded repeats solve_ivp's algorithm (starting step, stages, error norm, controller) with
the same floating-point operations, so on every interval -- the filter's 1/32 s ones and longer ones with several
steps, across breakpoints, both directions -- states agree to 1e-13 relative and Phi to 1e-9 of each column's
largest entry (in practice they are bit-identical). Against the variational STM the finite-difference one agrees
to 1e-4 of the column scale on 1/32 s and 1e-3 on 2-5 s intervals (the paper's 1e-4 steps; the bound
tests/science/test_ekf_truth.py uses).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from edlpipe.science import kalman as kf
from edlpipe.science import planet
from edlpipe.science.flight_model import FlightModel, FlightSegment, Parachute, TabulatedAtmosphere
from edlpipe.science.gravity import CentralGravity
from edlpipe.science.rk import integrate_embedded
from edlpipe_pathfinder.constants import R_LANDING_SITE_PATHFINDER_M

ATOL = (1e-4, 1e-12, 1e-12, 1e-7, 1e-11, 1e-11)  # m, rad, rad, m/s, rad, rad (the ekf stage's)
# Christian Table 1 entry state, already in the relative frame to the printed precision for this purpose
X_ENTRY = np.array([3522.2e3, np.radians(337.9976), np.radians(22.6303), 7479.0, np.radians(14.0), np.radians(193.0)])


def _forced_oscillator(t, y):
    return np.array([y[1], -y[0] * (1.0 + 0.1 * np.sin(t)) - 0.05 * y[1] ** 3])


@pytest.mark.parametrize("method", ["DOP853", "RK45"])
@pytest.mark.parametrize("t0, t1", [(0.0, 10.0), (10.0, 0.0), (0.0, 1.0 / 32.0)])
def test_embedded_meets_tolerance_like_solve_ivp(method, t0, t1):
    y0 = np.array([1.0, 0.3])
    ref = solve_ivp(_forced_oscillator, (t0, t1), y0, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
    ours = integrate_embedded(_forced_oscillator, t0, t1, y0, method=method, rtol=1e-10, atol=1e-12)
    scipy_ = solve_ivp(_forced_oscillator, (t0, t1), y0, method=method, rtol=1e-10, atol=1e-12).y[:, -1]
    # global error of a 1e-10 local tolerance over ~10 oscillation radians: well inside 1e-8
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ours, scipy_, rtol=1e-13, atol=1e-15)


def test_embedded_rejects_bad_method_and_zero_interval():
    with pytest.raises(ValueError, match="method"):
        integrate_embedded(_forced_oscillator, 0.0, 1.0, np.ones(2), method="LSODA")
    np.testing.assert_array_equal(integrate_embedded(_forced_oscillator, 2.0, 2.0, np.ones(2)), np.ones(2))
    with pytest.raises(ValueError, match="integrator"):
        kf.propagate_batched(lambda t, X: X, 0.0, 1.0, np.ones(2), integrator="euler")


@pytest.fixture(scope="module")
def flight_model():
    """Pathfinder-like flight model with the real Table 4 aerodynamics (PCHIP in Mach) and Christian's segments."""
    from edlpipe_pathfinder.aero import pathfinder_table4

    h = np.linspace(-5e3, 200e3, 821)
    atm = TabulatedAtmosphere(h, 0.0176 * np.exp(-h / 11.0e3), 230.0 - 0.6e-3 * h.clip(0, 120e3))
    aero = pathfinder_table4()
    segs = [FlightSegment(0.0, 172.2, 585.3, 5.526, aero), FlightSegment(172.2, 192.1, 585.3, 5.526, aero, True),
            FlightSegment(192.1, 297.0, 520.9, 5.526, aero, True)]
    return FlightModel(segs, atm, CentralGravity(), planet.OMEGA_MARS_RAD_S, R_LANDING_SITE_PATHFINDER_M,
                       parachute=Parachute(0.5, 127.6, 172.2, 172.7, 2.0), alpha_rad=lambda t: 0.02 + 0.0 * t)


def _transitions(fm):
    seg = lambda tm: int(fm.segment_index(tm))  # noqa: E731
    kw = dict(breakpoints=fm.breakpoints(), segment_of=seg, atol=ATOL)
    return (kf.make_transition(fm.rhs, fm.jacobian, **kw),
            kf.make_transition(fm.rhs, fm.jacobian, integrator="solve_ivp", **kw),
            kf.make_transition(fm.rhs, fm.jacobian, stm="variational", method="DOP853", **kw))


@pytest.mark.parametrize("t0", [5.0, 60.0, 120.0, 172.19, 172.69, 250.0])
def test_fd_stm_on_filter_interval_equals_solve_ivp_one(flight_model, t0):
    """1/32 s (the accelerometer's interval), including intervals cut by t_SI = 172.2 s and t_FI = 172.7 s."""
    emb, ivp, var = _transitions(flight_model)
    Xa = flight_model.propagate(X_ENTRY, 0.0, [t0]).X[0]
    X1e, Pe = emb(t0, t0 + 1.0 / 32.0, Xa)
    X1i, Pi = ivp(t0, t0 + 1.0 / 32.0, Xa)
    X1v, Pv = var(t0, t0 + 1.0 / 32.0, Xa)
    scale = np.abs(Pv).max(axis=0)
    np.testing.assert_allclose(X1e, X1i, rtol=1e-13, atol=0)
    assert np.max(np.abs(Pe - Pi) / scale) < 1e-9
    np.testing.assert_allclose(X1e, X1v, rtol=1e-10)
    assert np.max(np.abs(Pe - Pv) / scale) < 1e-4


@pytest.mark.parametrize("t0, t1", [(60.0, 62.0), (170.0, 175.0), (175.0, 170.0)])
def test_fd_stm_on_long_interval_agrees_within_tolerance(flight_model, t0, t1):
    """Several steps, across the mortar-fire/inflation breakpoints, forward and backward."""
    emb, ivp, var = _transitions(flight_model)
    Xa = flight_model.propagate(X_ENTRY, 0.0, [t0]).X[0]
    X1e, Pe = emb(t0, t1, Xa)
    X1i, Pi = ivp(t0, t1, Xa)
    X1v, Pv = var(t0, t1, Xa)
    scale = np.abs(Pv).max(axis=0)
    np.testing.assert_allclose(X1e, X1i, rtol=1e-13, atol=0)
    assert np.max(np.abs(Pe - Pi) / scale) < 1e-9
    np.testing.assert_allclose(X1e, X1v, rtol=1e-9)
    assert np.max(np.abs(Pe - Pv) / scale) < 1e-3
