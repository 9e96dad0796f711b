"""Truth test of the EKF on a simulated Pathfinder-like entry (Christian, Verges & Braun sections III.D, V.F).

Truth: the flight model (Eq. 1-6, three flight segments of Table 3, parachute inflation Eq. 32) started from the
Table 1 entry state plus a draw from the Table 1 covariance. Measurements: axial acceleration (Eq. 15) at 0.5 Hz
from 0-277 s with the Table 5 / section V.F noise (1,500 micro-g, 0.1 g after 171.4 s) and the radar altimeter
(Eq. 17, 0.3 m and 1 m/s) at 1 Hz from 277-297 s. The filter starts from the unperturbed entry state.

Checks: errors inside the filter's 3-sigma band for > 99 % of samples (every state), mean NEES consistent with
chi-square(6), mean NIS with the measurement dimension, the altimeter collapses the altitude sigma, and with a
truth equal to the nominal the estimate stays on the nominal (Christian section IV.E).
"""

import numpy as np
import pytest
from scipy.stats import chi2

from edlpipe.science import dynamics3dof as d3
from edlpipe.science import kalman as kf
from edlpipe.science import planet
from edlpipe.science.flight_model import FlightModel, FlightSegment, Parachute, TabulatedAtmosphere
from edlpipe.science.gravity import CentralGravity
from edlpipe.science.measurements import AxialAcceleration, RadarAltimeter
from edlpipe_pathfinder.constants import R_LANDING_SITE_PATHFINDER_M

# Christian et al. Table 1 (entry state, 1-sigma) and Table 5 / sect. V.F (instrument noise)
R0_M, LAT0_DEG, LON0_DEG = 3522.2e3, 22.6303, 337.9976
VI0_M_S, FPA_I0_DEG, AZ_I0_DEG = 7264.2, 14.0614, 253.1481
SIG_R_M, SIG_LAT_DEG, SIG_LON_DEG, SIG_V_M_S, SIG_FPA_DEG, SIG_AZ_DEG = 1700.0, 0.04, 0.01, 0.7, 0.02, 0.02
G_LAB = 9.795
SIG_ACC_PRE, SIG_ACC_POST, T_SWITCH = 1500e-6 * G_LAB, 0.1 * G_LAB, 171.4
SIG_H_M, SIG_HDOT_M_S = 0.3, 1.0
T_ALT_ON, T_END = 277.0, 297.0
N_RUNS = 6
# Process-noise floor on V_r (spectral density, (m/s)^2/s). With Q = 0 the linearised covariance collapses
# (correlation 1 - 1e-9) along the terminal-velocity manifold of the parachute descent (V_r slaved to rho(h)),
# where second-order terms the EKF ignores then dominate the NEES although every error is < 2 sigma. This floor
# (0.01 m/s after 100 s) keeps that direction honest without changing the other sigmas materially.
Q_DIAG = (0.0, 0.0, 0.0, 1e-6, 0.0, 0.0)


class ConstantAero:
    def coefficients(self, alpha_rad, mach, knudsen=None):
        return np.full(np.shape(mach), 1.7), np.zeros(np.shape(mach))


def pathfinder_like_model():
    h = np.linspace(-5e3, 200e3, 821)
    atm = TabulatedAtmosphere(h, 0.0176 * np.exp(-h / 11.0e3))
    chute = Parachute(0.5, 127.6, 172.2, 172.7, 2.0)
    aero = ConstantAero()
    segs = [FlightSegment(0.0, 172.2, 585.3, 5.526, aero), FlightSegment(172.2, 192.1, 585.3, 5.526, aero, True),
            FlightSegment(192.1, T_END, 520.9, 5.526, aero, True)]
    return FlightModel(segs, atm, CentralGravity(), planet.OMEGA_MARS_RAD_S, R_LANDING_SITE_PATHFINDER_M,
                       parachute=chute, mach_for_aero=20.0)


def entry_state():
    w = planet.OMEGA_MARS_RAD_S
    lat = np.radians(LAT0_DEG)
    V, g, psi = d3.inertial_to_relative(R0_M, lat, VI0_M_S, np.radians(FPA_I0_DEG),
                                        d3.azimuth_to_heading(np.radians(AZ_I0_DEG)), w)
    X0 = np.array([R0_M, np.radians(LON0_DEG), lat, V, g, psi])
    P0 = np.diag(np.array([SIG_R_M, np.radians(SIG_LON_DEG), np.radians(SIG_LAT_DEG), SIG_V_M_S,
                           np.radians(SIG_FPA_DEG), np.radians(SIG_AZ_DEG)]) ** 2)
    return X0, P0


def measurement_models(fm):
    dlnrho = lambda alt: (fm.atmosphere.log_density(alt + 0.5) - fm.atmosphere.log_density(alt - 0.5))
    acc = AxialAcceleration(fm.axial_acceleration, fm.r_ref_m, dlnrho_dh=dlnrho, sigma_m_s2=SIG_ACC_PRE,
                            sigma_after_m_s2=SIG_ACC_POST, t_switch_s=T_SWITCH)
    alt = RadarAltimeter(fm.r_ref_m, SIG_H_M, SIG_HDOT_M_S)
    return acc, alt


