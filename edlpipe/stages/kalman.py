"""The ``ekf`` stage: sequential (iterated) extended Kalman filter and optional RTS smoother over EDL measurements.

Christian, Verges & Braun sections III.B-D and IV.E: the 6-state 3-DOF trajectory (r, theta, phi, V_r, gamma,
psi; gamma positive down inside, :mod:`edlpipe.science.dynamics3dof`) is estimated from the nominal trajectory's
entry state and covariance (Table 1) by processing measurements in time order. The state is propagated with the
nominal flight model (:class:`edlpipe.science.flight_model.FlightModel`, the same segments/atmosphere/aero as the
``nominal_trajectory`` stage); the state transition matrix comes from forward finite differences (section III.B
step rule) or the variational equations (``stm``); updates use the Joseph form (Eq. 21), optionally iterated
(``iterations > 1``, NewSTEP-like, Karlgaard & Tynis 2019). Measurement models are plugins (kind ``measurement``,
one per instrument; e.g. ``pathfinder_accel_axial``, Eq. 15, and ``pathfinder_radar_altimeter``, Eq. 17), each
naming its input slot and active window (Pathfinder: accelerometer 0-277 s, altimeter 277-298 s, section V.F).

Process noise ``q_diag`` (order r, theta, phi, V_r, gamma, psi; SI and radians): with ``q_mode =
"spectral_density"`` the diagonal of the white-noise spectral density Q_c in (unit)^2/s (m^2/s, rad^2/s, rad^2/s,
m^2/s^3, rad^2/s, rad^2/s), integrated over each step; with ``"per_step"`` the diagonal of Q_k in (unit)^2 added at
every epoch (its effect then depends on the measurement rate). ``q_start_s`` restricts it to later times: where
the nominal atmosphere is the deceleration profile itself, the accelerometer has nothing to disagree with, and
noise there only lets the velocity wander; below the cut the exponential segment is a model with real error.

Density bias (``density_bias = true``): a 7th state b = ln(rho / rho_nom), so the filter does not treat the
nominal atmosphere as exact. b scales the flight model's density (dynamics and the axial accelerometer,
dA/db = A): prior 0 +- ``density_bias_sigma``; a random walk with white-noise density
``density_bias_noise_per_s`` (or first-order Gauss-Markov with ``density_bias_time_s``); impulses
``density_bias_jumps`` ([[t_s, sigma], ...]: sigma^2 added to var(b) at t_s, where a new drag-scale error starts,
e.g. the parachute's C_D0). With ``density_registration = "time"`` the density over the pulse is read at the
dead-reckoned altitude it was derived at (the nominal atmosphere's ``t_s``), not at the vehicle's: a profile made
from the accelerometer along the dead-reckoned trajectory knows the density at each time, while its altitude
registration carries the entry state's radius error, and read in altitude it lets the accelerometer "measure" the
altitude to decimetres (:mod:`edlpipe.science.flight_model`). Output columns ``ln_rho_bias`` and
``ln_rho_bias_sigma``. The state layout (r, theta, phi, V_r, gamma, psi, b) is the contract for compiled kernels of
the flight model (``edlpipe.contracts.EKF_DENSITY_BIAS``).

Initial covariance: ``p0_sigma_*`` default to the entry-state model's published 1-sigma (Pathfinder: Christian
Table 1), in its velocity frame. With ``p0_frame = "inertial"`` (Table 1's frame: inertial speed, flight-path angle
and azimuth) they are mapped to the relative state by the Jacobian of Eq. 7-9 at
the initial state; with ``"relative"`` they are taken as sigmas of (r, lon, lat, V_r, gamma, heading) directly.

Outputs: ``trajectory`` (the columns of ``trajectory_nominal`` plus 1-sigma columns, filtered or smoothed
estimate at every epoch = measurement times and nominal output times) and ``innovations`` (``t_s``,
``measurement``, ``component``, ``z``, ``h``, ``innovation``, ``innovation_sigma``, ``nis``; NIS is per update,
repeated on each component row).
"""

