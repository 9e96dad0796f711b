"""The compiled flight model (edlpipe.science.flight_kernels) equals the numpy FlightModel it packs.

* right-hand side and specific forces: equal to 1e-14 relative (the same formulas in the same order; numpy's and
  LLVM's exp/log10/sin may differ by an ulp) in every flight segment, with the Table 4 aero table and its
  rarefied bridge, a time history of the angle of attack, or a fixed Mach number;
* an 80 s batched propagation over two breakpoints: to 1e-8 relative (the integrator's accuracy);
* the 7-row state with the density bias and the time-registered density, the same checks;
* finite-difference STM transitions (DOP853 with scipy's step control on the stacked system): states to 1e-12,
  Phi to 2e-5 of each column's largest entry plus 16 ulps of each state over the column's step (forward
  differences with a 1e-4 m step on a 3.4e6 m radius carry ~1e-5 relative noise on either path: an ulp of r over
  the step; the compiled path also takes the longitude's column as the exact unit vector, which moves the step
  control's rounding);
* FlightModel.propagate with DOP853's dense output (the nominal trajectory): the paths differ by less than the
  integration error of either (rounding in the error estimate moves step sizes; see the test);
* a filter run with smoother on a simulated Pathfinder-like entry: estimates within 0.05 sigma and sigmas within
  0.5 % of the numpy path (issue 15's tolerance; the observed differences are far smaller);
* models that do not pack (a non-tabular atmosphere) use the numpy path.
"""

from __future__ import annotations

import numpy as np
import pytest

from edlpipe.science import dynamics3dof as d3
from edlpipe.science import kalman as kf
from edlpipe.science import planet
from edlpipe.science.flight_model import AlphaHistory, FlightModel, FlightSegment, Parachute, TabulatedAtmosphere
from edlpipe.science.gravity import CentralGravity, J2Gravity
from edlpipe.science.measurements import AxialAcceleration, RadarAltimeter
from edlpipe_pathfinder.aero import pathfinder_table4, sphere_cone_70deg

R_SITE_M = 3389.715e3
ATOL = (1e-4, 1e-12, 1e-12, 1e-7, 1e-11, 1e-11)


def _atmosphere():
    h = np.linspace(-5e3, 130e3, 541)
    return TabulatedAtmosphere(h, 0.0176 * np.exp(-h / 11.0e3), 240.0 - 0.4e-3 * h)


def _model(alpha=0.0, gravity=None, rarefied=True, mach=None, atmosphere=None, aero=None, **kw):
    aero = aero or pathfinder_table4()
    chute = Parachute(0.5, 127.6, 172.2, 172.7, 2.0)
    segs = [FlightSegment(0.0, 172.2, 585.3, 5.526, aero), FlightSegment(172.2, 192.1, 585.3, 5.526, aero, True),
            FlightSegment(192.1, 297.0, 520.9, 5.526, aero, True)]
    return FlightModel(segs, atmosphere or _atmosphere(), gravity or J2Gravity(), planet.OMEGA_MARS_RAD_S,
                       R_SITE_M, parachute=chute, alpha_rad=alpha, rarefied=rarefied, mach_for_aero=mach, **kw)


def _entry():
    lat = np.radians(22.6303)
    V, g, psi = d3.inertial_to_relative(3522.2e3, lat, 7264.2, np.radians(14.0614),
                                        d3.azimuth_to_heading(np.radians(253.1481)), planet.OMEGA_MARS_RAD_S)
    return np.array([3522.2e3, np.radians(337.9976), lat, V, g, psi])


@pytest.fixture(scope="module")
def trajectory():
    """States along the entry (FlightModel.propagate: solve_ivp over the numpy right-hand side)."""
    t = np.linspace(0.0, 296.0, 75)
    return t, _model().propagate(_entry(), 0.0, t).X


def _fd_close(Pa, Pb, X1, X0, min_step=0.0):
    """Two forward-difference STMs agree to 2e-5 of each column's largest entry plus 16 ulps of each state over
    the column's step (the round-off of (X_i(x + h_j) - X_i(x)) / h_j)."""
    from edlpipe.science.stm import fd_step_sizes

    noise = 16.0 * np.spacing(np.abs(X1))[:, None] / fd_step_sizes(X0, min_step=min_step)[None, :]
    excess = np.abs(Pa - Pb) - (2e-5 * np.max(np.abs(Pb), axis=0) + noise)
    assert np.all(excess <= 0.0), np.unravel_index(np.argmax(excess), excess.shape)


