"""Compiled flight model: the fused 3-DOF right-hand side, DOP853 integration and the finite-difference STM.

:class:`CompiledFlightModel` is :class:`edlpipe.science.flight_model.FlightModel` packed into arrays for numba
kernels (:mod:`edlpipe.science.compiled`), with the same equations in the same order:

* right-hand side (Christian Eq. 1-6 with drag only): the tabulated atmosphere (log-linear density, exponential
  extrapolation, linear sound speed) at the vehicle's or the time-registered altitude, the density bias of a
  7-row state (rho exp(b), drifting as -b / tau_b or not at all), the aero table's common-breakpoint polynomials
  in Mach blended linearly in alpha (:class:`edlpipe.science.aero.AeroTable`), the rarefied bridge at the local
  Knudsen number (hard-sphere mean free path, sine-squared weight, C_N scaled with C_A), the parachute inflation
  curve (Eq. 32), the segment's mass and area, zonal radial gravity;
* :func:`dop853_kernel`: the embedded Dormand-Prince 8(5,3) pair with scipy's tableau, starting step, error norm
  and step-size control (the algorithm of :func:`edlpipe.science.rk.integrate_embedded`, i.e. of
  ``solve_ivp(method="DOP853")``) on a stack of states integrated as one system, piece by piece between the
  breakpoints;
* :func:`transition_kernel`: state and forward-difference STM (Christian section III.B step rule), the reference
  and its perturbations integrated together (:func:`edlpipe.science.stm.propagate_batched`); the longitude's
  column is the exact unit vector (no right-hand side depends on it), so it is not integrated.

A model packs when every part is tabular: a :class:`~edlpipe.science.flight_model.TabulatedAtmosphere`, aero
models with ``kernel_tables()`` (one table shared by the segments that have aero), gravity with ``zonal_terms()``,
a constant angle of attack or an :class:`~edlpipe.science.flight_model.AlphaHistory`. Otherwise
:meth:`FlightModel.compiled` returns None and the numpy path runs. The numpy path is the reference: the tests
compare the two (floating-point functions such as exp, log10 and sin may differ by an ulp between numpy and
LLVM, so the paths agree to rounding, not bit for bit).

References
----------
Christian, J. A., Verges, A. M., Braun, R. D., AIAA 2007-6192, Eq. 1-6, 12, 32; section III.B.
Hairer, E., Norsett, S. P., Wanner, G., Solving Ordinary Differential Equations I, 2nd ed., 1993 (DOP853).
"""

from __future__ import annotations

import math

import numpy as np

from . import compiled
from .aero import D_CO2_HARD_SPHERE_M, M_CO2_KG_MOL, N_AVOGADRO_PER_MOL

__all__ = ["CompiledFlightModel", "pack_flight_model", "rhs_kernel", "dop853_kernel", "transition_kernel",
           "specific_forces_kernel"]

_SQRT2_PI = math.sqrt(2.0) * math.pi  # the hard-sphere mean free path's factor, as aero.mean_free_path_m forms it


# ---------------------------------------------------------------------------------------------- packing
def pack_flight_model(fm):
    """The arrays of :class:`CompiledFlightModel` for ``fm``, or None if some part of it is not tabular."""
    atm = fm.atmosphere
    if not hasattr(atm, "kernel_tables") or not hasattr(fm.gravity, "zonal_terms"):
        return None
    alpha = fm.alpha_rad
    if callable(alpha):
        if not hasattr(alpha, "kernel_tables"):
            return None
        alpha_t, alpha_v = (compiled.as_array(a) for a in alpha.kernel_tables())
    else:
        alpha_t, alpha_v = np.zeros(1), np.full(1, float(alpha))
    tables = [s.aero for s in fm.segments if s.aero is not None]
    if tables and (not all(hasattr(a, "kernel_tables") for a in tables) or any(a is not tables[0] for a in tables)):
        return None
    rarefied = bool(fm.rarefied and tables and hasattr(tables[0], "knudsen"))
    if tables:
        grid, poly, nodes, ca_fm, kn_c, kn_fm, ref_len = tables[0].kernel_tables()
        if rarefied and ref_len is None:
            return None  # the numpy path raises the aero model's error
        aero = (compiled.as_array(grid), compiled.as_array(poly),
                compiled.as_array(nodes), float(ca_fm), float(np.log10(kn_c)), float(np.log10(kn_fm)),
                float(ref_len or 1.0))
    else:
        aero = (np.zeros(1), np.zeros((1, 1, 4, 2)), np.zeros(1), 0.0, 0.0, 1.0, 1.0)
    h, lnrho, a, slope_lo, slope_hi = atm.kernel_tables()
    chute = fm.parachute
    segs = fm.segments
    vehicle = (np.array([s.start_s for s in segs], float), np.array([s.mass_kg for s in segs], float),
               np.array([s.ref_area_m2 for s in segs], float), np.array([s.aero is not None for s in segs]),
               np.array([s.parachute for s in segs]),
               float(chute.cd0 if chute else 0.0), float(chute.area_m2 if chute else 0.0),
               float(chute.inflation_start_s if chute else 0.0), float(chute.full_inflation_s if chute else 1.0),
               float(chute.exponent if chute else 1.0), alpha_t, alpha_v,
               -1.0 if fm.mach_for_aero is None else float(fm.mach_for_aero), rarefied)
    gm, r_ref, j2 = fm.gravity.zonal_terms()
    reg = getattr(fm, "registration", None)
    t_reg, h_reg = (np.zeros(0), np.zeros(0)) if reg is None else (compiled.as_array(x) for x in reg)
    tau = getattr(fm, "density_bias_time_s", None)
    env = (compiled.as_array(h), compiled.as_array(lnrho), compiled.as_array(a),
           float(slope_lo), float(slope_hi), float(gm), float(r_ref), float(j2), float(fm.omega_rad_s),
           float(fm.r_ref_m), t_reg, h_reg, -1.0 if tau is None else float(tau))
    return env, aero, vehicle