from __future__ import annotations

import inspect
from typing import TYPE_CHECKING

import numpy as np

from edlpipe import Input, NamedInputs, Param, Stage, hookimpl
from edlpipe.adapters.flight_model import (ENTRY_STATE_PARAM, FLIGHT_MODEL_PARAMS, flight_model_from_params,
                                           validate_flight_model)
from edlpipe.adapters.trajectory import add_sigma_columns, states_from_trajectory, trajectory_from_states
from edlpipe.contracts import FilterEnvironment, InertialMeasurementModel, RowNoiseMeasurement
from edlpipe.errors import DataError
from edlpipe.schema import Float, ListOf, Tuple
from edlpipe.science import dynamics3dof as d3
from edlpipe.science import kalman as kf
from edlpipe.science.entry_state import SIGMA_KEYS
from edlpipe.science.flight_filter import FlightProcessNoise, compiled_filter_forms
from edlpipe.science.flight_model import DEFAULT_ATOL

BIAS_ATOL = 1e-12
"""Absolute integration tolerance of the density-bias state (dimensionless; b ~ 0.01-0.3)."""

if TYPE_CHECKING:  # imported where used, so that neither CLI start nor a cached run loads them
    import pandas as pd

__all__ = ["relative_covariance_from_sigmas", "reconstruct", "EKF"]


def _environment(fm) -> FilterEnvironment:
    atm = fm.atmosphere  # a TabulatedAtmosphere (flight_model_from_params)
    cfm = fm.compiled()  # the compiled model's one-state functions when it packs (same formulas)
    log_density = cfm.log_density if cfm is not None else atm.log_density
    # ln rho is piecewise linear in the tabulated atmosphere: a +-0.5 m central difference is its local slope.
    dln = lambda alt: float(log_density(alt + 0.5) - log_density(alt - 0.5))  # noqa: E731
    drag = cfm.axial_acceleration if cfm is not None else fm.axial_acceleration
    return FilterEnvironment(drag, dln, atm.density, fm.r_ref_m, fm.omega_rad_s)


def relative_covariance_from_sigmas(X: np.ndarray, sigmas: np.ndarray, omega_rad_s: float,
                                    frame: str = "inertial") -> np.ndarray:
    """Initial covariance of the relative 3-DOF state from uncorrelated 1-sigma values (Christian Table 1).

    Parameters
    ----------
    X : array (6,)
        Relative state (r, theta, phi, V_r, gamma, psi).
    sigmas : array (6,)
        1-sigma of (r m, lat rad, lon rad, speed m/s, flight-path angle rad, azimuth rad); in ``frame``.
    omega_rad_s : float
        Rotation rate for Christian Eq. 7-9.
    frame : {"inertial", "relative"}
        Frame of the speed / flight-path angle / azimuth sigmas.

    Returns
    -------
    P0 : array (6, 6)
    """
    sig = np.asarray(sigmas, float)
    D = np.diag(sig[[0, 2, 1, 3, 4, 5]] ** 2)  # to state order (r, lon, lat, V, gamma, heading)
    if frame == "relative":
        return D
    r, th, ph, V, g, psi = X
    Vi, gi, psii = d3.relative_to_inertial(r, ph, V, g, psi, omega_rad_s)
    p0 = np.array([r, th, ph, Vi, gi, psii])

    def to_rel(p):
        Vr, gr, pr = d3.inertial_to_relative(p[0], p[2], p[3], p[4], p[5], omega_rad_s)
        return np.array([p[0], p[1], p[2], Vr, gr, pr])

    J = np.empty((6, 6))
    steps = np.maximum(1e-3 * np.sqrt(np.diag(D)), 1e-9)
    for j in range(6):
        e = np.zeros(6); e[j] = steps[j]
        d = to_rel(p0 + e) - to_rel(p0 - e)
        d[5] = np.angle(np.exp(1j * d[5]))
        J[:, j] = d / (2 * steps[j])
    return J @ D @ J.T  # heading sigma = azimuth sigma (Eq. 10: d psi / d Az = -1)


