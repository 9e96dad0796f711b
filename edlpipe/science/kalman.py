"""Extended and iterated extended Kalman filtering, Rauch-Tung-Striebel smoothing, and state transition matrices.

The filter follows Christian, Verges & Braun section III.D: a sequential filter with the dynamic model
x_{k+1} = Phi_k x_k + w_k (Eq. 18), observations z_k = H_k x_k + v_k (Eq. 19), the update Eq. 20-22 with the
covariance in Joseph form (Eq. 21) and the time update Eq. 23-24. It is implemented as an *extended* filter:
the full state estimate is propagated with the nonlinear model and the deviation x = X - X_ref is re-zeroed after
every update, so Phi and H are evaluated on the current best estimate rather than on a fixed nominal. Writing the
state as the deviation from a nominal trajectory X_nom(t) (x = X - X_nom) gives exactly the same numbers; the
stage reports that deviation.

The optional iterated update (``iterations > 1``) is the Gauss-Newton iterated EKF used by NewSTEP (Karlgaard &
Tynis 2019, section 1, ref. [3] = Jazwinski 1970, section 8.3): the measurement is relinearised about the latest
posterior estimate while the prior is kept fixed,

    X_{i+1} = X^- + K_i [ z - h(X_i) - H_i (X^- - X_i) ],   K_i = P^- H_i^T (H_i P^- H_i^T + R)^-1,

and the covariance is formed (Joseph form) with the gain and Jacobian of the last iterate.

State transition matrices (Eq. 11-12) come either from forward finite differences of a ``propagate`` callable
with the paper's step rule (section III.B: each state is perturbed by min(0.01 % of its value, 1e-4)), or from
the variational equations dPhi/dt = F(t, X) Phi integrated alongside the state (F = df/dX); they live in
:mod:`edlpipe.science.stm` and are re-exported here.

Process models. The driver :func:`run_filter` is generic over what propagates the state: a *process model*
(:class:`ProcessModel`) maps the posterior at t_a to the prior at t_b with the transition matrix and process noise of
its covariance, ``propagate(t_a, t_b, X_a) -> (X_b, Phi, Q)``. Two kinds:

* additive (:class:`AdditiveProcess`, ``additive = True``): the covariance is over the state X itself and updates add
  ``K r`` to X -- the 3-DOF trajectory of Christian et al., propagated by a dynamic model (``transition`` and ``q``
  callables, e.g. built with :func:`make_transition`);
* error-state (``additive = False``): X is a *nominal* state (it may hold a quaternion and integrator memory) and the
  covariance is over a minimal error state dx of dimension ``n``; an update computes dx = K r about the nominal and
  folds it in with ``correct(X, dx)`` ("X (+) dx"), and ``difference(X_a, X_b)`` ("X_a (-) X_b") gives the error
  coordinates the smoother works in. The IMU-driven strapdown filter is one
  (:class:`edlpipe.science.strapdown_process.StrapdownProcess`): the IMU, not a dynamic model, propagates the state
  (Karlgaard & Tynis section 4).

The iterated update and the Rauch-Tung-Striebel smoother are the same for both: in error coordinates the iterate is
X_i = X^- (+) dx_i with the residual r_i = z - h(X_i) + H_i dx_i (the additive formula above, X^- - X_i = -dx_i),
and the smoother runs on the per-epoch corrections e_k = X_k^+ (-) X_k^- (module notes of :func:`rts_smooth`).

The module is generic over the state dimension and knows nothing about Mars. The covariance algebra (Eq. 21-24,
the smoother) lives in :mod:`edlpipe.science.kalman_core`, compiled (numba) with a numpy reference path.

References
----------
Christian, J. A., Verges, A. M., Braun, R. D., "Statistical Reconstruction of Mars Entry, Descent, and Landing
Trajectories and Atmospheric Profiles", AIAA 2007-6192, sections III.B-D (Eq. 11-24) and IV.E.
Karlgaard, C. D., Tynis, J. A., "Mars Phoenix Entry, Descent, and Landing Trajectory and Atmosphere
Reconstruction", NASA/CR-2019 (NewSTEP iterated extended Kalman filter).
Rauch, H. E., Tung, F., Striebel, C. T. (1965), "Maximum likelihood estimates of linear dynamic systems",
AIAA J. 3(8), 1445-1450.
"""

from __future__ import annotations