class CompiledFlightModel:
    """A packed :class:`~edlpipe.science.flight_model.FlightModel` (build it with ``fm.compiled()``).

    The kernels are called with flat arguments (arrays and one vector of scalars, :func:`_flat`): numba checks
    the types of tuple arguments element by element in Python at every call, of arrays in C.
    """

    def __init__(self, fm, packed):
        self.env, self.aero, self.vehicle = packed
        self.breakpoints = compiled.as_array(fm.breakpoints())
        from .rk import _tableau  # scipy's DOP853 coefficients (scipy imported here: a stage is computing)

        from scipy.integrate import DOP853

        tab = _tableau("DOP853")
        self.tableau = tuple(compiled.as_array(tab[k]) for k in ("A", "B", "C", "E3", "E5"))
        self.dense_tableau = tuple(compiled.as_array(x) for x in (DOP853.A_EXTRA, DOP853.C_EXTRA, DOP853.D))
        self.flat = _flat(self.env, self.aero, self.vehicle)
        self._atol = {}

    def _vec(self, value, n: int) -> np.ndarray:
        """``value`` (scalar or per component) as a float64 vector of n, memoised (tolerances and step floors are
        the same at every epoch)."""
        key = (n, value if np.ndim(value) == 0 else tuple(np.asarray(value, float).tolist()))
        if key not in self._atol:
            self._atol[key] = np.array(np.broadcast_to(np.asarray(value, float), (n,)))  # a writable copy
        return self._atol[key]

    def rhs(self, t_s: float, X, seg: int = -1) -> np.ndarray:
        """dX/dt at one state (6 or 7 rows; ``seg`` -1: the segment containing ``t_s``)."""
        out = np.empty(np.size(X))
        rhs_entry_kernel(float(t_s), compiled.as_array(X), int(seg), *self.flat, out)
        return out

    def specific_forces(self, t_s: float, X, seg: int = -1) -> tuple[float, float]:
        """(D/m, sensed axial acceleration) in m/s^2 at one state (FlightModel's drag and axial accelerations)."""
        return forces_entry_kernel(float(t_s), compiled.as_array(X), int(seg), *self.flat)

    def axial_acceleration(self, t_s: float, X):
        """Sensed axial acceleration (m/s^2) at one state (n,) or at the columns of a stack (n, k) at one time
        (FlightModel.axial_acceleration)."""
        X = compiled.as_array(X)
        if X.ndim == 1:
            return forces_entry_kernel(float(t_s), X, -1, *self.flat)[1]
        out = np.empty(X.shape[1])
        forces_stack_entry_kernel(float(t_s), X, *self.flat, out)
        return out

    def log_density(self, alt_m: float) -> float:
        """ln rho at one altitude (TabulatedAtmosphere.log_density)."""
        h, lnrho, _, lo, hi = self.env[:5]
        return log_density_kernel(float(alt_m), h, lnrho, lo, hi)

    def propagate_stack(self, t0: float, t1: float, X0, rtol: float, atol) -> np.ndarray:
        """States (k, n) at ``t1`` of the stack ``X0`` (k, n) integrated as one system (breakpoints respected)."""
        Y = np.array(np.atleast_2d(np.asarray(X0, float)).T, order="C")
        code = propagate_entry_kernel(float(t0), float(t1), Y, self.breakpoints, float(rtol),
                                      self._vec(atol, Y.shape[0]), *self.tableau, *self.flat)
        _check(code, t0, t1)
        return Y.T.copy()

    def integrate_dense(self, t0: float, t1: float, y0, seg: int, rtol: float, atol, t_out, max_steps: int = 100_001):
        """One integration piece of :meth:`FlightModel.propagate`: ``(y1, X_out, step_times)`` from ``y0`` at
        ``t0`` to ``t1`` in segment ``seg``, with DOP853's dense output at ``t_out`` (ordered from t0 to t1)."""
        y = np.array(y0, float)
        t_out = compiled.as_array(t_out)
        X_out = np.empty((t_out.size, y.size))
        steps = np.empty(max_steps)
        code = propagate_dense_entry_kernel(float(t0), float(t1), y, int(seg), float(rtol), self._vec(atol, y.size),
                                            *self.tableau, *self.dense_tableau, *self.flat, t_out, X_out, steps)
        _check(code, t0, t1)
        return y, X_out, steps[:code + 1].copy()

    def transition(self, t0: float, t1: float, X0, rel_step: float, max_step: float, rtol: float, atol,
                   min_step=0.0):
        """``(X1, Phi)``: state at ``t1`` and the forward-difference STM (Christian section III.B)."""
        X0 = compiled.as_array(X0)
        n = X0.size
        return self.transition_function(rel_step, max_step, rtol, self._vec(atol, n), self._vec(min_step, n))(
            t0, t1, X0)

    def transition_function(self, rel_step: float, max_step: float, rtol: float, atol, min_step):
        """:meth:`transition` with its settings bound once (``atol`` and ``min_step`` float64 vectors of the
        state's length): the EKF calls it at every epoch."""
        args = (float(rel_step), float(max_step), compiled.as_array(min_step), self.breakpoints, float(rtol),
                compiled.as_array(atol), *self.tableau, *self.flat)
        n = args[2].size
        kernel = transition_entry_kernel.dispatcher

        def transition(t0, t1, X0):
            X1 = np.empty(n)
            Phi = np.empty((n, n))
            code = kernel(float(t0), float(t1), compiled.as_array(X0), *args, X1, Phi)
            if code < 0:
                _check(code, t0, t1)
            return X1, Phi

        return transition