def _padded(H, n: int):
    """``H(t, X)`` with zero columns for states the model does not know (the density bias for an altimeter)."""
    def H_n(t, X):
        rows = np.atleast_2d(np.asarray(H(t, X), float))
        if rows.shape[1] == n:
            return rows
        return np.hstack([rows, np.zeros((rows.shape[0], n - rows.shape[1]))])
    return H_n


def _samples(models, inputs, warn=None):
    """Per model: (model, times (N,), z (N, m), R rows (N, m, m) or None, takes_z) of its samples inside its
    window; models with none are dropped (with a warning)."""
    out = []
    for m in models:
        df = inputs.get(m.input)
        label = m.label
        if df is None:
            raise ValueError(f"measurement model {label!r} reads input {m.input!r}, which is not wired to the stage")
        t = m.times(df)
        if len(t) == 0:  # nothing inside the model's window: not an error, but worth a line
            if warn is not None:
                warn(f"measurement model {label!r}: no sample of input {m.input!r} inside its window; it adds "
                     "no update")
            continue
        z = np.atleast_2d(m.values(df).reshape(len(t), -1))
        # a model whose noise depends on the measured value declares R(t, z); one whose noise comes with its data
        # has noise(df) (docs/CONTRACTS.md)
        takes_z = "z" in inspect.signature(m.R).parameters
        rows = m.noise(df) if isinstance(m, RowNoiseMeasurement) else None
        out.append((m, t, z, rows, takes_z))
    return out


def _observations(models, inputs, warn=None, n_states: int = 6) -> list:
    obs = []
    for m, t, z, rows, takes_z in _samples(models, inputs, warn):
        label = m.label
        for i, (ti, zi) in enumerate(zip(t, z)):
            R = rows[i] if rows is not None else m.R(float(ti), z=zi) if takes_z else m.R(float(ti))
            obs.append(kf.Observation(float(ti), zi, m.h, _padded(m.H, n_states), R, label, tuple(m.names)))
    return obs


def _compiled_reconstruct(cfm, bound, forms, inputs, t0, X0, P0, t_nom, noise, *, iterations, smoother, rtol, atol,
                          min_step, warn):
    """:func:`reconstruct` in the compiled loop (:mod:`edlpipe.science.flight_filter`); None if it cannot run."""
    from edlpipe.science.flight_filter import run_compiled_filter

    samples = _samples(bound, inputs, warn)
    form_of = {id(m): f for m, f in zip(bound, forms)}
    models = [s[0] for s in samples]
    m_max = max([form_of[id(m)].m for m in models] + [1])
    ts, idx, zs, Rs = [], [], [], []
    for i, (m, t, z, rows, takes_z) in enumerate(samples):
        form = form_of[id(m)]
        if z.shape[1] != form.m:
            return None  # a model whose data and form disagree: the Python driver reports it
        t = np.asarray(t, float)
        R = (np.asarray(rows, float).reshape(len(t), form.m, form.m) if rows is not None
             else form.noise(t, z if takes_z else None))
        zp = np.zeros((len(t), m_max))
        zp[:, :form.m] = z
        Rp = np.zeros((len(t), m_max, m_max))
        Rp[:, :form.m, :form.m] = R
        ts.append(t)
        idx.append(np.full(len(t), i))
        zs.append(zp)
        Rs.append(Rp)
    cat = (lambda a, empty: np.concatenate(a) if a else empty)  # noqa: E731
    return run_compiled_filter(
        cfm, t0, X0, P0, cat(ts, np.zeros(0)), cat(idx, np.zeros(0, int)), cat(zs, np.zeros((0, m_max))),
        cat(Rs, np.zeros((0, m_max, m_max))), [form_of[id(m)] for m in models],
        labels=[m.label for m in models], names=[tuple(m.names) for m in models], noise=noise, extra_times=t_nom,
        iterations=iterations, smoother=smoother, rel_step=kf.FD_REL_STEP, max_step=kf.FD_MAX_STEP,
        min_step=min_step, rtol=rtol, atol=atol)