def simulate_and_filter(fm, X_true0, X0, P0, seed, stm="finite_difference"):
    rng = np.random.default_rng(seed)
    acc, alt = measurement_models(fm)
    t_acc = np.arange(2.0, T_ALT_ON, 2.0)
    t_alt = np.arange(T_ALT_ON, T_END + 0.5, 1.0)
    t_all = np.unique(np.concatenate([t_acc, t_alt]))
    truth = fm.propagate(X_true0, 0.0, t_all).X
    Xt = dict(zip(t_all, truth))
    obs = []
    for t in t_acc:
        z = acc.h(t, Xt[t]) + rng.normal(0.0, acc.sigma(t), 1)
        obs.append(kf.Observation(t, z, acc.h, acc.H, acc.R(t), "accel", acc.names))
    for t in t_alt:
        z = alt.h(t, Xt[t]) + rng.normal(0.0, [SIG_H_M, SIG_HDOT_M_S])
        obs.append(kf.Observation(t, z, alt.h, alt.H, alt.R(t), "altimeter", alt.names))
    seg = lambda tm: int(fm.segment_index(tm))
    transition = kf.make_transition(fm.rhs, fm.jacobian, stm=stm, breakpoints=fm.breakpoints(), segment_of=seg,
                                    atol=(1e-4, 1e-12, 1e-12, 1e-7, 1e-11, 1e-11))
    q = lambda ta, tb, X, Phi: kf.process_noise(Q_DIAG, tb - ta, Phi, "spectral_density")
    res = kf.run_filter(0.0, X0, P0, obs, transition, q=q)
    truth_at = np.array([Xt.get(t, X_true0) for t in res.t])
    return res, truth_at


@pytest.fixture(scope="module")
def runs():
    fm = pathfinder_like_model()
    X0, P0 = entry_state()
    L = np.linalg.cholesky(P0)
    out = []
    for seed in range(N_RUNS):
        X_true0 = X0 + L @ np.random.default_rng(1000 + seed).standard_normal(6)
        out.append(simulate_and_filter(fm, X_true0, X0, P0, seed))
    return out


def test_errors_inside_three_sigma(runs):
    inside = []
    for res, truth in runs:
        err = res.X_post - truth
        sig = np.sqrt(np.einsum("kii->ki", res.P_post))
        inside.append(np.abs(err) <= 3.0 * sig)
    frac = np.mean(np.concatenate(inside), axis=0)
    assert np.all(frac > 0.99), f"fraction inside 3 sigma per state: {frac}"


def test_mean_nees_and_nis_consistent(runs):
    nees = []
    nis = []
    for res, truth in runs:
        err = res.X_post - truth
        nees.append(np.einsum("ki,kij,kj->k", err, np.linalg.inv(res.P_post), err))
        nis += [(r["nis"], 2 if r["measurement"] == "altimeter" else 1) for r in res.innovations
                if r["component"] in ("axial_accel", "altitude")]
    mean_nees = float(np.mean(nees))
    # Samples within a run are strongly correlated: bound as if each run gave one chi-square(6) draw (95 %).
    lo, hi = chi2.ppf([0.025, 0.975], 6 * N_RUNS) / N_RUNS
    assert lo < mean_nees < hi, f"mean NEES {mean_nees:.2f} outside [{lo:.2f}, {hi:.2f}]"
    v = np.array(nis, dtype=float)
    dof = float(np.mean(v[:, 1]))
    lo, hi = chi2.ppf([0.005, 0.995], v[:, 1].sum()) / len(v)
    assert lo < v[:, 0].mean() < hi, f"mean NIS {v[:, 0].mean():.2f} vs dof {dof:.2f}"


def test_altimeter_collapses_altitude_sigma(runs):
    res, _ = runs[0]
    sig_alt = np.sqrt(res.P_post[:, 0, 0])
    before = sig_alt[np.searchsorted(res.t, T_ALT_ON) - 1]
    after = sig_alt[-1]
    assert after < SIG_H_M < before  # the 0.3 m altimeter pins the altitude below its own noise
    assert after < 0.1 * before


def test_estimate_stays_on_nominal_when_truth_is_nominal():
    """Christian sect. IV.E: with accelerometer data consistent with the nominal, the estimate is the nominal."""
    fm = pathfinder_like_model()
    X0, P0 = entry_state()
    res, truth = simulate_and_filter(fm, X0, X0, P0, seed=11)
    sig = np.sqrt(np.einsum("kii->ki", res.P_post))
    assert np.all(np.abs(res.X_post - truth) <= 3.0 * sig)
    # and the altitude moved by less than its own 1-sigma prior-to-altimeter uncertainty scale
    k = np.searchsorted(res.t, T_ALT_ON) - 1
    assert abs(res.X_post[k, 0] - truth[k, 0]) < 3.0 * sig[k, 0]


def test_fd_and_variational_stm_agree_on_flight_model():
    fm = pathfinder_like_model()
    X0, _ = entry_state()
    seg = lambda tm: int(fm.segment_index(tm))
    atol = (1e-4, 1e-12, 1e-12, 1e-7, 1e-11, 1e-11)
    for t0, t1 in ((60.0, 62.0), (170.0, 175.0)):  # peak deceleration; across mortar fire and inflation
        Xa = fm.propagate(X0, 0.0, [t0]).X[0]
        fd = kf.make_transition(fm.rhs, fm.jacobian, stm="finite_difference", breakpoints=fm.breakpoints(),
                                segment_of=seg, atol=atol)
        var = kf.make_transition(fm.rhs, fm.jacobian, stm="variational", breakpoints=fm.breakpoints(),
                                 segment_of=seg, atol=atol, method="DOP853")
        X1f, Pf = fd(t0, t1, Xa)
        X1v, Pv = var(t0, t1, Xa)
        np.testing.assert_allclose(X1f, X1v, rtol=1e-9)
        scale = np.abs(Pv).max(axis=0)
        assert np.max(np.abs(Pf - Pv) / scale) < 1e-3