def _check(code: int, t0: float, t1: float) -> None:
    if code == -1:
        raise RuntimeError(f"compiled DOP853: step size too small on [{t0}, {t1}] s")
    if code == -2:
        raise RuntimeError(f"compiled DOP853: more than 100000 steps on [{t0}, {t1}] s")


def _flat(env, aero, vehicle):
    """The packed model as flat kernel arguments: its arrays, then one float64 vector of its scalars."""
    h, lnrho, a, slope_lo, slope_hi, gm, r_grav, j2, omega, r_ref, t_reg, h_reg, tau = env
    grid, poly, nodes, ca_fm, lg_c, lg_fm, ref_len = aero
    starts, mass, area, has_aero, chute, cd0, s0, t_si, t_fi, n_exp, alpha_t, alpha_v, fixed_mach, rarefied = vehicle
    scalars = np.array([slope_lo, slope_hi, gm, r_grav, j2, omega, r_ref, ca_fm, lg_c, lg_fm, ref_len, cd0, s0,
                        t_si, t_fi, n_exp, fixed_mach, float(rarefied), tau], float)
    return (h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute, alpha_t, alpha_v,
            scalars)


@compiled.kernel(inline="always")
def _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute, alpha_t, alpha_v, sc):
    """The (env, aero, vehicle) tuples of :func:`_flat`'s arguments (inside kernels tuples cost nothing)."""
    env = (h, lnrho, a, sc[0], sc[1], sc[2], sc[3], sc[4], sc[5], sc[6], t_reg, h_reg, sc[18])
    aero = (grid, poly, nodes, sc[7], sc[8], sc[9], sc[10])
    vehicle = (starts, mass, area, has_aero, chute, sc[11], sc[12], sc[13], sc[14], sc[15], alpha_t, alpha_v,
               sc[16], sc[17] != 0.0)
    return env, aero, vehicle


# ---------------------------------------------------------------------------------------------- model kernels
@compiled.kernel(inline="always")
def interp_kernel(x, xp, fp):
    """numpy.interp at one point (ends held), with numpy's formula slope (x - xp[j]) + fp[j]."""
    n = xp.shape[0]
    if x != x:
        return x
    if x >= xp[n - 1]:
        return fp[n - 1]
    if x <= xp[0]:
        return fp[0]
    j = np.searchsorted(xp, x, side="right") - 1
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    y = slope * (x - xp[j]) + fp[j]
    if y != y:  # numpy tries the other end when the formula gives nan
        y = slope * (x - xp[j + 1]) + fp[j + 1]
    return y