def reconstruct(fm, t_nom: np.ndarray, X_nom: np.ndarray, models, inputs, *, X0=None, P0=None, stm="finite_difference",
                iterations=1, smoother=False, q_diag=(0.0,) * 6, q_mode="spectral_density", q_start_s=None,
                drag_noise=(), drag_noise_time_s=1.0, density_bias=None, density_bias_jumps=(), rtol=1e-10,
                progress=None, warn=None, driver="auto"):
    """Run the EKF (and smoother) with flight model ``fm`` over the measurements of ``models`` read from ``inputs``.

    Returns the :class:`edlpipe.science.kalman.FilterResult`; epochs are the measurement times and ``t_nom``
    (from ``t_nom[0]`` on). With ``density_bias = (sigma_0, q_b)`` the state has a 7th component, the density
    bias b = ln(rho / rho_nom) (:mod:`edlpipe.science.flight_model`): prior b = 0 +- sigma_0, drift of the flight
    model's ``density_bias_time_s`` (Gauss-Markov; None: random walk) and white-noise density q_b (1/s);
    ``density_bias_jumps`` = [(t_s, sigma), ...] add sigma^2 to var(b) at those times (a new source of drag-scale
    error: the parachute's C_D0, the switch from the measured profile to a model atmosphere).
    ``X0``/``P0`` are the 6-state prior either way.

    ``driver``: "auto" runs the whole filter in one compiled loop (:mod:`edlpipe.science.flight_filter`) when the
    flight model packs, the STM is "finite_difference" and every measurement model has a compiled form, else the
    Python driver :func:`edlpipe.science.kalman.run_filter`; "python" always the latter (the two agree to rounding).
    """
    X0 = np.asarray(X_nom[0] if X0 is None else X0, float)
    n = 6
    atol = DEFAULT_ATOL
    min_step = 0.0
    q_bias = 0.0
    if density_bias is not None:
        density_bias_sigma, q_bias = (float(x) for x in density_bias)
        n = 7
        X0 = np.concatenate([X0, [0.0]])
        P0 = np.block([[np.asarray(P0, float), np.zeros((6, 1))], [np.zeros((1, 6)), np.full((1, 1), density_bias_sigma ** 2)]])
        atol = tuple(DEFAULT_ATOL) + (BIAS_ATOL,)
        min_step = np.array([0.0] * 6 + [kf.FD_MAX_STEP])  # b starts at 0: Christian's relative step would vanish
    env = _environment(fm)
    bound = [m.bind(env) for m in models]
    jumps = [(float(tj), float(sj)) for tj, sj in density_bias_jumps] if n > 6 else []
    noise = FlightProcessNoise(n, q_diag, q_mode, q_start_s, q_bias, _drag_noise_schedule(drag_noise),
                               drag_noise_time_s, fm.drag_acceleration, jumps)
    # the whole filter in one compiled loop when the flight model packs and every measurement model has a compiled
    # form (edlpipe.science.flight_filter); otherwise, or if it meets a covariance it cannot factor, the Python driver
    cfm = fm.compiled() if stm == "finite_difference" and driver == "auto" else None
    forms = compiled_filter_forms(bound, env.specific_drag, env.dlnrho_dh) if cfm is not None else None
    if forms is not None:
        res = _compiled_reconstruct(cfm, bound, forms, inputs, float(t_nom[0]), X0, P0, t_nom, noise,
                                    iterations=iterations, smoother=smoother, rtol=rtol, atol=atol, min_step=min_step,
                                    warn=warn)
        if res is not None:
            if progress is not None:
                progress(len(res.t), len(res.t))
            return res
        warn = None  # said once
    obs = _observations(bound, inputs, warn, n)
    # compiled when the model packs (edlpipe.science.flight_kernels), else stm.make_transition over fm.rhs
    transition = fm.transition_function(stm, rtol=rtol, atol=atol, min_step=min_step)
    return kf.run_filter(float(t_nom[0]), X0, P0, obs, transition, q=noise if noise.active else None,
                         extra_times=t_nom, iterations=iterations, smoother=smoother, progress=progress)