import collections.abc
from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence, runtime_checkable

import numpy as np

from .kalman_core import FilterCore, filter_core, joseph_update, kalman_gain, predict_covariance
from .stm import (
    FD_MAX_STEP,
    FD_REL_STEP,
    fd_step_sizes,
    make_transition,
    propagate_batched,
    stm_finite_difference,
    stm_variational,
)

__all__ = [
    "FilterCore",
    "filter_core",
    "FD_REL_STEP",
    "FD_MAX_STEP",
    "Observation",
    "ProcessModel",
    "AdditiveProcess",
    "UpdateResult",
    "FilterResult",
    "fd_step_sizes",
    "stm_finite_difference",
    "propagate_batched",
    "stm_variational",
    "make_transition",
    "kalman_gain",
    "joseph_update",
    "predict_covariance",
    "process_noise",
    "ekf_update",
    "run_filter",
    "rts_smooth",
    "LinearizedProcess",
    "iterated_smoother",
    "InnovationTable",
    "INNOVATION_KEYS",
    "innovation_columns",
]

# --------------------------------------------------------------------------------------------------------------
# Covariance algebra (Eq. 21, 22, 24): edlpipe.science.kalman_core (compiled and reference paths)
# --------------------------------------------------------------------------------------------------------------
def process_noise(q_diag: Sequence[float], dt_s: float, Phi: np.ndarray, mode: str = "spectral_density") -> np.ndarray:
    """Process-noise covariance Q_k of one step (Christian Eq. 18, 24).

    Parameters
    ----------
    q_diag : sequence of float, length n
        ``mode="spectral_density"``: diagonal of the continuous white-noise spectral density Q_c, in
        (state unit)^2 / s; ``mode="per_step"``: diagonal of Q_k itself, in (state unit)^2, added at every epoch.
    dt_s : float
        Step length, s.
    Phi : array (n, n)
        State transition matrix of the step.
    mode : {"spectral_density", "per_step"}

    Returns
    -------
    Q : array (n, n)

    Notes
    -----
    For a spectral density, Q_k = int_0^dt Phi(t1, tau) Q_c Phi(t1, tau)^T dtau is evaluated with the
    trapezoidal rule, (Phi Q_c Phi^T + Q_c) dt / 2, accurate to second order in dt.
    """
    q = np.diag(np.asarray(q_diag, dtype=float))
    if mode == "per_step":
        return q
    if mode != "spectral_density":
        raise ValueError(f"process noise mode must be 'spectral_density' or 'per_step'; got {mode!r}")
    Q = 0.5 * dt_s * (Phi @ q @ Phi.T + q)
    return 0.5 * (Q + Q.T)


# --------------------------------------------------------------------------------------------------------------
# Measurement update (Eq. 20-22), iterated option
# --------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class UpdateResult:
    """Outcome of one measurement update.

    Attributes
    ----------
    X, P : posterior state (n,) and covariance (n, n)
    z, h_prior : the measurement (m,) and its prediction h(X^-) at the prior
    innovation : z - h(X^-), (m,)
    S : innovation covariance H P^- H^T + R at the prior, (m, m)
    nis : normalised innovation squared, innovation^T S^-1 innovation (chi-square with m degrees of freedom
        for a consistent filter)
    iterations : number of linearisations used
    """

    X: np.ndarray
    P: np.ndarray
    z: np.ndarray
    h_prior: np.ndarray
    innovation: np.ndarray
    S: np.ndarray
    nis: float
    iterations: int