@compiled.kernel(inline="always")
def log_density_kernel(alt, h, lnrho, slope_lo, slope_hi):
    """ln rho (TabulatedAtmosphere.log_density) at one altitude, m."""
    n = h.shape[0]
    if alt < h[0]:
        return lnrho[0] + slope_lo * (alt - h[0])
    if alt > h[n - 1]:
        return lnrho[n - 1] + slope_hi * (alt - h[n - 1])
    return interp_kernel(alt, h, lnrho)


@compiled.kernel(inline="always")
def _segment_of(t, starts):
    k = np.searchsorted(starts, t, side="right") - 1
    return min(max(k, 0), starts.shape[0] - 1)


@compiled.kernel(inline="always")
def _coefficients(alpha, mach, rho, aero, rarefied):
    """(C_A, C_N) of the packed aero table at (alpha, Mach), bridged at the Knudsen number of ``rho``."""
    grid, poly, nodes, ca_fm, lg_c, lg_fm, ref_len = aero
    ng = grid.shape[0]
    mc = min(max(mach, grid[0]), grid[ng - 1])
    i = np.searchsorted(grid, mc, side="right") - 1
    dx = mc - grid[i]
    na = nodes.shape[0]
    if na == 1:
        c00, c10, c20, c30 = poly[0, i, 0, 0], poly[0, i, 1, 0], poly[0, i, 2, 0], poly[0, i, 3, 0]
        c01, c11, c21, c31 = poly[0, i, 0, 1], poly[0, i, 1, 1], poly[0, i, 2, 1], poly[0, i, 3, 1]
    else:
        a = abs(alpha)
        k = min(max(np.searchsorted(nodes, a, side="right") - 1, 0), na - 2)
        w = min(max((a - nodes[k]) / (nodes[k + 1] - nodes[k]), 0.0), 1.0)
        u = 1.0 - w
        c00 = u * poly[k, i, 0, 0] + w * poly[k + 1, i, 0, 0]
        c10 = u * poly[k, i, 1, 0] + w * poly[k + 1, i, 1, 0]
        c20 = u * poly[k, i, 2, 0] + w * poly[k + 1, i, 2, 0]
        c30 = u * poly[k, i, 3, 0] + w * poly[k + 1, i, 3, 0]
        c01 = u * poly[k, i, 0, 1] + w * poly[k + 1, i, 0, 1]
        c11 = u * poly[k, i, 1, 1] + w * poly[k + 1, i, 1, 1]
        c21 = u * poly[k, i, 2, 1] + w * poly[k + 1, i, 2, 1]
        c31 = u * poly[k, i, 3, 1] + w * poly[k + 1, i, 3, 1]
    ca = c00 + dx * (c10 + dx * (c20 + dx * c30))
    cn = c01 + dx * (c11 + dx * (c21 + dx * c31))
    if alpha < 0.0:
        cn = -cn
    if rarefied:
        nd = max(rho, 1e-30) * N_AVOGADRO_PER_MOL / M_CO2_KG_MOL  # aero.mean_free_path_m, knudsen_number
        kn = 1.0 / (_SQRT2_PI * D_CO2_HARD_SPHERE_M ** 2 * nd) / ref_len
        x = min(max((np.log10(max(kn, 0.0)) - lg_c) / (lg_fm - lg_c), 0.0), 1.0)
        if x > 0.0:  # the weight is exactly 0 in the continuum (sin 0): C_A and C_N unchanged
            s = np.sin(0.5 * np.pi * x)
            wb = s * s
            ca_b = ca + wb * (ca_fm - ca)
            cn = cn * (ca_b / ca)
            ca = ca_b
    return ca, cn


@compiled.kernel(inline="always")
def _time_terms(t, seg, env, vehicle):
    """What the forces take from the time alone (shared by every state of a stack): the segment; the registered
    altitude with its ln rho and sound speed (NaN when the density is read at the vehicle's altitude); alpha with
    its cosine and sine; the parachute's drag area C_D0 S_0 f(t) (Eq. 32)."""
    h, lnrho, a_tab, slope_lo, slope_hi, gm, r_grav, j2, omega, r_ref, t_reg, h_reg, tau = env
    starts, mass, area, has_aero, chute, cd0, s0, t_si, t_fi, n_exp, alpha_t, alpha_v, fixed_mach, rarefied = vehicle
    k = _segment_of(t, starts) if seg < 0 else seg
    alt = np.nan
    ln_rho = np.nan
    a_s = np.nan
    if t_reg.shape[0] > 0 and t <= t_reg[t_reg.shape[0] - 1]:  # time-registered density (FlightModel.registration)
        alt = interp_kernel(t, t_reg, h_reg)
        ln_rho = log_density_kernel(alt, h, lnrho, slope_lo, slope_hi)
        a_s = interp_kernel(alt, h, a_tab)
    alpha = alpha_v[0] if alpha_t.shape[0] == 1 else interp_kernel(t, alpha_t, alpha_v)
    chute_area = 0.0
    if chute[k]:
        x = min(max((t - t_si) / (t_fi - t_si), 0.0), 1.0)
        chute_area = cd0 * s0 * x ** n_exp
    return k, alt, ln_rho, a_s, alpha, np.cos(alpha), np.sin(alpha), chute_area