_INNOV_COLS = ["t_s", "measurement", "component", "z", "h", "innovation", "innovation_sigma", "nis"]


NIS_WARN = 100.0
"""An update whose normalised innovation squared exceeds this (chi-square tail probability < 1e-20 for up to
three components) means the filter's covariance is inconsistent with the data."""


def _warn_on_inconsistent_innovations(innov: pd.DataFrame, ctx) -> None:
    for name, grp in innov.groupby("measurement", sort=False):
        worst = grp.loc[grp["nis"].idxmax()]
        if worst["nis"] > NIS_WARN:
            ctx.warn(f"ekf: {name} update at {worst['t_s']:.2f} s has NIS {worst['nis']:.3g} (> {NIS_WARN:g}): the "
                     "covariance is too small for the data there; consider process noise (q_diag) or a wider R")


_P0_PARAMS = ("p0_sigma_r_m", "p0_sigma_lat_deg", "p0_sigma_lon_deg", "p0_sigma_speed_m_s", "p0_sigma_fpa_deg",
              "p0_sigma_azimuth_deg")


def _initial_sigmas(params, entry_state) -> np.ndarray:
    """1-sigma of (r, lat, lon, speed, fpa, azimuth) in SI/radians: the ``p0_sigma_*`` given, the rest from the
    entry-state model's published uncertainties (Pathfinder: Christian Table 1)."""
    given = entry_state.sigma or {}
    published = np.array([float(given.get(k, np.nan)) for k in SIGMA_KEYS])
    sig = np.array([params[name] for name in _P0_PARAMS], dtype=float)  # None -> nan
    sig[[1, 2, 4, 5]] = np.radians(sig[[1, 2, 4, 5]])
    sig = np.where(np.isnan(sig), published, sig)
    if np.isnan(sig).any():
        missing = [name for name, v in zip(_P0_PARAMS, sig) if np.isnan(v)]
        raise DataError(f"ekf: the entry state gives no uncertainty for {', '.join(missing)}; set them")
    return sig


def _drag_noise_schedule(table):
    """``[[t_s, fraction], ...]`` (fraction of D/m from t_s on; times increasing, fractions >= 0: checked by the
    parameter's schema) -> (times, fractions) arrays, or None when empty."""
    if not table:
        return None
    rows = np.array([[float(t), float(f)] for t, f in table])
    return rows[:, 0].copy(), rows[:, 1].copy()