def ekf_update(
    X_prior: np.ndarray,
    P_prior: np.ndarray,
    z: np.ndarray,
    h: Callable[[np.ndarray], np.ndarray],
    H: Callable[[np.ndarray], np.ndarray],
    R: np.ndarray,
    *,
    iterations: int = 1,
    tol: float = 0.0,
    core: FilterCore | None = None,
) -> UpdateResult:
    """Extended Kalman measurement update (Christian Eq. 20-22), optionally iterated (NewSTEP-like IEKF).

    Parameters
    ----------
    X_prior : array (n,)
        Prior state estimate X^- (full state, not the deviation).
    P_prior : array (n, n)
        Prior covariance P^-.
    z : array (m,)
        Measurement.
    h, H : callable
        ``h(X) -> (m,)`` predicted measurement and ``H(X) -> (m, n)`` its Jacobian.
    R : array (m, m)
        Measurement noise covariance.
    iterations : int
        1 = standard EKF; > 1 relinearises about the latest estimate (Gauss-Newton IEKF, see module notes).
    tol : float
        Stop iterating when the change of the estimate, normalised by the prior sigma, is below ``tol``
        (0: always do ``iterations``).
    core : FilterCore, optional
        Compiled or reference covariance algebra (:func:`edlpipe.science.kalman_core.filter_core`; default: as
        ``EDLPIPE_JIT`` selects).

    Returns
    -------
    UpdateResult

    Notes
    -----
    In deviation form (x = X - X_ref, z_dev = z - h(X_ref)) the first iterate is exactly Eq. 20,
    x+ = x- + K (z_dev - H x-). The covariance uses the Joseph form Eq. 21 with the last iterate's H and K.
    """
    if iterations < 1:
        raise ValueError("iterations must be >= 1")
    core = core or filter_core()
    X_prior = np.ascontiguousarray(X_prior, dtype=float)
    P_prior = np.ascontiguousarray(P_prior, dtype=float)
    z = np.atleast_1d(np.asarray(z, dtype=float))
    R = np.ascontiguousarray(np.atleast_2d(R), dtype=float)
    h0 = np.atleast_1d(np.asarray(h(X_prior), dtype=float))
    H0 = np.ascontiguousarray(np.atleast_2d(H(X_prior)), dtype=float)
    first = core.update(X_prior, P_prior, z - h0, H0, R)
    return _iterate(core, X_prior, P_prior, z, h, H, R, h0, first, iterations, tol)


def _iterate(core, X_prior, P_prior, z, h, H, R, h0, first, iterations, tol, process=None) -> UpdateResult:
    """The iterations after the first update ``first = (out, P, S, nis)`` (Gauss-Newton about the latest iterate,
    prior fixed); the last update's covariance has the last iterate's K and H (module notes).

    ``process`` None: additive, ``out`` is the state X^- + K r. Otherwise an error-state process model: ``out`` is
    dx = K r about the nominal X^-, the iterate is X^- (+) dx and the residual z - h(X_i) + H_i dx_i."""
    out, P, S, nis = first
    if process is None:
        base, X, dx = X_prior, out, None
    else:
        base, dx = np.zeros(P_prior.shape[0]), out
        X = process.correct(X_prior, dx)
    used = 1
    if iterations > 1 and tol > 0.0:
        scale = np.sqrt(np.clip(np.diag(P_prior), np.finfo(float).tiny, None))
    for _ in range(iterations - 1):
        Hi = np.ascontiguousarray(np.atleast_2d(H(X)), dtype=float)
        hi = np.atleast_1d(np.asarray(h(X), dtype=float))
        r = z - hi - Hi @ (X_prior - X) if process is None else z - hi + Hi @ dx
        out, P, _, _ = core.update(base, P_prior, r, Hi, R)
        used += 1
        if process is None:
            X_new, change = out, out - X
        else:
            change, dx = out - dx, out
            X_new = process.correct(X_prior, dx)
        if tol > 0.0 and np.max(np.abs(change) / scale) < tol:
            X = X_new
            break
        X = X_new
    return UpdateResult(X=X, P=P, z=z, h_prior=h0, innovation=z - h0, S=S, nis=float(nis), iterations=used)