@compiled.kernel(inline="always")
def _forces(X, terms, env, aero, vehicle):
    """(D/m, sensed axial acceleration) at state X given :func:`_time_terms` (FlightModel.aero_terms)."""
    h, lnrho, a_tab, slope_lo, slope_hi = env[0], env[1], env[2], env[3], env[4]
    r_ref = env[9]
    mass, area, has_aero, chute, fixed_mach, rarefied = vehicle[1], vehicle[2], vehicle[3], vehicle[4], vehicle[12], \
        vehicle[13]
    k, alt, ln_rho, a_s, alpha, c_alpha, s_alpha, chute_area = terms
    if alt != alt:  # density at the vehicle's altitude
        alt = X[0] - r_ref
        ln_rho = log_density_kernel(alt, h, lnrho, slope_lo, slope_hi)
        if has_aero[k] and fixed_mach < 0.0:
            a_s = interp_kernel(alt, h, a_tab)
    v = X[3]
    rho = np.exp(ln_rho)
    if X.shape[0] > 6:  # the density bias b = ln(rho / rho_nom), 7th state
        rho = rho * np.exp(X[6])
    q = 0.5 * rho * v ** 2
    cd_area = 0.0
    ca_area = 0.0
    if has_aero[k]:
        mach = fixed_mach if fixed_mach >= 0.0 else v / a_s
        ca, cn = _coefficients(alpha, mach, rho, aero, rarefied)
        cd_area = (ca * c_alpha + cn * s_alpha) * area[k]
        ca_area = ca * area[k]
    if chute[k]:
        cd_area = cd_area + chute_area
        ca_area = ca_area + chute_area
    return q * cd_area / mass[k], q * ca_area / mass[k]


@compiled.kernel(inline="always")
def specific_forces_kernel(t, X, seg, env, aero, vehicle):
    """(D/m, sensed axial acceleration q (C_A S + C_D0 S_0 f) / m) at one state (FlightModel.aero_terms)."""
    return _forces(X, _time_terms(t, seg, env, vehicle), env, aero, vehicle)


@compiled.kernel(inline="always")
def rhs_kernel(t, X, seg, env, aero, vehicle, out):
    """dX/dt of Christian Eq. 1-6 (drag only, zonal radial gravity) at one state into ``out`` (6,), with the
    density bias's drift as a 7th row when X has seven."""
    _rhs_terms(X, _time_terms(t, seg, env, vehicle), env, aero, vehicle, out)


@compiled.kernel(inline="always")
def _rhs_terms(X, terms, env, aero, vehicle, out):
    """:func:`rhs_kernel` given :func:`_time_terms`."""
    D, _ = _forces(X, terms, env, aero, vehicle)
    gm, r_grav, j2, w = env[5], env[6], env[7], env[8]
    r, phi, v, gam, psi = X[0], X[2], X[3], X[4], X[5]
    s = np.sin(phi)
    g = gm / r ** 2 * (1.0 - 1.5 * j2 * (r_grav / r) ** 2 * (3.0 * s * s - 1.0))  # J2Gravity.radial
    sg, cg = np.sin(gam), np.cos(gam)
    sf, cf = s, np.cos(phi)
    sp, cp = np.sin(psi), np.cos(psi)
    w2rc = w * w * r * cf
    out[0] = -v * sg
    out[1] = v * cg * cp / (r * cf)
    out[2] = v * cg * sp / r
    out[3] = -D + g * sg - w2rc * (sg * cf + cg * sf * sp)
    # Eq. 5-6 with L = 0 (dynamics3dof.eom's terms in its order; the lift terms add exactly nothing)
    out[4] = (g * cg - v * v / r * cg - 2 * w * v * cf * cp - w2rc * (cg * cf - sg * sf * sp)) / v
    out[5] = (-(v * v / r * cg * cp * sf / cf) - 2 * w * v * (sg / cg * cf * sp + sf) - w2rc * sf * cp / cg) / v
    if X.shape[0] > 6:  # density bias: Gauss-Markov drift -b / tau, or a random walk (FlightModel.density_bias_rate)
        tau = env[12]
        out[6] = -X[6] / tau if tau > 0.0 else 0.0