def _run(inputs, params, ctx):
    """Sequential (iterated) EKF with optional RTS smoother: trajectory with 1-sigma columns, innovations."""
    import pandas as pd
    nominal = inputs["nominal"]
    fm = flight_model_from_params(inputs, params, params.density_bias_time_s if params.density_bias else None,
                                  params.density_registration == "time")
    bias = (params.density_bias_sigma, params.density_bias_noise_per_s) if params.density_bias else None
    t_nom, X_nom = states_from_trajectory(nominal)
    es = params.entry_state
    t0 = float(es.t_s)
    X0 = np.asarray(es.relative_state(fm.omega_rad_s), float)
    keep = t_nom >= t0
    t_nom, X_nom = t_nom[keep], X_nom[keep]
    if t_nom.size == 0 or t_nom[0] > t0:
        t_nom, X_nom = np.concatenate([[t0], t_nom]), np.vstack([X0, X_nom])
    P0 = relative_covariance_from_sigmas(X0, _initial_sigmas(params, es), fm.omega_rad_s,
                                         params.p0_frame or es.velocity_frame)
    res = reconstruct(fm, t_nom, X_nom, list(params.measurements or []), inputs, X0=X0, P0=P0, stm=params.stm,
                      iterations=params.iterations, smoother=params.smoother, q_diag=params.q_diag,
                      q_start_s=params.q_start_s, drag_noise=params.drag_noise,
                      drag_noise_time_s=params.drag_noise_time_s,
                      density_bias=bias, density_bias_jumps=params.density_bias_jumps,
                      q_mode=params.q_mode, rtol=params.rtol, progress=lambda d, n: ctx.progress(d, n, "ekf"),
                      warn=ctx.warn)
    if res.t[-1] > t_nom[-1]:
        ctx.warn(f"measurements up to {res.t[-1]:g} s extend beyond the nominal trajectory end {t_nom[-1]:g} s")
    X, P = (res.X_smooth, res.P_smooth) if params.smoother else (res.X_post, res.P_post)
    traj = trajectory_from_states(res.t, X[:, :6], fm.omega_rad_s, fm.r_ref_m, float(es.angle0_rad),
                                  fm.axial_acceleration(res.t, X.T))
    add_sigma_columns(traj, P)
    if X.shape[1] > 6:  # the density bias b = ln(rho / rho_nom) and its 1-sigma
        traj["ln_rho_bias"] = X[:, 6]
        traj["ln_rho_bias_sigma"] = np.sqrt(np.clip(P[:, 6, 6], 0.0, None))
        traj.attrs["units"] = {"ln_rho_bias": "1", "ln_rho_bias_sigma": "1"}
    traj.attrs["meta"] = {"estimate": "smoothed" if params.smoother else "filtered", "stm": params.stm,
                          "iterations": int(params.iterations), "n_innovations": len(res.innovations)}
    innov = pd.DataFrame(kf.innovation_columns(res.innovations), columns=_INNOV_COLS)
    _warn_on_inconsistent_innovations(innov, ctx)
    innov.attrs["units"] = {"z": "SI (per component)", "h": "SI (per component)", "innovation": "SI (per component)",
                            "innovation_sigma": "SI (per component)", "nis": "1"}
    return {"trajectory": traj, "innovations": innov}


def _params():
    return (
        Param("measurements", "models:measurement", [], doc="measurement models (one table per instrument)"),
        Param("stm", "str", "finite_difference", choices=("finite_difference", "variational"),
              doc="state transition matrix: forward differences (Christian III.B) or variational equations"),
        Param("iterations", "int", 1, min=1, doc="linearisations per update (1 = EKF; > 1 iterated EKF)"),
        Param("smoother", "bool", False, doc="add a Rauch-Tung-Striebel backward pass"),
        Param("q_diag", "list[float]", [0.0] * 6, min=0, length=6, unit="(state unit)^2/s or (state unit)^2",
              doc="process noise diagonal (r, theta, phi, V_r, gamma, psi), SI/rad; see q_mode"),
        Param("q_start_s", "float", None, unit="s",
              doc="process noise only from this time on (e.g. where the nominal atmosphere becomes a model)"),
        Param("drag_noise", ListOf(Tuple(Float(unit="s"), Float(min=0, unit="1"), names=("t_s", "fraction")),
                                   increasing=True), [], unit="[s, 1]",
              doc="drag-model error as [[t_s, fraction], ...]: a fraction of D/m from t_s on, as process noise on V_r"),
        Param("drag_noise_time_s", "float", 1.0, unit="s", min=0, min_exclusive=True,
              doc="correlation time of the drag-model error (white-noise density 2 tau (f D/m)^2)"),
        Param("density_bias", "bool", False,
              doc="add the density-bias state b = ln(rho / rho_nom) (the nominal atmosphere is not exact)"),
        Param("density_bias_sigma", "float", 0.25, unit="1", min=0, min_exclusive=True,
              doc="prior 1-sigma of b at the entry state"),
        Param("density_bias_time_s", "float", None, unit="s", min=0, min_exclusive=True,
              doc="correlation time of b (first-order Gauss-Markov); unset: a random walk"),
        Param("density_bias_noise_per_s", "float", 1e-3, unit="1/s", min=0,
              doc="white-noise spectral density of db/dt (random-walk growth of var(b) per second)"),
        Param("density_bias_jumps", ListOf(Tuple(Float(unit="s"), Float(min=0, unit="1"), names=("t_s", "sigma")),
                                           increasing=True), [], unit="[s, 1]",
              doc="[[t_s, sigma], ...]: sigma^2 added to var(b) at t_s (a new drag-scale error, e.g. the parachute)"),
        Param("density_registration", "str", "altitude", choices=("altitude", "time"),
              doc="'time': where the nominal atmosphere came from the pulse, the density at time t is the one it "
                  "was derived at (its dead-reckoned altitude), so the accelerometer does not measure altitude"),
        Param("q_mode", "str", "spectral_density", choices=("spectral_density", "per_step"),
              doc="q_diag as spectral density ((unit)^2/s) or per-epoch variance ((unit)^2)"),
        *(Param(name, "float", None, unit=unit, min=0,
                doc=f"initial 1-sigma {what} (default: the entry-state model's; Pathfinder Table 1)")
          for name, unit, what in zip(_P0_PARAMS, ("m", "deg", "deg", "m/s", "deg", "deg"),
                                      ("radius", "latitude", "longitude", "speed", "flight-path angle", "azimuth"))),
        Param("p0_frame", "str", None, choices=("inertial", "relative", None),
              doc="frame of the speed/fpa/azimuth sigmas (default: the entry state's velocity frame)"),
        Param("rtol", "float", 1e-10, unit="1", min=0, min_exclusive=True, doc="integrator relative tolerance"),
    )