def _compare_pointwise(fm, t, X):
    cfm = fm.compiled()
    assert cfm is not None
    worst = 0.0
    for ti, xi in zip(t, X):
        for seg in range(len(fm.segments)):
            a, b = cfm.rhs(ti, xi, seg), fm.rhs(ti, xi, seg)
            worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))))
        D, A = cfm.specific_forces(ti, xi)
        q, cd, ca, m = fm.aero_terms(ti, xi)
        assert cfm.axial_acceleration(ti, xi) == A
        stack = xi[:, None] + np.outer(np.eye(len(xi))[0] * 10.0, [1.0, -1.0, 0.0])  # a stack at one time
        np.testing.assert_array_equal(cfm.axial_acceleration(ti, stack),
                                      [cfm.axial_acceleration(ti, c) for c in stack.T])
        assert D == pytest.approx(q * cd / m, rel=1e-14, abs=1e-300)
        assert A == pytest.approx(q * ca / m, rel=1e-14, abs=1e-300)
    assert worst <= 1e-14


@pytest.mark.parametrize("case", ["table4_rarefied", "continuum", "alpha_history", "fixed_mach", "central",
                                  "sphere_cone_70deg", "sphere_cone_70deg_scaled"])
def test_rhs_and_forces_equal_numpy(case, trajectory):
    t, X = trajectory
    alpha = AlphaHistory([0.0, 100.0, 300.0], np.radians([0.0, 6.0, 2.0])) if case == "alpha_history" else 0.02
    # the shipped database (issue 13): Newtonian rows below Mach 9.4, bridge from Kn 0.01; scaled = the simulated
    # truth's kind of database bias (ca_scale multiplies the rows before the polynomials are built)
    aero = {"sphere_cone_70deg": lambda: sphere_cone_70deg(),
            "sphere_cone_70deg_scaled": lambda: sphere_cone_70deg(ca_scale=1.02, reference_area_m2=5.5155)}.get(
        case, lambda: None)()
    fm = _model(alpha=alpha, rarefied=case != "continuum", mach=8.0 if case == "fixed_mach" else None,
                gravity=CentralGravity() if case == "central" else None, aero=aero)
    _compare_pointwise(fm, t, X)


def test_shipped_pathfinder_filter_model_packs(trajectory, monkeypatch):
    """The shipped Pathfinder EKF's flight model (sphere_cone_70deg, 7 states, time registration) packs, so the
    filter runs compiled, and its transitions equal the numpy path's."""
    t, X = trajectory
    reg = (np.linspace(0.0, 171.0, 400), np.linspace(125e3, 9e3, 400))
    fm = _model(aero=sphere_cone_70deg(), density_bias_time_s=None, registration=reg)
    assert fm.compiled() is not None
    X7 = np.column_stack([X, np.full(len(X), 0.05)])
    jit = fm.transition_function(rtol=1e-10, atol=ATOL + (1e-12,), min_step=[0.0] * 6 + [1e-4])
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = fm.transition_function(rtol=1e-10, atol=ATOL + (1e-12,), min_step=[0.0] * 6 + [1e-4])
    for i in (3, 20, 38, 43):  # rarefied top, the bridge, the pulse (Newtonian rows), the cut
        X1a, Pa = jit(t[i], t[i] + 1.0, X7[i])
        X1b, Pb = ref(t[i], t[i] + 1.0, X7[i])
        np.testing.assert_allclose(X1a, X1b, rtol=1e-12, atol=1e-12)
        _fd_close(Pa, Pb, X1b, X7[i], [0.0] * 6 + [1e-4])