@compiled.kernel
def _rhs_stack(t, Y, seg, env, aero, vehicle, F):
    """dY/dt for a stack Y (n, k) of states (n = 6, or 7 with the density bias), column by column, into F."""
    n, k = Y.shape
    x = np.empty(n)
    f = np.empty(n)
    terms = _time_terms(t, seg, env, vehicle)  # once for all states of the stack
    for j in range(k):
        for i in range(n):
            x[i] = Y[i, j]
        _rhs_terms(x, terms, env, aero, vehicle, f)
        for i in range(n):
            F[i, j] = f[i]


# ---------------------------------------------------------------------------------------------- integration
@compiled.kernel
def _rms_scaled(F, scale):
    """sqrt(mean((F / scale)^2)) over all components."""
    s = 0.0
    for i in range(F.shape[0]):
        for j in range(F.shape[1]):
            v = F[i, j] / scale[i, j]
            s += v * v
    return np.sqrt(s / F.size)


@compiled.kernel
def dop853_kernel(t0, t1, Y, seg, rtol, atol, tableau, env, aero, vehicle):
    """Integrate the stack Y (6, k) in place from t0 to t1 with DOP853 (rk.integrate_embedded's algorithm).

    Returns the number of accepted steps; -1 if the step size fell below the resolution of t, -2 after
    100,000 steps.
    """
    none = np.empty(0)
    return dop853_dense_kernel(t0, t1, Y, seg, rtol, atol, tableau, (none.reshape(0, 0), none, none.reshape(0, 0)),
                               env, aero, vehicle, none, np.empty((0, 0)), none)


@compiled.kernel
def dop853_dense_kernel(t0, t1, Y, seg, rtol, atol, tableau, extra, env, aero, vehicle, t_out, X_out, steps_out):
    """:func:`dop853_kernel` with scipy's DOP853 dense output and step record (for one state, Y (6, 1)).

    ``t_out`` (m,): output times inside [t0, t1], ordered in the direction of integration; each is evaluated
    with the interpolant (scipy's ``Dop853DenseOutput``: ``extra`` = (A_EXTRA, C_EXTRA, D), three more stages
    per step) of the first step that reaches it, into ``X_out`` (m, 6). ``steps_out`` (if not empty) receives
    t0 and every accepted step's end time. Empty ``t_out``: no dense output.
    """
    A, B, C, E3, E5 = tableau
    A_EX, C_EX, D = extra
    s = B.shape[0]
    n, k = Y.shape
    if steps_out.shape[0] > 0:
        steps_out[0] = t0
    if t0 == t1:
        return 0
    dense = t_out.shape[0] > 0
    n_out = 0
    direction = 1.0 if t1 > t0 else -1.0
    K = np.empty((s + 1 + A_EX.shape[0], n, k))
    F = np.empty((7, n))

    f = np.empty((n, k))
    scale = np.empty((n, k))
    _rhs_stack(t0, Y, seg, env, aero, vehicle, f)
    # starting step (Hairer, Norsett & Wanner II.4 as scipy's select_initial_step)
    interval = abs(t1 - t0)
    for i in range(n):
        for j in range(k):
            scale[i, j] = atol[i] + abs(Y[i, j]) * rtol
    d0 = _rms_scaled(Y, scale)
    d1 = _rms_scaled(f, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    Y1 = Y + h0 * direction * f
    f1 = np.empty((n, k))
    _rhs_stack(t0 + h0 * direction, Y1, seg, env, aero, vehicle, f1)
    d2 = _rms_scaled(f1 - f, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100 * h0, h1, interval)
    exponent = -1.0 / 8.0
    t = t0
    Yn = np.empty((n, k))
    fn = np.empty((n, k))
    tmp = np.empty((n, k))
    for step in range(100_000):
        min_step = 10.0 * abs(np.nextafter(t, direction * np.inf) - t)
        h_abs = max(h_abs, min_step)
        rejected = False
        while True:
            if h_abs < min_step:
                return -1
            t_new = t + h_abs * direction
            if direction * (t_new - t1) > 0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for st in range(1, s):
                for i in range(n):
                    for j in range(k):
                        acc = 0.0
                        for q in range(st):
                            acc += K[q, i, j] * A[st, q]
                        tmp[i, j] = Y[i, j] + acc * h
                _rhs_stack(t + C[st] * h, tmp, seg, env, aero, vehicle, K[st])
            for i in range(n):
                for j in range(k):
                    acc = 0.0
                    for q in range(s):
                        acc += K[q, i, j] * B[q]
                    Yn[i, j] = Y[i, j] + h * acc
            _rhs_stack(t + h, Yn, seg, env, aero, vehicle, fn)
            K[s] = fn
            n5 = 0.0
            n3 = 0.0
            for i in range(n):
                for j in range(k):
                    sc = atol[i] + max(abs(Y[i, j]), abs(Yn[i, j])) * rtol
                    e5 = 0.0
                    e3 = 0.0
                    for q in range(s + 1):
                        e5 += K[q, i, j] * E5[q]
                        e3 += K[q, i, j] * E3[q]
                    n5 += (e5 / sc) ** 2
                    n3 += (e3 / sc) ** 2
            if n5 == 0.0 and n3 == 0.0:
                err = 0.0
            else:
                err = abs(h) * n5 / np.sqrt((n5 + 0.01 * n3) * (n * k))
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** exponent)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(0.2, 0.9 * err ** exponent)
            rejected = True
        if dense:
            for e in range(A_EX.shape[0]):  # scipy's DOP853._dense_output_impl
                st = s + 1 + e
                for i in range(n):
                    for j in range(k):
                        acc = 0.0
                        for q in range(st):
                            acc += K[q, i, j] * A_EX[e, q]
                        tmp[i, j] = Y[i, j] + acc * h
                _rhs_stack(t + C_EX[e] * h, tmp, seg, env, aero, vehicle, K[st])
            for i in range(n):
                dy = Yn[i, 0] - Y[i, 0]
                F[0, i] = dy
                F[1, i] = h * K[0, i, 0] - dy
                F[2, i] = 2 * dy - h * (fn[i, 0] + K[0, i, 0])
                for r in range(D.shape[0]):
                    acc = 0.0
                    for q in range(D.shape[1]):
                        acc += D[r, q] * K[q, i, 0]
                    F[3 + r, i] = h * acc
            while n_out < t_out.shape[0] and direction * (t_out[n_out] - t_new) <= 0:
                x = (t_out[n_out] - t) / h
                for i in range(n):
                    yv = 0.0
                    for p in range(7):
                        yv += F[6 - p, i]
                        yv *= x if p % 2 == 0 else 1 - x
                    X_out[n_out, i] = yv + Y[i, 0]
                n_out += 1
        t = t_new
        Y[:, :] = Yn
        f[:, :] = fn
        if steps_out.shape[0] > step + 1:
            steps_out[step + 1] = t
        if direction * (t - t1) >= 0:
            return step + 1
    return -2


