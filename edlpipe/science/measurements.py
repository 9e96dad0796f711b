"""Measurement models for EDL trajectory filtering: predicted measurement h(t, X), Jacobian H(t, X), noise R(t).

All models act on the 3-DOF state of :mod:`edlpipe.science.dynamics3dof`,
``X = (r, theta, phi, V_r, gamma, psi)`` (m, rad, rad, m/s, rad, rad; gamma positive down, psi CCW from east).

Models
------
:class:`AxialAcceleration`
    Sensed axial (drag-direction) deceleration, A_A = rho(h) V_r^2 C_A S / (2 m) (the measurement whose
    sensitivity row is Christian, Verges & Braun Eq. 15, and whose inverse is their Eq. 28). The specific force
    comes from a callable (the flight model's ``D/m``, which may include a parachute), so the model is valid in
    every flight segment. H: dA/dr = A d(ln rho)/dh, dA/dV = 2 A / V (Eq. 15 evaluated with A = rho V^2 C S / 2m).
    d(ln rho)/dh is either -1/H_s for an exponential scale height H_s (Eq. 15 as printed, with "H" the scale
    height) or, the default and better, the *local* logarithmic density gradient of the nominal atmosphere,
    which equals -1/H_s only where the atmosphere is exponential. The Mach (speed) dependence of C_A and the
    time dependence of the parachute inflation (Eq. 32) are not state partials and are neglected in H, as in
    Eq. 15; the partials with respect to theta, phi and psi are zero (no winds, spherical atmosphere).
:class:`RadarAltimeter`
    Height and height rate (Christian Eq. 16-17): h = r - r_ground, h_dot = r_dot = -V_r sin(gamma) (Eq. 1).
    The height is taken above a *sphere* of radius ``r_ground_m`` (for Pathfinder the landing-site radius
    3389.715 km, Withers et al. 2003 sect. 4.2), i.e. the terrain under the last ~20 s of a near-vertical parachute
    descent is treated as level at the landing-site elevation; terrain relief and the slant of the radar beam are
    neglected. Eq. 17 as printed has five columns in its first row and its second row shifted by one; the correct
    rows are [1, 0, 0, 0, 0, 0] and [0, 0, 0, -sin(gamma), -V_r cos(gamma), 0].
:class:`LandingSiteFix`
    A landed-position fix (latitude, longitude, radius) with 1-sigma uncertainties, for the end of a trajectory
    (Karlgaard & Tynis 2019 used the Phoenix landing-site coordinates as a measurement). H rows are unit rows.

References
----------
Christian, J. A., Verges, A. M., Braun, R. D., AIAA 2007-6192, section III.C (Eq. 13-17), section V.F (Table 5).
Withers, P. et al. (2003), Planet. Space Sci. 51, 541-561, section 4.2 (landing-site radius).
Karlgaard, C. D., Tynis, J. A. (2019), NASA/CR, section 4 (landing-site coordinates as a measurement).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["AxialAcceleration", "RadarAltimeter", "LandingSiteFix", "piecewise_sigma", "gain_state_sigma",
           "KernelForm", "KIND_AXIAL", "KIND_ALTIMETER"]

_R, _THETA, _PHI, _V, _GAMMA, _PSI, _BIAS = range(7)

KIND_AXIAL = 0
""":class:`KernelForm` kind of :class:`AxialAcceleration` (params: H mode 0 numerical / 1 local gradient / 2 scale
height, r_ref_m, scale_height_m)."""
KIND_ALTIMETER = 1
""":class:`KernelForm` kind of :class:`RadarAltimeter` (params: r_ground_m, then one code per component:
0 altitude, 1 altitude rate)."""


@dataclass(frozen=True)
class KernelForm:
    """A measurement model as the compiled 3-DOF filter loop evaluates it (:mod:`edlpipe.science.flight_filter`).

    A model offers it through ``kernel_form()`` (None: the model has no compiled form, and the ``ekf`` stage runs
    the Python driver with the model's own h, H and R). The loop knows the models of this module by ``kind`` and
    evaluates the same formulas as their ``h`` and ``H``; the noise is evaluated before the loop by ``noise``.

    Attributes
    ----------
    kind : int
        :data:`KIND_AXIAL` or :data:`KIND_ALTIMETER`.
    params : tuple of float
        The model's constants for the kernel (see the kind).
    m : int
        Number of components.
    noise : callable
        ``noise(t (N,), z (N, m) or None) -> R (N, m, m)``: the model's ``R(t, z)`` (or ``R(t)``) at many times.
    specific_drag, dlnrho_dh : callable or None
        What an axial-acceleration model was bound to: the compiled loop evaluates the filter's own flight model,
        so the stage uses this form only when they are the filter's.
    """

    kind: int
    params: tuple
    m: int
    noise: Callable
    specific_drag: Callable | None = None
    dlnrho_dh: Callable | None = None


def gain_state_sigma(t_s: float, switch_times_s, sigmas) -> float:
    """1-sigma of the gain (range) state containing ``t_s``: ``sigmas[k]`` for ``switch_times_s[k-1] <= t_s <
    switch_times_s[k]`` (``len(sigmas) == len(switch_times_s) + 1``).

    An accelerometer that switches range as the signal grows resolves each range to a different count: the
    Pathfinder ASI/MET z axis resolves 2.0e-5, 2.0e-5, 1.09e-3 and 5.3e-2 m/s^2 in its four states on the EDL record.
    """
    k = int(np.searchsorted(np.asarray(switch_times_s, float), t_s, side="right"))
    return float(sigmas[k])


def piecewise_sigma(t_s: float, sigma_before: float, sigma_after: float | None, t_switch_s: float | None) -> float:
    """1-sigma noise that switches from ``sigma_before`` to ``sigma_after`` at ``t_switch_s`` (inclusive).

    Christian et al. section V.F: accelerometer noise 1,500 micro-g rms before parachute deployment, 0.1 g after.
    """
    if sigma_after is None or t_switch_s is None or t_s < t_switch_s:
        return float(sigma_before)
    return float(sigma_after)


class AxialAcceleration:
    """Axial deceleration measurement A_A (m/s^2), Christian Eq. 15 (see the module docstring).

    Parameters
    ----------
    specific_drag : callable
        ``specific_drag(t_s, X) -> A_A`` (m/s^2): the model's aerodynamic specific force along the axis,
        rho V_r^2 C_A S / (2 m) (capsule plus parachute after deployment).
    r_ref_m : float
        Radius of the atmosphere's altitude origin (m): altitude = r - r_ref_m.
    dlnrho_dh : callable, optional
        ``dlnrho_dh(alt_m) -> d(ln rho)/dh`` (1/m), the local logarithmic gradient of the (nominal) atmosphere.
    scale_height_m : float, optional
        Use d(ln rho)/dh = -1/scale_height_m instead (Eq. 15 as printed). Exactly one of ``dlnrho_dh``,
        ``scale_height_m`` and ``numerical`` must be given.
    numerical : bool
        dA/dr and dA/dV by central differences of ``specific_drag`` itself (10 m, 1 mm/s): the exact partials of
        the model the filter propagates, with the Mach and Knudsen dependence of the coefficients and a
        time-registered density (:class:`edlpipe.science.flight_model.FlightModel`), where dA/dr = 0.
        The four perturbed states go to ``specific_drag`` in one call as a stack (n, 4) at one time, which it must
        accept (returning (4,)), as :meth:`FlightModel.axial_acceleration` does.
    sigma_m_s2 : float
        1-sigma noise (m/s^2) before ``t_switch_s``, when no gain states are given.
    sigma_after_m_s2 : float, optional
        1-sigma noise from ``t_switch_s`` on.
    t_switch_s : float, optional
        Time of the noise switch (s), e.g. parachute deployment.
    gain_switch_times_s, sigma_gain_m_s2 : sequence of float, optional
        Noise per gain (range) state instead of ``sigma_m_s2``: ``sigma_gain_m_s2[k]`` between switch k-1 and k
        (:func:`gain_state_sigma`; one more sigma than switch times).
    sigma_relative : float
        Part of the noise proportional to the measured value (unmodelled fast dynamics, scale factor):
        sigma^2 = sigma_state^2 + (sigma_relative z)^2, with z the measurement (``R(t, z)``).

    Notes
    -----
    ``R(t, z)`` depends on the measured value only through the relative term, which keeps the innovation
    statistics consistent where the signal carries sub-second structure the smooth model cannot follow.
    """

    names = ("axial_accel",)

    def __init__(self, specific_drag: Callable[[float, np.ndarray], float], r_ref_m: float, *,
                 dlnrho_dh: Callable[[float], float] | None = None, scale_height_m: float | None = None,
                 numerical: bool = False,
                 sigma_m_s2: float = 1500e-6 * 9.795, sigma_after_m_s2: float | None = None,
                 t_switch_s: float | None = None, gain_switch_times_s=(), sigma_gain_m_s2=(),
                 sigma_relative: float = 0.0):
        if (dlnrho_dh is not None) + (scale_height_m is not None) + bool(numerical) != 1:
            raise ValueError("give exactly one of dlnrho_dh (local gradient), scale_height_m and numerical")
        self.numerical = bool(numerical)
        if len(sigma_gain_m_s2) and len(sigma_gain_m_s2) != len(gain_switch_times_s) + 1:
            raise ValueError(f"sigma_gain_m_s2 needs one value per gain state ({len(gain_switch_times_s) + 1} for "
                             f"{len(gain_switch_times_s)} switch times); got {len(sigma_gain_m_s2)}")
        self.gain_switch_times_s = tuple(float(x) for x in gain_switch_times_s)
        self.sigma_gain_m_s2 = tuple(float(x) for x in sigma_gain_m_s2)
        self.sigma_relative = float(sigma_relative)
        self._drag = specific_drag
        self.r_ref_m = float(r_ref_m)
        self._dlnrho = dlnrho_dh
        self.scale_height_m = scale_height_m
        self.sigma_m_s2 = float(sigma_m_s2)
        self.sigma_after_m_s2 = sigma_after_m_s2
        self.t_switch_s = t_switch_s

    def h(self, t_s: float, X: np.ndarray) -> np.ndarray:
        """Predicted axial deceleration, shape (1,), m/s^2."""
        return np.array([float(self._drag(t_s, X))])

    def H(self, t_s: float, X: np.ndarray) -> np.ndarray:
        """Sensitivity row (1, n): [A dlnrho/dh, 0, 0, 2 A / V_r, 0, 0] (Christian Eq. 15), and dA/db = A for a
        7th state b = ln(rho / rho_nom) (the density bias of :mod:`edlpipe.science.flight_model`; A is
        proportional to exp(b))."""
        A = float(self._drag(t_s, X))
        row = np.zeros((1, max(np.size(X), 6)))
        if self.numerical:
            X = np.asarray(X, float)
            stack = np.repeat(X[:, None], 4, axis=1)  # X +- 10 m in r, X +- 1 mm/s in V_r: one call of the model
            stack[_R, 0] += 10.0
            stack[_R, 1] -= 10.0
            stack[_V, 2] += 1e-3
            stack[_V, 3] -= 1e-3
            A4 = np.asarray(self._drag(t_s, stack), float)
            row[0, _R] = (A4[0] - A4[1]) / (2.0 * 10.0)
            row[0, _V] = (A4[2] - A4[3]) / (2.0 * 1e-3)
        else:
            alt = X[_R] - self.r_ref_m
            g = -1.0 / self.scale_height_m if self._dlnrho is None else float(self._dlnrho(alt))
            row[0, _R] = A * g
            row[0, _V] = 2.0 * A / X[_V]
        if np.size(X) > _BIAS:
            row[0, _BIAS] = A
        return row

    def sigma(self, t_s: float, z: float | None = None) -> float:
        """1-sigma noise at ``t_s`` (m/s^2) for a measured value ``z`` (the relative term needs it)."""
        base = (gain_state_sigma(t_s, self.gain_switch_times_s, self.sigma_gain_m_s2) if self.sigma_gain_m_s2
                else self.sigma_m_s2)
        if self.t_switch_s is not None and self.sigma_after_m_s2 is not None and t_s >= self.t_switch_s:
            base = self.sigma_after_m_s2
        rel = self.sigma_relative * abs(float(np.ravel(z)[0])) if z is not None else 0.0
        return float(np.hypot(base, rel))

    def R(self, t_s: float, z=None) -> np.ndarray:
        """Noise covariance (1, 1), (m/s^2)^2, at ``t_s`` for the measured value ``z``."""
        return np.array([[self.sigma(t_s, z) ** 2]])

    def noise(self, t_s, z=None) -> np.ndarray:
        """:meth:`R` at many times: ``t_s`` (N,), ``z`` (N, 1) or None -> (N, 1, 1) (the same formula)."""
        t = np.asarray(t_s, float)
        if self.sigma_gain_m_s2:
            k = np.searchsorted(np.asarray(self.gain_switch_times_s, float), t, side="right")
            base = np.asarray(self.sigma_gain_m_s2, float)[k]
        else:
            base = np.full(t.shape, self.sigma_m_s2)
        if self.t_switch_s is not None and self.sigma_after_m_s2 is not None:
            base = np.where(t >= self.t_switch_s, float(self.sigma_after_m_s2), base)
        rel = (self.sigma_relative * np.abs(np.asarray(z, float).reshape(t.size, -1)[:, 0]) if z is not None
               else np.zeros(t.shape))
        return (np.hypot(base, rel) ** 2).reshape(t.size, 1, 1)

    def kernel_form(self) -> KernelForm:
        """The compiled filter loop's form of this model (:class:`KernelForm`, kind :data:`KIND_AXIAL`): h is the
        specific force of the flight model it was bound to, H as :meth:`H` computes it."""
        mode = 0.0 if self.numerical else (1.0 if self._dlnrho is not None else 2.0)
        return KernelForm(KIND_AXIAL, (mode, self.r_ref_m, float(self.scale_height_m or 0.0)), 1, self.noise,
                          specific_drag=self._drag, dlnrho_dh=self._dlnrho)


class RadarAltimeter:
    """Radar-altimeter height and height rate above a spherical ground, Christian Eq. 17 (corrected).

    Parameters
    ----------
    r_ground_m : float
        Radius of the ground (m); for Pathfinder the landing-site radius 3389.715 km.
    sigma_h_m, sigma_hdot_m_s : float
        1-sigma noise (Table 5: 0.3 m and 1 m/s).
    components : tuple of str
        Subset and order of ``("altitude", "altitude_rate")``.
    """

    _ALL = ("altitude", "altitude_rate")

    def __init__(self, r_ground_m: float, sigma_h_m: float = 0.3, sigma_hdot_m_s: float = 1.0,
                 components: tuple = ("altitude", "altitude_rate")):
        bad = [c for c in components if c not in self._ALL]
        if bad or not components:
            raise ValueError(f"altimeter components must be a non-empty subset of {self._ALL}; got {components}")
        self.r_ground_m = float(r_ground_m)
        self.names = tuple(components)
        self._sig = {"altitude": float(sigma_h_m), "altitude_rate": float(sigma_hdot_m_s)}

    def h(self, t_s: float, X: np.ndarray) -> np.ndarray:
        """Predicted (height above ground m, height rate m/s) for the selected components."""
        vals = {"altitude": X[_R] - self.r_ground_m, "altitude_rate": -X[_V] * np.sin(X[_GAMMA])}
        return np.array([vals[c] for c in self.names], dtype=float)

    def H(self, t_s: float, X: np.ndarray) -> np.ndarray:
        """Rows of Eq. 17: d(h)/dX = [1,0,0,0,0,0]; d(h_dot)/dX = [0,0,0,-sin(gamma),-V_r cos(gamma),0]."""
        rows = {"altitude": np.eye(6)[_R],
                "altitude_rate": np.array([0.0, 0.0, 0.0, -np.sin(X[_GAMMA]), -X[_V] * np.cos(X[_GAMMA]), 0.0])}
        return np.array([rows[c] for c in self.names])

    def R(self, t_s: float) -> np.ndarray:
        """Diagonal noise covariance (m^2, (m/s)^2)."""
        return np.diag([self._sig[c] ** 2 for c in self.names])

    def noise(self, t_s, z=None) -> np.ndarray:
        """:meth:`R` at many times, (N, m, m)."""
        return np.repeat(self.R(0.0)[None], np.size(t_s), axis=0)

    def kernel_form(self) -> KernelForm:
        """The compiled filter loop's form of this model (:class:`KernelForm`, kind :data:`KIND_ALTIMETER`)."""
        codes = tuple(float(self._ALL.index(c)) for c in self.names)
        return KernelForm(KIND_ALTIMETER, (self.r_ground_m,) + codes, len(self.names), self.noise)


class LandingSiteFix:
    """A fix of the landed position: latitude, longitude (planetocentric, east) and radius.

    Parameters
    ----------
    lat_rad, lon_rad, r_m : float
        The fix (rad, rad, m).
    sigma_lat_rad, sigma_lon_rad, sigma_r_m : float
        1-sigma uncertainties.

    Notes
    -----
    The predicted longitude is returned on the branch within pi of the fix, so the innovation z - h never wraps
    through 2 pi.
    """

    names = ("lat", "lon", "radius")

    def __init__(self, lat_rad: float, lon_rad: float, r_m: float, sigma_lat_rad: float, sigma_lon_rad: float,
                 sigma_r_m: float):
        self.z = np.array([lat_rad, lon_rad, r_m], dtype=float)
        self._var = np.array([sigma_lat_rad, sigma_lon_rad, sigma_r_m], dtype=float) ** 2

    def h(self, t_s: float, X: np.ndarray) -> np.ndarray:
        lon = self.z[1] + np.angle(np.exp(1j * (X[_THETA] - self.z[1])))
        return np.array([X[_PHI], lon, X[_R]], dtype=float)

    def H(self, t_s: float, X: np.ndarray) -> np.ndarray:
        return np.eye(6)[[_PHI, _THETA, _R]]

    def R(self, t_s: float) -> np.ndarray:
        return np.diag(self._var)