@pytest.mark.parametrize("tau", [None, 50.0])
def test_density_bias_and_time_registration_equal_numpy(trajectory, monkeypatch, tau):
    """The 7-row state (density bias b: rho exp(b) in q and the Knudsen number, drift -b/tau or none) and the
    time-registered density (h_reg(t) up to its last time, a breakpoint) on both paths."""
    t, X = trajectory
    reg = (np.linspace(0.0, 171.0, 400), np.linspace(125e3, 9e3, 400) + 300.0 * np.sin(np.linspace(0, 9, 400)))
    fm = _model(density_bias_time_s=tau, registration=reg)
    X7 = np.column_stack([X, np.linspace(-0.3, 0.4, len(X))])
    _compare_pointwise(fm, t, X7)
    assert 171.0 in fm.compiled().breakpoints
    jit = fm.transition_function(rtol=1e-10, atol=ATOL + (1e-12,), min_step=[0.0] * 6 + [1e-4])
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = fm.transition_function(rtol=1e-10, atol=ATOL + (1e-12,), min_step=[0.0] * 6 + [1e-4])
    for i in (5, 30, 42, 43, 60):
        X1a, Pa = jit(t[i], t[i] + 1.0, X7[i])
        X1b, Pb = ref(t[i], t[i] + 1.0, X7[i])
        assert Pa.shape == (7, 7)
        np.testing.assert_allclose(X1a, X1b, rtol=1e-12, atol=1e-12)
        _fd_close(Pa, Pb, X1b, X7[i], [0.0] * 6 + [1e-4])


def test_transitions_equal_numpy(trajectory, monkeypatch):
    t, X = trajectory
    fm = _model()
    jit = fm.transition_function(rtol=1e-10, atol=ATOL)
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = fm.transition_function(rtol=1e-10, atol=ATOL)
    monkeypatch.delenv("EDLPIPE_JIT")
    cases = [(ti, ti + dt) for ti in t[:-1:6] for dt in (1 / 32, 1.0, 4.0)] + [(171.0, 175.0), (190.0, 193.0)]
    for (a, b), xi in zip(cases, np.repeat(X[:-1:6], 3, axis=0).tolist() + [X[43].tolist(), X[48].tolist()]):
        X1a, Pa = jit(a, b, np.array(xi))
        X1b, Pb = ref(a, b, np.array(xi))
        np.testing.assert_allclose(X1a, X1b, rtol=1e-12, atol=1e-12)
        # forward differences with a 1e-4 m step on r ~ 3.4e6 m carry ~1e-5 relative noise on either path
        _fd_close(Pa, Pb, X1b, np.array(xi))
        np.testing.assert_array_equal(Pa[:, 1], np.eye(6)[1])  # the longitude's column: exact


def test_compiled_batched_propagation_equals_numpy(trajectory):
    from edlpipe.science.stm import propagate_batched

    t, X = trajectory
    fm = _model()
    stack = X[10] + np.diag(np.full(6, 1e-4))
    seg = lambda tm: int(fm.segment_index(tm))  # noqa: E731
    ref = propagate_batched(fm.rhs, 100.0, 180.0, stack, breakpoints=fm.breakpoints(), segment_of=seg, rtol=1e-10,
                            atol=ATOL)
    out = fm.compiled().propagate_stack(100.0, 180.0, stack, 1e-10, ATOL)
    # 80 s over two breakpoints, thousands of steps: rounding-level differences of the error norm can move a
    # step-size decision, so the paths agree to the integrator's accuracy (rtol 1e-10 per step), not to 1e-12
    np.testing.assert_allclose(out, ref, rtol=1e-8)


@pytest.mark.parametrize("t0", [0.0, 150.0])
def test_compiled_propagate_with_dense_output_equals_solve_ivp(monkeypatch, t0):
    """FlightModel.propagate (the nominal trajectory): the compiled DOP853 takes scipy's steps and evaluates
    its dense output; forward and backward from t0, across the inflation and segment breakpoints.

    The error estimate is a difference of two high-order sums that cancel to ~1e-8 of their terms, so its
    rounding (numpy's dot against the kernel's loop) moves the step sizes at that level and, over many steps,
    the step sequences drift apart; the states then differ by less than either path's own integration error
    (measured against rtol 1e-12), which is what "equal" can mean here."""
    t_eval = np.arange(0.0, 296.0, 0.125)
    X0 = _entry() if t0 == 0.0 else _model().propagate(_entry(), 0.0, [t0], rtol=1e-10).X[0]
    jit = _model().propagate(X0, t0, t_eval, rtol=1e-8)
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = _model().propagate(X0, t0, t_eval, rtol=1e-8)
    truth = _model().propagate(X0, t0, t_eval, rtol=1e-12)
    assert jit.pieces == ref.pieces
    assert all(abs(len(a) - len(b)) <= 1 for a, b in zip(jit.steps, ref.steps))
    np.testing.assert_allclose(jit.steps[0][:4], ref.steps[0][:4], rtol=1e-6)  # the same first steps

    def dev(a, b):
        return np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-3), axis=0)

    assert np.all(dev(jit.X, ref.X) <= dev(ref.X, truth.X) + 1e-12), (dev(jit.X, ref.X), dev(ref.X, truth.X))
    assert np.all(dev(jit.X, truth.X) < 1e-6)