@compiled.kernel
def dop853_pieces_kernel(t0, t1, Y, breakpoints, rtol, atol, tableau, env, aero, vehicle):
    """:func:`dop853_kernel` piece by piece between the breakpoints strictly inside (t0, t1), each piece with the
    segment at its midpoint (stm.propagate_batched's rule); returns the total accepted steps or a negative code."""
    lo, hi = min(t0, t1), max(t0, t1)
    nb = breakpoints.shape[0]
    inner = np.empty(nb)
    m = 0
    for b in range(nb):
        if lo < breakpoints[b] < hi:
            inner[m] = breakpoints[b]
            m += 1
    edges = np.empty(m + 2)
    edges[0] = t0
    for b in range(m):
        edges[b + 1] = inner[b] if t1 > t0 else inner[m - 1 - b]
    edges[m + 1] = t1
    starts = vehicle[0]
    total = 0
    for p in range(m + 1):
        a, b = edges[p], edges[p + 1]
        if a == b:
            continue
        seg = _segment_of(0.5 * (a + b), starts)
        steps = dop853_kernel(a, b, Y, seg, rtol, atol, tableau, env, aero, vehicle)
        if steps < 0:
            return steps
        total += steps
    return total


LONGITUDE = 1
"""Index of the longitude theta in the state: no right-hand side row depends on it (Christian Eq. 1-6 over a
spherical atmosphere read in altitude or time, zonal gravity, no winds), so its STM column is exactly e_theta."""