def _validate(params, ctx) -> list[str]:
    """Rules across the ekf's parameters (run by ``edlpipe validate``; the measurement models' inputs are checked
    by the framework, see NamedInputs)."""
    problems = validate_flight_model(params, ctx)
    if params.drag_noise and params.q_mode != "spectral_density":
        problems.append(f"drag_noise is a spectral density: it needs q_mode = 'spectral_density'; got "
                        f"{params.q_mode!r}")
    unset = [name for name in _P0_PARAMS if params[name] is None]
    if unset:
        published = ctx.build(params.entry_state).sigma or {}
        missing = [name for name, key in zip(_P0_PARAMS, SIGMA_KEYS)
                   if name in unset and not np.isfinite(float(published.get(key, np.nan)))]
        if missing:
            problems.append(f"{', '.join(missing)} required: entry state {params.entry_state.name!r} publishes no "
                            "uncertainty for them")
    for i, ref in enumerate(params.measurements or []):
        if isinstance(ctx.build(ref), InertialMeasurementModel):
            problems.append(f"measurements[{i}]: {ref.name} is a measurement model of an IMU-driven filter (h of the "
                            "inertial position and velocity; stage ekf_imu), not of the 3-DOF ekf (EKF_STATE)")
    return problems


EKF = Stage(
    name="ekf", func=_run,
    inputs=(Input("nominal", doc="trajectory_nominal (output epochs)"),
            Input("atmosphere", doc="atmosphere_nominal (the flight model's density and sound speed)"),
            Input("attitude", optional=True, doc="alpha_total_rad history for the aero model")),
    named_inputs=NamedInputs("measurements", "input", doc="instrument datasets (e.g. accel, altimeter, doppler)"),
    outputs=("trajectory", "innovations"),
    params=_params() + (ENTRY_STATE_PARAM,) + FLIGHT_MODEL_PARAMS, validate=_validate,
    code_modules=("edlpipe.science.kalman", "edlpipe.science.stm", "edlpipe.science.flight_model",
                  "edlpipe.science.flight_filter", "edlpipe.science.flight_kernels", "edlpipe.science.kalman_core",
                  "edlpipe.science.measurements"),
)


@hookimpl
def edlpipe_register_stages():
    return [EKF]