# --------------------------------------------------------------------------------------------------------------
# Process models
# --------------------------------------------------------------------------------------------------------------
@runtime_checkable
class ProcessModel(Protocol):
    """What :func:`run_filter` propagates the estimate with (module docstring, "Process models").

    Attributes
    ----------
    additive : bool
        True: the covariance is over X itself and an update adds K r to X. False: X is a nominal state and the
        covariance is over an error state of dimension :attr:`n`, folded in by :meth:`correct`.
    n : int
        Dimension of the covariance (the error state; equals X's size for an additive model).
    """

    additive: bool
    n: int

    def propagate(self, t_a: float, t_b: float, X_a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(X_b, Phi(t_b, t_a), Q_ab)``: the state at t_b from the posterior ``X_a`` at t_a, the (n, n) transition
        matrix of the error (or of the state, if additive) and the process-noise covariance of the step."""
        ...

    def correct(self, X: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """``X (+) dx``: the state corrected by an error-state vector (vectorised over leading axes)."""
        ...

    def difference(self, X_a: np.ndarray, X_b: np.ndarray) -> np.ndarray:
        """``X_a (-) X_b``: the error-state vector that takes X_b to X_a (vectorised over leading axes)."""
        ...


class AdditiveProcess:
    """A dynamic model given as ``transition(t_a, t_b, X_a) -> (X_b, Phi)`` and an optional process-noise callable
    ``q(t_a, t_b, X_a, Phi) -> Q`` (None: no process noise): the additive process model of :func:`run_filter`."""

    additive = True

    def __init__(self, transition: Callable, q: Callable | None = None, n: int | None = None):
        self.transition = transition
        self.q = q
        self.n = n

    def propagate(self, t_a, t_b, X_a):
        X_b, Phi = self.transition(t_a, t_b, X_a)
        Q = self.q(t_a, t_b, X_a, Phi) if self.q is not None else 0.0
        return X_b, Phi, (Q if np.ndim(Q) else np.zeros_like(Phi))

    def correct(self, X, dx):
        return X + dx

    def difference(self, X_a, X_b):
        return X_a - X_b


# --------------------------------------------------------------------------------------------------------------
# Sequential filter driver and RTS smoother
# --------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Observation:
    """One measurement of one instrument at one time.

    Attributes
    ----------
    t : float
        Time, s.
    z : array (m,)
        Measured values.
    h, H : callable
        ``h(t, X) -> (m,)``, ``H(t, X) -> (m, n)``.
    R : array (m, m)
        Noise covariance.
    label : str
        Instrument name (reported with the innovations).
    names : tuple of str
        Component names, length m.
    t_meas : float, optional
        The measurement's own time when it is processed at a nearby epoch ``t`` (the innovations report it).
    """

    t: float
    z: np.ndarray
    h: Callable[[float, np.ndarray], np.ndarray]
    H: Callable[[float, np.ndarray], np.ndarray]
    R: np.ndarray
    label: str = ""
    names: tuple = ()
    t_meas: float | None = None


INNOVATION_KEYS = ("t_s", "measurement", "component", "z", "h", "innovation", "innovation_sigma", "nis")
"""The keys of an innovation row (:class:`FilterResult`), in the order of the ``innovations`` dataset."""


class InnovationTable(collections.abc.Sequence):
    """Innovation rows held as columns (arrays): a sequence of the row dicts :func:`run_filter` records.

    Parameters
    ----------
    columns : dict
        :data:`INNOVATION_KEYS` -> array of one value per row (``measurement``, ``component``: strings).
    """

    def __init__(self, columns: dict):
        self.columns = {k: columns[k] for k in INNOVATION_KEYS}

    def __len__(self) -> int:
        return len(self.columns["t_s"])

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        return {k: (str(v[i]) if k in ("measurement", "component") else float(v[i])) for k, v in self.columns.items()}

    @classmethod
    def from_updates(cls, t, model, z, h, S, nis, labels, names, dims) -> "InnovationTable":
        """Rows of updates j (time ``t[j]``, model index ``model[j]`` with ``dims[model[j]]`` components): one row per
        component, in update then component order (as :func:`run_filter` records them); ``z``, ``h`` (N, m_max),
        ``S`` (N, m_max, m_max) zero-padded; ``labels[i]``, ``names[i]``: model i's label and component names."""
        model = np.asarray(model, int)
        n_upd, m_max = np.shape(z) if np.ndim(z) == 2 else (0, 1)
        m = np.asarray(dims, int)[model] if n_upd else np.zeros(0, int)
        mask = np.arange(m_max)[None, :] < m[:, None]  # (N, m_max), row-major = update then component
        rows, comp = np.nonzero(mask)
        z, h = np.asarray(z, float)[mask], np.asarray(h, float)[mask]
        sig = np.sqrt(np.asarray(S, float)[rows, comp, comp])
        label = np.array([str(x) for x in labels] or [""], dtype=object)[model[rows]]
        name_tab = np.array([[str(c) for c in nm] + [""] * (m_max - len(nm)) for nm in names] or [[""] * m_max],
                            dtype=object)
        return cls({"t_s": np.asarray(t, float)[rows], "measurement": label,
                    "component": name_tab[model[rows], comp], "z": z, "h": h, "innovation": z - h,
                    "innovation_sigma": sig, "nis": np.asarray(nis, float)[rows]})


def innovation_columns(innovations) -> dict:
    """The innovation rows of a :class:`FilterResult` as columns (:data:`INNOVATION_KEYS` -> sequence)."""
    if isinstance(innovations, InnovationTable):
        return dict(innovations.columns)
    return {k: [row[k] for row in innovations] for k in INNOVATION_KEYS}


@dataclass
class FilterResult:
    """Output of :func:`run_filter`; arrays are indexed by epoch k = 0..N (epoch 0 is the initial state).

    Attributes
    ----------
    t : (N+1,) epoch times, s
    X_prior, P_prior : predicted state (N+1, n) and covariance (N+1, n, n) at each epoch (epoch 0: initial)
    X_post, P_post : filtered state and covariance after the epoch's updates
    Phi : (N+1, n, n); ``Phi[k]`` maps epoch k-1 to epoch k (``Phi[0] = I``)
    innovations : sequence of dict, one per measurement component (keys :data:`INNOVATION_KEYS`): a list from
        :func:`run_filter`, an :class:`InnovationTable` (the same rows held as columns) from the compiled loop of
        :mod:`edlpipe.science.flight_filter`; :func:`innovation_columns` gives columns of either
    X_smooth, P_smooth : RTS-smoothed state and covariance (None unless smoothing was requested)
    """

    t: np.ndarray
    X_prior: np.ndarray
    P_prior: np.ndarray
    X_post: np.ndarray
    P_post: np.ndarray
    Phi: np.ndarray
    innovations: Sequence = field(default_factory=list)
    X_smooth: np.ndarray | None = None
    P_smooth: np.ndarray | None = None


def run_filter(
    t0: float,
    X0: np.ndarray,
    P0: np.ndarray,
    observations: Sequence[Observation],
    transition: Callable[[float, float, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
    *,
    q: Callable[[float, float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    process: ProcessModel | None = None,
    extra_times: Sequence[float] = (),
    iterations: int = 1,
    smoother: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> FilterResult:
    """Run the sequential EKF over time-ordered observations (Christian Fig. 2), optionally with RTS smoothing.

    Parameters
    ----------
    t0 : float
        Epoch of the initial state, s.
    X0, P0 : arrays (n_X,), (n, n)
        Initial state estimate and covariance (n = n_X for an additive process).
    observations : sequence of Observation
        Any order; sorted by time here (stable, so simultaneous measurements keep their order and are
        processed one after another, which equals a stacked update for uncorrelated instruments). Their ``H``
        is (m, n): with respect to the error state for an error-state process.
    transition : callable
        ``transition(t_a, t_b, X_a) -> (X_b, Phi(t_b, t_a))``, e.g. built on :func:`stm_finite_difference` or
        :func:`stm_variational` (an additive process); or None with ``process``.
    q : callable, optional
        ``q(t_a, t_b, X_a, Phi) -> Q_k`` with ``X_a`` the posterior (filtered) state at ``t_a``, the state the
        step starts from; None means no process noise (with ``transition`` only).
    process : ProcessModel, optional
        Instead of ``transition``/``q``: any process model (module docstring), e.g. the IMU-driven
        :class:`edlpipe.science.strapdown_process.StrapdownProcess`.
    extra_times : sequence of float
        Further epochs without measurements (output grid), s; times <= t0 are ignored.
    iterations : int
        Linearisations per update (1 = EKF).
    smoother : bool
        Also run the Rauch-Tung-Striebel backward pass.
    progress : callable, optional
        ``progress(done, total)`` called now and then.

    Returns
    -------
    FilterResult
    """
    if (process is None) == (transition is None):
        raise ValueError("run_filter needs either transition (with q) or a process model")
    if process is None:
        process = AdditiveProcess(transition, q)
    error_state = not process.additive
    obs = sorted(observations, key=lambda o: o.t)
    times = np.unique(np.concatenate([[t0], [o.t for o in obs if o.t >= t0],
                                      [t for t in extra_times if t > t0]]).astype(float))
    N = times.size
    X = np.asarray(X0, dtype=float).copy()
    P = np.asarray(P0, dtype=float).copy()
    nx, n = X.size, P.shape[0]
    Xm = np.empty((N, nx)); Pm = np.empty((N, n, n))
    Xp = np.empty((N, nx)); Pp = np.empty((N, n, n))
    Phis = np.empty((N, n, n))
    core = filter_core()  # compiled or reference, once for the run
    zero = np.zeros(n)
    records: list[dict] = []
    j = 0
    n_obs = len(obs)
    while j < n_obs and obs[j].t < t0:
        j += 1
    for k, tk in enumerate(times):
        first = j < n_obs and obs[j].t == tk
        if k == 0:
            Phi = np.eye(n)
        else:
            X, Phi, Q = process.propagate(times[k - 1], tk, X)  # from the posterior at t_a
            if first:  # time update and the first measurement update in one call of the core
                o = obs[j]
                h0, H0, z, R = _linearise(o, X)
                out, P, P1, S, nis = core.step(zero if error_state else X, P, Phi, Q, z - h0, H0, R)
                Xm[k], Pm[k], Phis[k] = X, P, Phi
                res = _iterate(core, X, P, z, lambda Y, o=o: o.h(o.t, Y), lambda Y, o=o: o.H(o.t, Y), R, h0,
                               (out, P1, S, nis), iterations, 0.0, process if error_state else None)
                X, P = res.X, res.P
                _record(records, o, res)
                j += 1
            else:
                P = core.predict(P, Phi, Q)
        if k == 0 or not first:
            Xm[k], Pm[k], Phis[k] = X, P, Phi
        while j < n_obs and obs[j].t == tk:
            o = obs[j]
            if error_state:
                h0, H0, z, R = _linearise(o, X)
                res = _iterate(core, X, P, z, lambda Y, o=o: o.h(o.t, Y), lambda Y, o=o: o.H(o.t, Y), R, h0,
                               core.update(zero, P, z - h0, H0, R), iterations, 0.0, process)
            else:
                res = ekf_update(X, P, o.z, lambda Y, o=o: o.h(o.t, Y), lambda Y, o=o: o.H(o.t, Y), o.R,
                                 iterations=iterations, core=core)
            X, P = res.X, res.P
            _record(records, o, res)
            j += 1
        Xp[k], Pp[k] = X, P
        if progress is not None and (k % 500 == 0 or k == N - 1):
            progress(k + 1, N)
    out = FilterResult(t=times, X_prior=Xm, P_prior=Pm, X_post=Xp, P_post=Pp, Phi=Phis, innovations=records)
    if smoother:
        out.X_smooth, out.P_smooth = rts_smooth(Xp, Pp, Xm, Pm, Phis, process=process if error_state else None,
                                                core=core)
    return out


def _linearise(o: Observation, X: np.ndarray):
    """h(X), H(X), z and R of observation ``o`` as float64 arrays."""
    h0 = np.atleast_1d(np.asarray(o.h(o.t, X), dtype=float))
    H0 = np.ascontiguousarray(np.atleast_2d(o.H(o.t, X)), dtype=float)
    return h0, H0, np.atleast_1d(np.asarray(o.z, dtype=float)), np.ascontiguousarray(np.atleast_2d(o.R), dtype=float)


def _record(records: list, o: Observation, res: UpdateResult) -> None:
    """One innovation row per measurement component."""
    sig = np.sqrt(np.diag(res.S))
    names = o.names or tuple(str(i) for i in range(res.z.size))
    for i in range(res.z.size):
        records.append(dict(t_s=float(o.t if o.t_meas is None else o.t_meas), measurement=o.label,
                            component=names[i], z=float(res.z[i]),
                            h=float(res.h_prior[i]), innovation=float(res.innovation[i]),
                            innovation_sigma=float(sig[i]), nis=res.nis))


def rts_smooth(
    X_post: np.ndarray, P_post: np.ndarray, X_prior: np.ndarray, P_prior: np.ndarray, Phi: np.ndarray,
    process: ProcessModel | None = None, core: FilterCore | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rauch-Tung-Striebel fixed-interval smoother (backward pass over the filter output).

    Parameters
    ----------
    X_post, P_post : (N, n_X), (N, n, n)
        Filtered estimates X_k^+, P_k^+.
    X_prior, P_prior : (N, n_X), (N, n, n)
        Predictions X_k^-, P_k^- (index 0 unused).
    Phi : (N, n, n)
        ``Phi[k]`` maps epoch k-1 to k.
    process : ProcessModel, optional
        An error-state process model (``additive = False``): the smoother then works in its error coordinates
        (notes). None: additive states.
    core : FilterCore, optional
        Compiled or reference core (default: as ``EDLPIPE_JIT`` selects).

    Returns
    -------
    X_s, P_s : smoothed states (N, n_X) and covariances (N, n, n)

    Notes
    -----
    C_k = P_k^+ Phi_{k+1}^T (P_{k+1}^-)^-1,
    X_k^s = X_k^+ + C_k (X_{k+1}^s - X_{k+1}^-),
    P_k^s = P_k^+ + C_k (P_{k+1}^s - P_{k+1}^-) C_k^T  (Rauch, Tung & Striebel 1965). For the extended filter
    the state differences are taken in the full state, i.e. about the filter's own reference trajectory. This is
    the "forward and backward passes" Christian et al. suggest at the end of section V.F.

    Error-state form: the linearised error dynamics run about the filter's posterior nominal trajectory; at epoch
    k the filter's correction is e_k = X_k^+ (-) X_k^- (zero where nothing was measured). With s_k = X_k^s (-) X_k^+
    the smoothed correction, the recursion above reads s_k = C_k (s_{k+1} + e_{k+1}) (first order in the
    corrections; the attitude reset of a global attitude error has the identity as Jacobian), i.e. the same
    recursion with X_post = 0 and X_prior = -e; then X_k^s = X_k^+ (+) s_k.
    """
    core = core or filter_core()
    if process is None:
        return core.rts(X_post, P_post, X_prior, P_prior, Phi)
    e = np.asarray(process.difference(X_post, X_prior), dtype=float)
    s, P_s = core.rts(np.zeros_like(e), P_post, -e, P_prior, Phi)
    return process.correct(X_post, s), P_s


# --------------------------------------------------------------------------------------------------------------
# Iterated (Gauss-Newton) smoother: relinearise the whole trajectory about the previous smoothed estimate
# --------------------------------------------------------------------------------------------------------------
class LinearizedProcess:
    """An error-state process model linearised about a fixed reference trajectory: an ADDITIVE model of the
    deviation d = X (-) X_ref, d_b = Phi d_a with the base model's Phi and Q along the reference.

    Parameters
    ----------
    base : ProcessModel
        The error-state model (``additive = False``).
    times : array (N,)
        The epochs, s.
    X_ref : array (N, n_X)
        The reference state at each epoch (the base model's own propagation from ``X_ref[0]``).
    """

    additive = True

    def __init__(self, base, times, X_ref):
        self.base = base
        self.n = base.n
        self.times = np.asarray(times, float)
        self.X_ref = np.asarray(X_ref, float)
        self._index = {float(t): i for i, t in enumerate(self.times)}

    def reference(self, t: float) -> np.ndarray:
        """The reference state at epoch ``t``."""
        return self.X_ref[self._index[float(t)]]

    def propagate(self, t_a, t_b, d_a):
        _, Phi, Q = self.base.propagate(t_a, t_b, self.reference(t_a))
        return Phi @ d_a, Phi, Q

    def correct(self, X, dx):
        return X + dx

    def difference(self, X_a, X_b):
        return X_a - X_b

    @classmethod
    def along(cls, base, times, X0) -> "LinearizedProcess":
        """The reference propagated by ``base`` from ``X0`` through ``times`` (no updates)."""
        X = np.empty((len(times), np.asarray(X0).size))
        X[0] = X0
        for k in range(1, len(times)):
            X[k] = base.propagate(times[k - 1], times[k], X[k - 1])[0]
        return cls(base, times, X)


def iterated_smoother(
    t0: float, X0: np.ndarray, P0: np.ndarray, observations: Sequence[Observation], process: ProcessModel, *,
    passes: int = 4, tol: float = 0.1, extra_times: Sequence[float] = (), coarse_times: Sequence[float] | None = None,
    iterations: int = 1, progress: Callable[[int, int], None] | None = None,
) -> tuple[FilterResult, list[float]]:
    """Iterated extended Kalman smoother: an EKF + RTS pass, then Gauss-Newton relinearisations of the whole
    trajectory about the previous smoothed estimate, until it changes by less than ``tol`` of its own sigma (at most
    ``passes`` passes in all).

    Pass 1 is :func:`run_filter` with the error-state ``process`` (the EKF linearises each measurement about its
    own forward estimate, which before the informative measurements can be far from the truth). Pass j > 1 takes
    the reference trajectory X_ref = the process's propagation of the previous pass's smoothed initial state, and
    runs a linearised Kalman filter and RTS smoother on the deviation d = X (-) X_ref (:class:`LinearizedProcess`:
    dynamics linear about X_ref; the prior mean is X0 (-) X_ref[0], not zero; measurements linearised about
    X_ref too, h(X_ref) + H(X_ref) d -- not about the forward estimate, which would bring back the first pass's
    linearisation error). The smoothed estimate is X_ref (+) d_s. This is Gauss-Newton on the batch problem
    min |x0 - X0|^2_P0^-1 + sum |z - h(x_k)|^2_R^-1 (Bell 1994; Sarkka 2013 section 11.3, the iterated extended
    RTS smoother): where the first pass's linearisation error is larger than the measurement noise (a trajectory
    kilometres off before a landing fix) the later passes remove it.

    With ``coarse_times``, the passes run on those epochs (plus the measurement times) instead of ``extra_times``
    until one moves the trajectory by less than 10 ``tol``: epochs without measurements change neither the
    filter's nor the smoother's result at the others, so a coarse grid gives the same reference for the next pass
    at a fraction of the cost. The passes from then on (Gauss-Newton converges quadratically: usually one) run on
    ``extra_times``, until one moves it by less than ``tol``.

    Returns
    -------
    FilterResult, list of float
        The last pass (its ``X_*`` are full states, ``P_*`` error covariances, innovations of the last pass), and
        for each relinearising pass the largest change of the smoothed trajectory against the previous pass, in
        smoothed sigmas (over every common epoch and state component): the convergence record.
    """
    fine = np.asarray(extra_times, float)
    coarse = fine if coarse_times is None or passes <= 1 else np.asarray(coarse_times, float)
    res = run_filter(t0, X0, P0, observations, process=process, extra_times=coarse, iterations=iterations,
                     smoother=True, progress=progress)
    changes: list[float] = []
    done, on_fine = 1, coarse is fine
    while done < passes:
        if changes and on_fine and changes[-1] < tol:
            break
        # Gauss-Newton converges quadratically: once a coarse pass moves the trajectory by less than 10 tol, the
        # next (last) pass moves it by far less than tol, so it is run on the output grid
        grid = fine if (coarse is fine or (changes and changes[-1] < 10.0 * tol) or done + 1 == passes) else coarse
        t_prev, X_prev = res.t, res.X_smooth
        del res  # the previous pass's covariances are not needed any more (memory: ~4 N n^2 floats)
        t = np.unique(np.concatenate([[t0], [o.t for o in observations if o.t >= t0], grid[grid > t0]]))
        lin = LinearizedProcess.along(process, t, X_prev[0])
        obs = [_linearised_about(o, lin.reference(o.t)) for o in observations]
        d0 = process.difference(X0, lin.X_ref[0])
        dres = run_filter(t0, d0, P0, obs, process=lin, extra_times=t, iterations=iterations, smoother=True,
                          progress=progress)
        if not np.array_equal(dres.t, t):
            raise RuntimeError("iterated_smoother: the linearised pass has other epochs than its reference")
        Xr = lin.X_ref
        res = FilterResult(t=t, X_prior=process.correct(Xr, dres.X_prior), P_prior=dres.P_prior,
                           X_post=process.correct(Xr, dres.X_post), P_post=dres.P_post, Phi=dres.Phi,
                           innovations=dres.innovations, X_smooth=process.correct(Xr, dres.X_smooth),
                           P_smooth=dres.P_smooth)
        del dres
        _, i_new, i_old = np.intersect1d(t, t_prev, return_indices=True)
        sig = np.sqrt(np.clip(np.einsum("kii->ki", res.P_smooth[i_new]), np.finfo(float).tiny, None))
        changes.append(float(np.max(np.abs(process.difference(res.X_smooth[i_new], X_prev[i_old])) / sig)))
        done, on_fine = done + 1, grid is fine
    return res, changes


def _linearised_about(o: Observation, X_ref: np.ndarray) -> Observation:
    """``o`` with h linearised about the reference state: h(d) = h(X_ref) + H(X_ref) d (Gauss-Newton)."""
    h0 = np.atleast_1d(np.asarray(o.h(o.t, X_ref), dtype=float))
    H0 = np.ascontiguousarray(np.atleast_2d(o.H(o.t, X_ref)), dtype=float)
    return Observation(o.t, o.z, lambda t, d: h0 + H0 @ d, lambda t, d: H0, o.R, o.label, o.names, o.t_meas)
