"""The 3-DOF EKF in one compiled loop: propagation, process noise, measurement models, iterated updates.

:func:`edlpipe.science.kalman.run_filter` is generic: at every epoch it calls Python callables for the transition,
the process noise and each measurement's h, H and R. For the additive 3-DOF process of the ``ekf`` stage, when the
flight model packs (:meth:`edlpipe.science.flight_model.FlightModel.compiled`) and every measurement model offers a
compiled form (``kernel_form()``, :class:`edlpipe.science.measurements.KernelForm`), the same epochs run here as
one numba kernel over arrays, with the same equations in the same order:

* the forward-difference STM and state of :func:`edlpipe.science.flight_kernels.transition_kernel`;
* the process noise of :class:`FlightProcessNoise` (the ``ekf`` stage's q: a diagonal spectral density from
  ``q_start_s`` on, the density bias's random walk, drag-proportional noise on V_r, impulses on the bias),
  integrated as :func:`edlpipe.science.kalman.process_noise` does;
* the measurement models' h and H (:mod:`edlpipe.science.measurements`: the axial accelerometer from the compiled
  flight model's own specific force, H by its central differences or the density gradient; the radar altimeter,
  Christian Eq. 17) -- their noise R is evaluated before the loop, vectorised (``KernelForm.noise``);
* the time update, the Joseph update and the Gauss-Newton iterations of
  :mod:`edlpipe.science.kalman_core` / :func:`edlpipe.science.kalman._iterate` (prior fixed, last iterate's K
  and H in the covariance);
* the innovations as arrays (:class:`edlpipe.science.kalman.InnovationTable`), not one dict per component.

The Python driver stays the reference and the fallback (a model without a compiled form, ``EDLPIPE_JIT=0``, the
variational STM, an innovation covariance that is not positive definite: the reference core's least squares). The
two agree to rounding (``tests/science/test_flight_filter.py``).

References
----------
Christian, J. A., Verges, A. M., Braun, R. D., AIAA 2007-6192, sections III.B-D (Eq. 11-24).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from . import compiled, flight_kernels as fk, kalman_core
from .measurements import KIND_ALTIMETER, KIND_AXIAL

__all__ = ["FlightProcessNoise", "compiled_filter_forms", "run_compiled_filter", "filter_loop_kernel"]

_V, _BIAS = 3, 6


class FlightProcessNoise:
    """Process noise of the 3-DOF ``ekf`` stage: ``q(t_a, t_b, X_a, Phi) -> Q`` (X_a the posterior at t_a).

    Parameters
    ----------
    n : int
        State dimension (6, or 7 with the density bias b as the last state).
    q_diag : sequence of 6 float
        Diagonal of the trajectory states' noise: a spectral density ((unit)^2/s) or, with ``q_mode="per_step"``,
        a variance added per epoch; only for the part of a step after ``q_start_s``.
    q_mode : {"spectral_density", "per_step"}
    q_start_s : float or None
    q_bias : float
        White-noise spectral density of db/dt (1/s), always a density (per step: times the step).
    drag_fraction : (times, fractions) or None
        Drag-model error f(t) * D/m (f piecewise constant from each time on), exponentially correlated over
        ``drag_time_s``: white noise of density 2 tau (f D/m)^2 on V_r.
    drag_time_s : float
    specific_drag : callable
        ``specific_drag(t, X) -> D/m`` (the flight model's :meth:`drag_acceleration`).
    jumps : sequence of (t_s, sigma)
        sigma^2 added to var(b) by the step that contains t_s (t_a < t_s <= t_b).

    Notes
    -----
    The same formulas run in :func:`filter_loop_kernel` (:meth:`kernel_args`).
    """

    def __init__(self, n: int, q_diag, q_mode: str, q_start_s, q_bias: float, drag_fraction, drag_time_s: float,
                 specific_drag: Callable, jumps: Sequence = ()):
        if q_mode not in ("spectral_density", "per_step"):
            raise ValueError(f"process noise mode must be 'spectral_density' or 'per_step'; got {q_mode!r}")
        self.n = int(n)
        self.q_const = np.concatenate([np.asarray(q_diag, float), np.zeros(self.n - 6)])
        self.q_mode = q_mode
        self.start = -np.inf if q_start_s is None else float(q_start_s)
        self.q_bias = float(q_bias)
        if drag_fraction is None:
            self.frac_t, self.frac_v = np.zeros(0), np.zeros(0)
        else:
            self.frac_t, self.frac_v = (compiled.as_array(a) for a in drag_fraction)
        self.drag_time_s = float(drag_time_s)
        self.specific_drag = specific_drag
        jumps = [(float(t), float(s)) for t, s in jumps] if self.n > 6 else []
        self.jump_t = np.array([t for t, _ in jumps], float)
        self.jump_s = np.array([s for _, s in jumps], float)

    @property
    def active(self) -> bool:
        """False when every term is zero (then the filter runs with Q = 0)."""
        return bool(np.any(self.q_const > 0) or self.frac_t.size or self.q_bias > 0 or self.jump_t.size)

    def fraction(self, t: float) -> float:
        """The drag-noise fraction f(t) (0 before the first time)."""
        i = int(np.searchsorted(self.frac_t, t, side="right")) - 1
        return float(self.frac_v[i]) if i >= 0 else 0.0

    def __call__(self, ta: float, tb: float, X, Phi) -> np.ndarray:
        from .kalman import process_noise

        n = self.n
        spectral = self.q_mode == "spectral_density"
        qd = np.zeros(n)
        dt = tb - max(ta, self.start)  # q_diag: only the part of the step after q_start_s
        if dt > 0:
            qd += self.q_const * (dt / (tb - ta) if spectral else 1.0)
        if self.q_bias > 0:  # the density bias's driving noise, always (a spectral density)
            qd[n - 1] = self.q_bias if spectral else self.q_bias * (tb - ta)
        if self.frac_t.size:
            # drag-model error f * D/m, exponentially correlated over tau, as white noise of the same
            # low-frequency density 2 tau (f D/m)^2 on V_r (m^2/s^3)
            f = self.fraction(ta)
            if f > 0:
                qd[_V] += 2.0 * self.drag_time_s * (f * float(self.specific_drag(ta, X))) ** 2
        Q = process_noise(qd, tb - ta, Phi, self.q_mode) if qd.any() else np.zeros_like(Phi)
        for tj, sj in zip(self.jump_t, self.jump_s):  # an impulse of drag-scale uncertainty inside this step
            if ta < tj <= tb:
                Q[n - 1, n - 1] += sj ** 2
        return Q

    def kernel_args(self) -> tuple:
        """The arguments of :func:`filter_loop_kernel` that define the noise."""
        sc = np.array([self.start, self.q_bias, 1.0 if self.q_mode == "spectral_density" else 0.0,
                       self.drag_time_s], float)
        return compiled.as_array(self.q_const), sc, self.frac_t, self.frac_v, self.jump_t, self.jump_s


# ---------------------------------------------------------------------------------------------- kernels
@compiled.kernel
def _process_noise(ta, tb, X, Phi, q_const, qsc, frac_t, frac_v, jump_t, jump_s, env, aero, vehicle, Q):
    """:meth:`FlightProcessNoise.__call__` into Q (n, n)."""
    n = Phi.shape[0]
    start, q_bias, spectral, tau = qsc[0], qsc[1], qsc[2] != 0.0, qsc[3]
    qd = np.zeros(n)
    dt = tb - max(ta, start)
    if dt > 0:
        w = dt / (tb - ta) if spectral else 1.0
        for i in range(n):
            qd[i] += q_const[i] * w
    if q_bias > 0:
        qd[n - 1] = q_bias if spectral else q_bias * (tb - ta)
    if frac_t.shape[0] > 0:
        i = np.searchsorted(frac_t, ta, side="right") - 1
        f = frac_v[i] if i >= 0 else 0.0
        if f > 0:
            D = fk.specific_forces_kernel(ta, X, -1, env, aero, vehicle)[0]
            qd[_V] += 2.0 * tau * (f * D) ** 2
    any_q = False
    for i in range(n):
        if qd[i] != 0.0:
            any_q = True
    for i in range(n):
        for j in range(n):
            Q[i, j] = 0.0
    if any_q:
        if spectral:  # (Phi q Phi^T + q) dt / 2, symmetrised (kalman.process_noise)
            h = 0.5 * (tb - ta)
            for i in range(n):
                for j in range(n):
                    s = 0.0
                    for k in range(n):
                        s += Phi[i, k] * qd[k] * Phi[j, k]
                    Q[i, j] = h * (s + (qd[i] if i == j else 0.0))
            for i in range(n):
                for j in range(i):
                    v = 0.5 * (Q[i, j] + Q[j, i])
                    Q[i, j] = v
                    Q[j, i] = v
        else:
            for i in range(n):
                Q[i, i] = qd[i]
    for m in range(jump_t.shape[0]):
        if ta < jump_t[m] <= tb:
            Q[n - 1, n - 1] += jump_s[m] ** 2


@compiled.kernel
def _measurement(t, X, kind, par, m, env, aero, vehicle, h, H):
    """h(X) into ``h`` (m,) and H(X) into ``H`` (m, n) of a measurement model's compiled form
    (:class:`edlpipe.science.measurements.KernelForm`). Not inlined, and the forces evaluated in one loop: each
    inlined copy of the flight model's forces costs seconds of compilation."""
    n = X.shape[0]
    for i in range(m):
        for j in range(n):
            H[i, j] = 0.0
    if kind == KIND_AXIAL:  # AxialAcceleration.h / .H
        terms = fk._time_terms(t, -1, env, vehicle)
        mode = par[0]
        # X, then (numerical H) the central differences of the model's own specific force: +-10 m in r, +-1 mm/s
        # in V_r
        A5 = np.empty(5)
        x = X.copy()
        for c in range(5 if mode == 0.0 else 1):
            x[0] = X[0] + (10.0 if c == 1 else -10.0 if c == 2 else 0.0)
            x[_V] = X[_V] + (1e-3 if c == 3 else -1e-3 if c == 4 else 0.0)
            A5[c] = fk._forces(x, terms, env, aero, vehicle)[1]
        A = A5[0]
        h[0] = A
        if mode == 0.0:
            H[0, 0] = (A5[1] - A5[2]) / (2.0 * 10.0)
            H[0, _V] = (A5[3] - A5[4]) / (2.0 * 1e-3)
        else:
            if mode == 1.0:  # the local gradient of the flight model's atmosphere (+-0.5 m)
                alt = X[0] - par[1]
                g = (fk.log_density_kernel(alt + 0.5, env[0], env[1], env[3], env[4])
                     - fk.log_density_kernel(alt - 0.5, env[0], env[1], env[3], env[4]))
            else:  # an exponential scale height
                g = -1.0 / par[2]
            H[0, 0] = A * g
            H[0, _V] = 2.0 * A / X[_V]
        if n > _BIAS:
            H[0, _BIAS] = A
    elif kind == KIND_ALTIMETER:  # RadarAltimeter: (altitude, altitude rate) in the order of par[1:]
        for i in range(m):
            if par[1 + i] == 0.0:
                h[i] = X[0] - par[0]
                H[i, 0] = 1.0
            else:
                h[i] = -X[_V] * np.sin(X[4])
                H[i, _V] = -np.sin(X[4])
                H[i, 4] = -X[_V] * np.cos(X[4])


@compiled.kernel
def filter_loop_kernel(times, X0, P0, obs_epoch, obs_model, obs_z, obs_R, kinds, pars, dims, iterations,
                       q_const, qsc, frac_t, frac_v, jump_t, jump_s,
                       rel_step, max_step, min_step, breakpoints, rtol, atol, tA, tB, tC, tE3, tE5,
                       fh, flnrho, fa, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute, alpha_t,
                       alpha_v, sc, Xm, Pm, Xp, Pp, Phis, inn_h, inn_S, inn_nis):
    """The epochs of :func:`edlpipe.science.kalman.run_filter` for the additive 3-DOF process (module docstring).

    Observations ``j`` (sorted by time, stable) are processed at epoch ``obs_epoch[j]`` with model
    ``obs_model[j]`` (``kinds``, ``pars``, ``dims``: the compiled forms), measurement ``obs_z[j, :m]`` and noise
    ``obs_R[j, :m, :m]``. Writes the priors, posteriors and transition matrices per epoch and, per observation,
    h(X^-), the innovation covariance S and the NIS. Returns 0; -1 - k if the integration into epoch k failed
    (the code of :func:`edlpipe.science.flight_kernels.dop853_kernel` in ``inn_nis[0]``); 1 + j if observation
    j met an innovation covariance that is not positive definite (the caller falls back to the Python driver).
    """
    env, aero, vehicle = fk._unflat(fh, flnrho, fa, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero,
                                    chute, alpha_t, alpha_v, sc)
    tableau = (tA, tB, tC, tE3, tE5)
    N = times.shape[0]
    n = P0.shape[0]
    n_obs = obs_epoch.shape[0]
    X = X0.copy()
    P = P0.copy()
    X1 = np.empty(n)
    Phi = np.empty((n, n))
    Q = np.empty((n, n))
    Xn = np.empty(n)
    Pn = np.empty((n, n))
    d = np.empty(n)
    j = 0
    for k in range(N):
        if k == 0:
            for a in range(n):
                for b in range(n):
                    Phis[0, a, b] = 1.0 if a == b else 0.0
        else:
            ta, tb = times[k - 1], times[k]
            code = fk.transition_kernel(ta, tb, X, rel_step, max_step, min_step, breakpoints, rtol, atol, tableau,
                                        env, aero, vehicle, X1, Phi)
            if code < 0:
                inn_nis[0] = code
                return -1 - k
            _process_noise(ta, tb, X, Phi, q_const, qsc, frac_t, frac_v, jump_t, jump_s, env, aero, vehicle, Q)
            kalman_core.predict_into_kernel(P, Phi, Q, Pn)
            X[:] = X1
            P[:, :] = Pn
            Phis[k] = Phi
        Xm[k] = X
        Pm[k] = P
        while j < n_obs and obs_epoch[j] == k:
            mi = obs_model[j]
            m = dims[mi]
            z = obs_z[j, :m].copy()
            R = obs_R[j, :m, :m].copy()
            h = np.empty(m)
            H = np.empty((m, n))
            S = np.empty((m, m))
            r = np.empty(m)
            _measurement(times[k], X, kinds[mi], pars[mi], m, env, aero, vehicle, h, H)
            for i in range(m):
                r[i] = z[i] - h[i]
                inn_h[j, i] = h[i]
            nis, ok = kalman_core.update_into_kernel(X, P, r, H, R, Xn, Pn, S)
            if not ok:
                return 1 + j
            for a in range(m):
                for b in range(m):
                    inn_S[j, a, b] = S[a, b]
            inn_nis[j] = nis
            Xi = Xn.copy()
            for _ in range(iterations - 1):  # Gauss-Newton about the latest iterate, prior fixed (kalman._iterate)
                _measurement(times[k], Xi, kinds[mi], pars[mi], m, env, aero, vehicle, h, H)
                for a in range(n):
                    d[a] = X[a] - Xi[a]
                for i in range(m):
                    s = z[i] - h[i]
                    for a in range(n):
                        s -= H[i, a] * d[a]
                    r[i] = s
                _, ok = kalman_core.update_into_kernel(X, P, r, H, R, Xn, Pn, S)
                if not ok:
                    return 1 + j
                Xi[:] = Xn
            X[:] = Xi
            P[:, :] = Pn
            j += 1
        Xp[k] = X
        Pp[k] = P
    return 0


# ---------------------------------------------------------------------------------------------- driver
def compiled_filter_forms(models, specific_drag, dlnrho_dh) -> list | None:
    """The compiled forms of the bound measurement models, or None if one has none (or was bound to other
    callables than the filter's own flight model: then the Python driver runs)."""
    forms = []
    for m in models:
        get = getattr(m, "kernel_form", None)
        form = get() if callable(get) else None
        if form is None:
            return None
        if form.kind == KIND_AXIAL and (form.specific_drag != specific_drag
                                        or (form.params[0] == 1.0 and form.dlnrho_dh is not dlnrho_dh)):
            return None
        forms.append(form)
    return forms


def run_compiled_filter(cfm, t0: float, X0, P0, obs_t, obs_model, obs_z, obs_R, forms, *, labels, names, noise,
                        extra_times=(), iterations: int = 1, smoother: bool = False, rel_step: float, max_step: float,
                        min_step, rtol: float, atol):
    """:func:`edlpipe.science.kalman.run_filter` over the compiled flight model ``cfm`` in one kernel call.

    Parameters
    ----------
    cfm : CompiledFlightModel
    t0, X0, P0 : initial epoch, state (n,) and covariance (n, n)
    obs_t, obs_model : (N_obs,) observation times and model indices (any order; sorted here, stably)
    obs_z, obs_R : (N_obs, m_max), (N_obs, m_max, m_max) measurements and noise (zero-padded)
    forms : list of KernelForm, one per model index
    labels, names : per model, the instrument label and component names (the innovations)
    noise : FlightProcessNoise or None
    extra_times, iterations, smoother : as :func:`run_filter`
    rel_step, max_step, min_step, rtol, atol : the forward-difference STM (Christian III.B) and DOP853 settings

    Returns
    -------
    FilterResult or None
        None when an innovation covariance was not positive definite (the caller runs the Python driver, whose
        reference core handles it).
    """
    from .kalman import FilterResult, InnovationTable

    obs_t = np.asarray(obs_t, float)
    order = np.argsort(obs_t, kind="stable")
    keep = order[obs_t[order] >= t0]
    obs_t = obs_t[keep]
    obs_model = compiled.as_array(np.asarray(obs_model)[keep], np.int64)
    obs_z = compiled.as_array(np.asarray(obs_z, float)[keep])
    obs_R = compiled.as_array(np.asarray(obs_R, float)[keep])
    extra = np.asarray(extra_times, float)
    times = np.unique(np.concatenate([[t0], obs_t, extra[extra > t0]]))
    epoch = compiled.as_array(np.searchsorted(times, obs_t), np.int64)
    N, n = times.size, np.shape(P0)[0]
    Xm, Xp = np.empty((N, n)), np.empty((N, n))
    Pm, Pp, Phis = np.empty((N, n, n)), np.empty((N, n, n)), np.empty((N, n, n))
    n_obs, m_max = obs_z.shape if obs_z.ndim == 2 else (0, 1)
    inn_h = np.zeros((n_obs, m_max))
    inn_S = np.zeros((n_obs, m_max, m_max))
    inn_nis = np.zeros(max(n_obs, 1))
    kinds = compiled.as_array([f.kind for f in forms] or [0], np.int64)
    dims = compiled.as_array([f.m for f in forms] or [1], np.int64)
    n_par = max([len(f.params) for f in forms] + [1])
    pars = np.zeros((max(len(forms), 1), n_par))
    for i, f in enumerate(forms):
        pars[i, :len(f.params)] = f.params
    q_args = (noise if noise is not None and noise.active else
              FlightProcessNoise(n, np.zeros(6), "spectral_density", None, 0.0, None, 1.0, None)).kernel_args()
    vec = lambda v: np.array(np.broadcast_to(np.asarray(v, float), (n,)))  # noqa: E731
    code = filter_loop_kernel.dispatcher(
        compiled.as_array(times), compiled.as_array(X0), compiled.as_array(P0), epoch, obs_model,
        obs_z.reshape(n_obs, m_max), obs_R.reshape(n_obs, m_max, m_max), kinds, pars, dims, int(iterations),
        *q_args, float(rel_step), float(max_step), vec(min_step), cfm.breakpoints, float(rtol), vec(atol),
        *cfm.tableau, *cfm.flat, Xm, Pm, Xp, Pp, Phis, inn_h, inn_S, inn_nis)
    if code < 0:
        k = -1 - code
        fk._check(int(inn_nis[0]), times[k - 1], times[k])
        raise RuntimeError(f"compiled filter: integration into epoch {k} failed")  # pragma: no cover
    if code > 0:
        return None
    innovations = InnovationTable.from_updates(obs_t, obs_model[:n_obs] if n_obs else obs_model[:0],
                                               obs_z.reshape(n_obs, m_max), inn_h, inn_S, inn_nis[:n_obs],
                                               labels, names, dims)
    out = FilterResult(t=times, X_prior=Xm, P_prior=Pm, X_post=Xp, P_post=Pp, Phi=Phis, innovations=innovations)
    if smoother:
        out.X_smooth, out.P_smooth = kalman_core.filter_core(True).rts(Xp, Pp, Xm, Pm, Phis)
    return out