@compiled.kernel
def transition_kernel(t0, t1, X0, rel_step, max_step, min_step, breakpoints, rtol, atol, tableau, env, aero, vehicle,
                      X1, Phi):
    """State X1 at t1 and the forward-difference STM Phi (n, n) from X0 (n,) at t0 (Christian Eq. 12, step rule of
    section III.B with stm.fd_step_sizes' per-component floor ``min_step``): the reference and its perturbations
    integrated as one system (stm.propagate_batched). Returns the accepted steps (negative: integration failed, see
    :func:`dop853_kernel`).

    The longitude's column is the unit vector (:data:`LONGITUDE`: the dynamics do not depend on theta), so it is
    not integrated: its forward difference would be e_theta up to the round-off of theta + h - theta, and the
    other n perturbations cost 1/(n + 1) less. The error norm of the step control is a root mean square over the
    stack, which the column barely moved (its components are the reference's)."""
    n = X0.shape[0]
    hs = np.empty(n)
    for i in range(n):
        v = max(min(rel_step * abs(X0[i]), max_step), min_step[i])
        hs[i] = v if v > 0.0 else max_step
    Y = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            Y[i, j] = X0[i]
    c = 1
    for j in range(n):  # column c perturbs state j, for every state but the longitude
        if j != LONGITUDE:
            Y[j, c] = X0[j] + hs[j]
            c += 1
    steps = dop853_pieces_kernel(t0, t1, Y, breakpoints, rtol, atol, tableau, env, aero, vehicle)
    for i in range(n):
        X1[i] = Y[i, 0]
    c = 1
    for j in range(n):
        if j == LONGITUDE:
            for i in range(n):
                Phi[i, j] = 1.0 if i == j else 0.0
            continue
        for i in range(n):
            Phi[i, j] = (Y[i, c] - Y[i, 0]) / hs[j]
        c += 1
    return steps


# ---------------------------------------------------------------------------------------------- entry points
@compiled.kernel
def rhs_entry_kernel(t, X, seg, h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                     alpha_t, alpha_v, sc, out):
    """:func:`rhs_kernel` with the flat arguments of :func:`_flat`."""
    env, aero, vehicle = _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                                 alpha_t, alpha_v, sc)
    rhs_kernel(t, X, seg, env, aero, vehicle, out)


@compiled.kernel
def forces_entry_kernel(t, X, seg, h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero,
                        chute, alpha_t, alpha_v, sc):
    """:func:`specific_forces_kernel` with the flat arguments of :func:`_flat`."""
    env, aero, vehicle = _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                                 alpha_t, alpha_v, sc)
    return specific_forces_kernel(t, X, seg, env, aero, vehicle)


@compiled.kernel
def propagate_entry_kernel(t0, t1, Y, breakpoints, rtol, atol, tA, tB, tC, tE3, tE5, h, lnrho, a, t_reg, h_reg, grid,
                           poly, nodes, starts, mass, area, has_aero, chute, alpha_t, alpha_v, sc):
    """:func:`dop853_pieces_kernel` with flat arguments."""
    env, aero, vehicle = _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                                 alpha_t, alpha_v, sc)
    return dop853_pieces_kernel(t0, t1, Y, breakpoints, rtol, atol, (tA, tB, tC, tE3, tE5), env, aero, vehicle)


@compiled.kernel
def transition_entry_kernel(t0, t1, X0, rel_step, max_step, min_step, breakpoints, rtol, atol, tA, tB, tC, tE3, tE5,
                            h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                            alpha_t, alpha_v, sc, X1, Phi):
    """:func:`transition_kernel` with flat arguments."""
    env, aero, vehicle = _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                                 alpha_t, alpha_v, sc)
    return transition_kernel(t0, t1, X0, rel_step, max_step, min_step, breakpoints, rtol, atol,
                             (tA, tB, tC, tE3, tE5), env, aero, vehicle, X1, Phi)


@compiled.kernel
def propagate_dense_entry_kernel(t0, t1, y, seg, rtol, atol, tA, tB, tC, tE3, tE5, xA, xC, xD, h, lnrho, a, t_reg,
                                 h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute, alpha_t, alpha_v, sc,
                                 t_out, X_out, steps_out):
    """:func:`dop853_dense_kernel` for one state ``y`` (6,) in place, with flat arguments."""
    env, aero, vehicle = _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                                 alpha_t, alpha_v, sc)
    Y = y.reshape((y.shape[0], 1))
    return dop853_dense_kernel(t0, t1, Y, seg, rtol, atol, (tA, tB, tC, tE3, tE5), (xA, xC, xD), env, aero, vehicle,
                               t_out, X_out, steps_out)


@compiled.kernel
def forces_stack_entry_kernel(t, Y, h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                              alpha_t, alpha_v, sc, out):
    """Sensed axial acceleration at every column of Y (n, k) at one time, into ``out`` (k,)."""
    env, aero, vehicle = _unflat(h, lnrho, a, t_reg, h_reg, grid, poly, nodes, starts, mass, area, has_aero, chute,
                                 alpha_t, alpha_v, sc)
    n, k = Y.shape
    terms = _time_terms(t, -1, env, vehicle)
    x = np.empty(n)
    for j in range(k):
        for i in range(n):
            x[i] = Y[i, j]
        out[j] = _forces(x, terms, env, aero, vehicle)[1]