def test_model_that_does_not_pack_uses_numpy(monkeypatch):
    class ExpAtmosphere:  # not tabular: no kernel_tables()
        def density(self, alt_m):
            return 0.0176 * np.exp(-np.asarray(alt_m, float) / 11e3)

        def sound_speed(self, alt_m):
            return np.full(np.shape(alt_m), 230.0)

    fm = _model(atmosphere=ExpAtmosphere())
    assert fm.compiled() is None
    X1, Phi = fm.transition_function(rtol=1e-10, atol=ATOL)(0.0, 0.5, _entry())
    assert np.all(np.isfinite(Phi)) and X1[0] < _entry()[0]
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    assert _model().compiled() is None


def _filter(fm, seed=3):
    """A Pathfinder-like filter: 1 Hz accelerometer to 171 s, then the 1 Hz altimeter; RTS smoother."""
    rng = np.random.default_rng(seed)
    X0 = _entry()
    P0 = np.diag([1700.0, 1.7e-4, 7e-4, 0.7, 3.5e-4, 3.5e-4]) ** 2
    X_true = X0 + np.sqrt(np.diag(P0)) * rng.standard_normal(6)
    cfm = fm.compiled()
    axial = cfm.axial_acceleration if cfm is not None else fm.axial_acceleration
    dln = lambda alt: fm.atmosphere.log_density(alt + 0.5) - fm.atmosphere.log_density(alt - 0.5)  # noqa: E731
    acc = AxialAcceleration(axial, fm.r_ref_m, dlnrho_dh=dln, sigma_m_s2=0.0147)
    alt = RadarAltimeter(R_SITE_M, 0.3, 1.0)
    t_acc, t_alt = np.arange(1.0, 171.0, 1.0), np.arange(277.0, 296.5, 1.0)
    with pytest.MonkeyPatch.context() as mp:  # the same truth and noise for both paths
        mp.setenv("EDLPIPE_JIT", "0")
        truth = dict(zip(np.concatenate([t_acc, t_alt]),
                         _model().propagate(X_true, 0.0, np.concatenate([t_acc, t_alt])).X))
        noise = rng.standard_normal((t_acc.size + t_alt.size, 2))
        obs = [kf.Observation(t, acc.h(t, truth[t]) + 0.0147 * noise[i, :1], acc.h, acc.H, acc.R(t), "acc",
                              acc.names) for i, t in enumerate(t_acc)]
        obs += [kf.Observation(t, alt.h(t, truth[t]) + [0.3, 1.0] * noise[t_acc.size + i], alt.h, alt.H, alt.R(t),
                               "alt", alt.names) for i, t in enumerate(t_alt)]
    q = lambda ta, tb, X, Phi: kf.process_noise((0, 0, 0, 1.0, 0, 0), tb - ta, Phi)  # noqa: E731
    return kf.run_filter(0.0, X0, P0, obs, fm.transition_function(rtol=1e-10, atol=ATOL), q=q, iterations=2,
                         smoother=True, extra_times=np.arange(0.0, 296.0, 0.5))


def test_filter_and_smoother_equal_numpy_within_005_sigma(monkeypatch):
    jit = _filter(_model())
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = _filter(_model())
    sig = np.sqrt(np.einsum("kii->ki", ref.P_smooth))
    dev = np.abs(jit.X_smooth - ref.X_smooth) / sig
    assert dev.max() < 0.05, dev.max()
    np.testing.assert_allclose(np.sqrt(np.einsum("kii->ki", jit.P_smooth)), sig, rtol=5e-3)
    nis_j = np.array([r["nis"] for r in jit.innovations])
    nis_r = np.array([r["nis"] for r in ref.innovations])
    # absolute 1e-4 on a chi-square of mean m: an NIS near zero (a tiny innovation) carries the estimate's
    # rounding-level differences (seen 6e-6 at an NIS of 0.005) relative to itself
    np.testing.assert_allclose(nis_j, nis_r, rtol=1e-3, atol=1e-4)
