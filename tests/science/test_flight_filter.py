"""The 3-DOF EKF in one compiled loop (edlpipe.science.flight_filter) equals the Python driver (kalman.run_filter).

Case: a Pathfinder-like flight model that packs (the shipped sphere_cone_70deg database, J2 gravity, parachute,
the 7-state density bias and time-registered density), the Pathfinder accelerometer (noise per gain state, a
relative part) and radar altimeter models bound as the ``ekf`` stage binds them, every process-noise term of the
stage (q_diag from q_start_s, the bias's random walk, drag-proportional noise, bias impulses), the iterated update
and the RTS smoother; measurements simulated from a perturbed truth.

Tolerances: both drivers use the same compiled transition and filter-core kernels and the same formulas in the
same order, so with one linearisation per update and no spectral process noise the results are bit for bit the
same. The iterated update's residual z - h(X_i) - H_i (X^- - X_i) and the integrated noise (Phi q Phi^T + q) dt / 2
are numpy products in the Python driver and loops in the kernel; they round differently, and an ulp of the radius moves the forward-difference STM by ~1e-5 (its 1e-4 m step on a
3.4e6 m radius), so there the paths agree within the issue's 0.05 sigma for estimates (seen: 9e-3) and 2e-3 for
sigmas (seen: 4.4e-4). On the real Pathfinder record the smoothed radius just before the altimeter's first fix
moves by up to ~0.06 sigma between the two, as it does in the Python driver itself for a 1e-9 m change of the
initial radius (/work/notes/issue-15.md, section ekf2).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from edlpipe.science import dynamics3dof as d3
from edlpipe.science import kalman as kf
from edlpipe.science import planet
from edlpipe.science.flight_filter import FlightProcessNoise, compiled_filter_forms
from edlpipe.science.flight_model import FlightModel, FlightSegment, Parachute, TabulatedAtmosphere
from edlpipe.science.gravity import J2Gravity
from edlpipe.science.measurements import AxialAcceleration, RadarAltimeter
from edlpipe.stages import kalman as sk
from edlpipe_pathfinder.aero import sphere_cone_70deg
from edlpipe_pathfinder.measurements import PathfinderAccelAxial, PathfinderRadarAltimeter

R_SITE_M = 3389.715e3


def _model():
    h = np.linspace(-5e3, 130e3, 541)
    atm = TabulatedAtmosphere(h, 0.0176 * np.exp(-h / 11.0e3), 240.0 - 0.4e-3 * h)
    aero = sphere_cone_70deg()
    segs = [FlightSegment(0.0, 172.2, 585.3, 5.526, aero), FlightSegment(172.2, 192.1, 585.3, 5.526, aero, True),
            FlightSegment(192.1, 297.0, 520.9, 5.526, aero, True)]
    reg = (np.linspace(0.0, 171.0, 400), np.linspace(125e3, 9e3, 400))
    return FlightModel(segs, atm, J2Gravity(), planet.OMEGA_MARS_RAD_S, R_SITE_M,
                       parachute=Parachute(0.5, 127.6, 172.2, 172.7, 2.0), alpha_rad=0.0, registration=reg)


def _entry():
    lat = np.radians(22.6303)
    V, g, psi = d3.inertial_to_relative(3522.2e3, lat, 7264.2, np.radians(14.0614),
                                        d3.azimuth_to_heading(np.radians(253.1481)), planet.OMEGA_MARS_RAD_S)
    return np.array([3522.2e3, np.radians(337.9976), lat, V, g, psi])


@pytest.fixture(scope="module")
def case():
    """Flight model, nominal epochs, prior, instrument datasets simulated from a perturbed truth, models."""
    fm = _model()
    rng = np.random.default_rng(11)
    X0 = _entry()
    P0 = np.diag([1700.0, 1.7e-4, 7e-4, 0.7, 3.5e-4, 3.5e-4]) ** 2
    X_true = X0 + np.sqrt(np.diag(P0)) * rng.standard_normal(6)
    t_acc = np.arange(0.5, 171.0, 0.5)
    t_alt = np.arange(277.0, 296.5, 1.0)
    t_all = np.concatenate([t_acc, t_alt])
    truth = fm.propagate(X_true, 0.0, t_all).X
    cfm = fm.compiled()
    assert cfm is not None
    # a density 5 % above the model's (the bias state has something to find)
    a = 1.05 * np.array([cfm.axial_acceleration(t, x) for t, x in zip(t_acc, truth[:t_acc.size])])
    accel = pd.DataFrame({"t_s": t_acc, "a_z_m_s2": a * (1.0 + 0.002 * rng.standard_normal(t_acc.size))
                          + 1e-4 * rng.standard_normal(t_acc.size), "flag": 0})
    xa = truth[t_acc.size:]
    altimeter = pd.DataFrame({"t_s": t_alt, "h_agl_m": xa[:, 0] - R_SITE_M + 0.3 * rng.standard_normal(t_alt.size),
                              "hdot_m_s": -xa[:, 3] * np.sin(xa[:, 4]) + rng.standard_normal(t_alt.size), "flag": 0})
    models = [PathfinderAccelAxial(t_start_s=0.0, t_end_s=171.0, gain_switch_times_s=(20.0, 60.0),
                                   sigma_gain_m_s2=(1e-4, 1e-3, 0.02), sigma_relative=0.002),
              PathfinderRadarAltimeter(t_start_s=277.0, t_end_s=297.0)]
    t_nom = np.arange(0.0, 296.0, 0.5)
    return fm, t_nom, X0, P0, models, {"accel": accel, "altimeter": altimeter}


def _reconstruct(case, driver, **kw):
    fm, t_nom, X0, P0, models, inputs = case
    opts = dict(X0=X0, P0=P0, iterations=2, smoother=True, q_diag=(0.0, 0.0, 0.0, 0.5, 2.4e-4, 0.0), q_start_s=171.0,
                drag_noise=[[0.0, 0.001], [171.0, 0.0]], drag_noise_time_s=50.0, density_bias=(0.25, 1e-3),
                density_bias_jumps=[[171.0, 0.25], [172.2, 0.2]], driver=driver)
    opts.update(kw)
    return sk.reconstruct(fm, t_nom, np.vstack([X0] * len(t_nom)), models, inputs, **opts)


def _columns(res):
    return pd.DataFrame(kf.innovation_columns(res.innovations))


@pytest.mark.parametrize("options, exact", [
    ({"iterations": 1, "q_mode": "per_step", "drag_noise": []}, True),
    ({"iterations": 1, "density_bias": None, "q_diag": (0.0,) * 6}, True),
    ({"iterations": 1}, False),  # the spectral Q's Phi q Phi^T: numpy's matmul against the kernel's loops
    ({}, False),  # iterations = 2
])
def test_compiled_loop_equals_python_driver(case, options, exact):
    jit = _reconstruct(case, "auto", **options)
    ref = _reconstruct(case, "python", **options)
    assert isinstance(jit.innovations, kf.InnovationTable)  # it ran compiled
    assert isinstance(ref.innovations, list)
    np.testing.assert_array_equal(jit.t, ref.t)
    ij, ir = _columns(jit), _columns(ref)
    assert len(ij) == len(ir) == len(jit.innovations) > 300
    assert set(ij["measurement"]) == {"pathfinder_accel_axial", "pathfinder_radar_altimeter"}
    for col in ("t_s", "measurement", "component", "z"):
        assert (ij[col] == ir[col]).all(), col
    row_j, row_r = jit.innovations[3], ref.innovations[3]  # the table's rows are the driver's dicts
    assert row_j.keys() == row_r.keys() and row_j["component"] == row_r["component"] == "axial_accel"
    if exact:  # the same formulas in the same order: bit for bit
        for name in ("X_prior", "P_prior", "X_post", "P_post", "Phi", "X_smooth", "P_smooth"):
            np.testing.assert_array_equal(getattr(jit, name), getattr(ref, name), err_msg=name)
        pd.testing.assert_frame_equal(ij, ir)
        return
    # numpy's products (the iterated residual's H (X^- - X_i), Phi q Phi^T) round otherwise than the kernel's loops,
    # and an ulp of the radius moves the forward-difference STM by ~1e-5 (its 1e-4 m step): seen 9e-3 sigma,
    # sigmas 4.4e-4
    for est, cov in (("X_post", "P_post"), ("X_prior", "P_prior"), ("X_smooth", "P_smooth")):
        sig = np.sqrt(np.einsum("kii->ki", getattr(ref, cov)))
        dev = np.abs(getattr(jit, est) - getattr(ref, est)) / sig
        assert dev.max() < 0.05, (est, dev.max())
        np.testing.assert_allclose(np.sqrt(np.einsum("kii->ki", getattr(jit, cov))), sig, rtol=2e-3, err_msg=cov)
    for col in ("h", "innovation_sigma", "nis"):
        np.testing.assert_allclose(ij[col], ir[col], rtol=1e-3, err_msg=col)


def test_reference_path_and_models_without_a_compiled_form_run_the_python_driver(case, monkeypatch):
    fm, *_, models, _ = case

    class NoForm(PathfinderRadarAltimeter):
        kernel_form = None

    res = _reconstruct(case, "auto", iterations=1)
    assert isinstance(res.innovations, kf.InnovationTable)
    alt = NoForm(t_start_s=277.0, t_end_s=297.0)
    plain = _reconstruct(case[:4] + ([models[0], alt],) + case[5:], "auto", iterations=1)
    assert isinstance(plain.innovations, list)  # the Python driver
    np.testing.assert_allclose(plain.X_smooth, res.X_smooth, rtol=1e-9)
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = _reconstruct((_model(),) + case[1:], "auto", iterations=1)
    assert isinstance(ref.innovations, list)
    sig = np.sqrt(np.einsum("kii->ki", ref.P_smooth))
    assert (np.abs(ref.X_smooth - res.X_smooth) / sig).max() < 0.05


def test_compiled_forms_only_for_the_filters_own_flight_model(case):
    fm = case[0]
    cfm = fm.compiled()
    dln = lambda alt: 0.0  # noqa: E731
    own = AxialAcceleration(cfm.axial_acceleration, fm.r_ref_m, numerical=True)
    other = AxialAcceleration(fm.axial_acceleration, fm.r_ref_m, numerical=True)  # the numpy model: not the loop's
    local = AxialAcceleration(cfm.axial_acceleration, fm.r_ref_m, dlnrho_dh=dln)
    assert compiled_filter_forms([own, RadarAltimeter(R_SITE_M)], cfm.axial_acceleration, dln) is not None
    assert compiled_filter_forms([other], cfm.axial_acceleration, dln) is None
    assert compiled_filter_forms([local], cfm.axial_acceleration, dln) is not None
    assert compiled_filter_forms([local], cfm.axial_acceleration, lambda alt: 0.0) is None
    assert compiled_filter_forms([object()], cfm.axial_acceleration, dln) is None


def test_kernel_form_noise_equals_R_per_sample():
    acc = AxialAcceleration(lambda t, X: 1.0, 0.0, scale_height_m=1e4, sigma_m_s2=0.01, sigma_after_m_s2=0.9,
                            t_switch_s=171.4, gain_switch_times_s=(5.7, 27.0, 44.0),
                            sigma_gain_m_s2=(1e-5, 2e-5, 1e-3, 0.05), sigma_relative=0.003)
    t = np.array([0.0, 5.7, 5.71, 30.0, 44.0, 100.0, 171.4, 200.0])
    z = np.linspace(-3.0, 40.0, t.size)[:, None]
    R = acc.kernel_form().noise(t, z)
    assert R.shape == (t.size, 1, 1)
    np.testing.assert_array_equal(R, np.stack([acc.R(ti, zi) for ti, zi in zip(t, z)]))
    np.testing.assert_array_equal(acc.kernel_form().noise(t), np.stack([acc.R(ti) for ti in t]))
    plain = AxialAcceleration(lambda t, X: 1.0, 0.0, scale_height_m=1e4, sigma_m_s2=0.02)
    np.testing.assert_array_equal(plain.kernel_form().noise(t, z), np.stack([plain.R(ti, zi) for ti, zi in zip(t, z)]))
    for comps in (("altitude", "altitude_rate"), ("altitude_rate",)):
        alt = RadarAltimeter(R_SITE_M, 0.3, 1.2, components=comps)
        np.testing.assert_array_equal(alt.kernel_form().noise(t), np.stack([alt.R(ti) for ti in t]))


@pytest.mark.parametrize("mode", ["spectral_density", "per_step"])
def test_process_noise_terms(mode):
    """FlightProcessNoise: q_diag only after q_start_s (the part of a step after it, for a density), the bias's
    random walk, drag-proportional noise 2 tau (f D/m)^2 on V_r, impulses inside (t_a, t_b]."""
    Phi = np.eye(7)
    q = FlightProcessNoise(7, (0.0, 0.0, 0.0, 0.5, 0.0, 0.0), mode, 100.0, 1e-3, (np.array([0.0, 50.0]),
                           np.array([0.01, 0.0])), 20.0, lambda t, X: 3.0, [(101.0, 0.2)])
    assert q.active
    Q = q(10.0, 11.0, np.zeros(7), Phi)
    assert Q[3, 3] == pytest.approx(2 * 20.0 * (0.01 * 3.0) ** 2)  # over 1 s: the same for both modes
    assert Q[6, 6] == pytest.approx(1e-3)
    Q = q(99.5, 101.0, np.zeros(7), Phi)
    # a density: 0.5 over the 1 s after q_start_s; per step: 0.5 at the epoch; the jump at 101 s is inside
    assert Q[3, 3] == pytest.approx(0.5)
    assert Q[6, 6] == pytest.approx(1e-3 * 1.5 + 0.2 ** 2)
    assert q(101.0, 102.0, np.zeros(7), Phi)[6, 6] == pytest.approx(1e-3)
    assert not FlightProcessNoise(6, (0.0,) * 6, mode, None, 0.0, None, 1.0, None, [(5.0, 1.0)]).active
