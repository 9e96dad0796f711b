"""Mars Pathfinder Kalman-filter measurement models (model kind ``measurement``), one per instrument.

``pathfinder_accel_axial``
    ASI/MET axial (z, symmetry-axis) accelerometer as the sensed axial deceleration A_A (Christian, Verges & Braun
    Eq. 15; :class:`edlpipe.science.measurements.AxialAcceleration`). Noise per gain (range) state of the record
    (``sigma_gain_m_s2`` between the range changes ``gain_switch_times_s``, entry clock), measured on the record
    itself by ``scripts/pathfinder_accel_noise.py`` (the white scatter of each state from second differences,
    sigma = std(a[k+1] - 2 a[k] + a[k-1]) / sqrt(6), rounded up): 1.1e-5, 1.3e-5, 1.4e-3 and 2.5e-2 m/s^2,
    about half to one count of each state's resolution (2.0e-5, 2.0e-5, 1.09e-3, 5.3e-2 m/s^2). Christian's single
    value (Table 5: 1,500 micro-g rms, 1.47e-2 m/s^2 with 1 g = 9.795 m/s^2, section V.A) is 1,500 times the
    first state's scatter and half the last's; it stays available (``sigma_gain_m_s2 = []``, ``sigma_ug``).
    After parachute deployment 0.1 g (section V.F; mortar fire 171.4 s, Table 2). Active 0-277 s (section V.F:
    accelerometer only from entry to radar ground acquisition). Reads the ``accel`` input (any accelerometer
    dataset with ``t_s``, ``a_z_m_s2`` positive for deceleration, ``flag``).
``pathfinder_radar_altimeter``
    Honeywell HG8505DA radar altimeter: height above ground and height rate (Eq. 17;
    :class:`edlpipe.science.measurements.RadarAltimeter`), ground = the landing-site sphere r = 3389.715 km
    (Withers et al. 2003 sect. 4.2). Noise (Table 5): 0.3 m, 1 m/s. Active 277-298 s (section V.F). Reads the
    ``altimeter`` input (``t_s``, ``h_agl_m``, ``hdot_m_s``, ``flag``; engineer C's reader of the same name, kind
    reader).

Interface (what the ``ekf`` stage uses; the contract of docs/CONTRACTS.md plus ``bind``)
----------------------------------------------------------------------------------------
``input`` (input slot), ``names``, ``t_start_s``, ``t_end_s``, ``times(df) -> (N,)``, ``values(df) -> (N, m)``
(rows with NaN or a skipped flag are dropped, then every ``stride``-th row kept, inside the window), and
``bind(env) -> model`` returning a copy whose ``h(t, X)``, ``H(t, X)``, ``R(t)`` work. ``env`` is the stage's
filter environment: ``specific_drag(t, X)`` (m/s^2), ``dlnrho_dh(alt_m)`` (1/m), ``r_ref_m`` (altitude origin
of the atmosphere, m). Models that need no environment return themselves.

The 1-sigma values are options so a pipeline can change them; defaults are the published ones.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from edlpipe import ModelSpec, Param, hookimpl
from edlpipe.adapters.measurements import DEFAULT_SKIP_FLAGS, ColumnMeasurement
from edlpipe.schema import Float, ListOf
from edlpipe.science.measurements import AxialAcceleration, RadarAltimeter
from edlpipe_pathfinder.constants import (MORTAR_FIRE_FROM_ENTRY_S, R_LANDING_SITE_PATHFINDER_M,
                                          SIGMA_ALTIMETER_H_M, SIGMA_ALTIMETER_HDOT_M_S)

if TYPE_CHECKING:  # imported where used, so that neither CLI start nor a cached run loads them
    import pandas as pd

__all__ = [
    "G_ASIMET_LAB_M_S2",
    "SIGMA_ACCEL_UG",
    "SIGMA_ACCEL_CHUTE_G",
    "GAIN_SWITCH_TIMES_S",
    "SIGMA_GAIN_M_S2",
    "ColumnMeasurement",
    "PathfinderAccelAxial",
    "PathfinderRadarAltimeter",
]

G_ASIMET_LAB_M_S2 = 9.795  # Christian et al. sect. V.A: "lab tests demonstrated that 1 g = 9.795 m/s^2"
SIGMA_ACCEL_UG = 1500.0  # Christian et al. Table 5: Allied Signal QA-3000, 1,500 micro-g rms
SIGMA_ACCEL_CHUTE_G = 0.1  # Christian et al. sect. V.F: 0.1 g after parachute deployment
# Range changes of the shipped ASI/MET z record on the entry clock (first fill sample of each 0.5 s fill block,
# file clock 43.93725, 65.281, 82.281 s, minus the 38.202 s entry offset; plugins/edlpipe_pathfinder/accelerometer.py)
GAIN_SWITCH_TIMES_S = (5.73525, 27.079, 44.079)
# 1-sigma white scatter per gain state, measured on the record (scripts/pathfinder_accel_noise.py, rounded up)
SIGMA_GAIN_M_S2 = (1.1e-5, 1.3e-5, 1.4e-3, 2.5e-2)
T_ALTIMETER_ON_S = 277.0  # Christian et al. sect. V.F: altimeter ground acquisition used from 277 s
T_ALTIMETER_OFF_S = 298.0  # Christian et al. sect. V.F: no altimeter data beyond 298 s

_DEFAULT_SKIP = DEFAULT_SKIP_FLAGS


class PathfinderAccelAxial(ColumnMeasurement):
    """ASI/MET axial accelerometer as A_A (see module docstring); needs ``bind(env)`` before ``h``/``H``/``R``."""

    names = ("axial_accel",)
    label = "pathfinder_accel_axial"

    def __init__(self, input="accel", column="a_z_m_s2", sign=1.0, sigma_ug=SIGMA_ACCEL_UG,
                 sigma_after_g=SIGMA_ACCEL_CHUTE_G, t_noise_switch_s=MORTAR_FIRE_FROM_ENTRY_S, g_m_s2=G_ASIMET_LAB_M_S2,
                 t_start_s=0.0, t_end_s=T_ALTIMETER_ON_S, stride=1, skip_flags=_DEFAULT_SKIP,
                 density_gradient="model", scale_height_m=None, gain_switch_times_s=GAIN_SWITCH_TIMES_S,
                 sigma_gain_m_s2=SIGMA_GAIN_M_S2, sigma_relative=0.0):
        super().__init__(input, (column,), (sign,), t_start_s, t_end_s, stride, skip_flags)
        if density_gradient == "scale_height" and scale_height_m is None:
            raise ValueError("density_gradient = 'scale_height' needs scale_height_m")
        if len(sigma_gain_m_s2) and len(sigma_gain_m_s2) != len(gain_switch_times_s) + 1:
            raise ValueError(f"sigma_gain_m_s2 needs {len(gain_switch_times_s) + 1} values (one per gain state); "
                             f"got {len(sigma_gain_m_s2)}")
        self.gain_switch_times_s = tuple(gain_switch_times_s)
        self.sigma_gain_m_s2 = tuple(sigma_gain_m_s2)
        self.sigma_relative = float(sigma_relative)
        self.sigma_m_s2 = sigma_ug * 1e-6 * g_m_s2
        self.sigma_after_m_s2 = sigma_after_g * g_m_s2
        self.t_noise_switch_s = t_noise_switch_s
        self.density_gradient = density_gradient
        self.scale_height_m = scale_height_m
        self._model: AxialAcceleration | None = None

    def bind(self, env) -> "PathfinderAccelAxial":
        """Copy of this model using the filter environment's specific drag and density gradient."""
        out = copy.copy(self)
        local = self.density_gradient == "local"
        numerical = self.density_gradient == "model"
        out._model = AxialAcceleration(
            env.specific_drag, env.r_ref_m, dlnrho_dh=env.dlnrho_dh if local else None,
            scale_height_m=self.scale_height_m if self.density_gradient == "scale_height" else None,
            numerical=numerical, sigma_m_s2=self.sigma_m_s2,
            sigma_after_m_s2=self.sigma_after_m_s2, t_switch_s=self.t_noise_switch_s,
            gain_switch_times_s=self.gain_switch_times_s, sigma_gain_m_s2=self.sigma_gain_m_s2,
            sigma_relative=self.sigma_relative)
        return out

    def _bound(self) -> AxialAcceleration:
        if self._model is None:
            raise RuntimeError("pathfinder_accel_axial: call bind(env) before h/H (it needs the flight model)")
        return self._model

    def h(self, t, X):
        return self._bound().h(t, X)

    def H(self, t, X):
        return self._bound().H(t, X)

    def R(self, t, z=None):
        return self._bound().R(t, z)

    def kernel_form(self):
        """The compiled filter loop's form (edlpipe.science.measurements.KernelForm)."""
        return self._bound().kernel_form()


class PathfinderRadarAltimeter(ColumnMeasurement):
    """Radar altimeter height above the landing-site sphere and height rate (see module docstring)."""

    label = "pathfinder_radar_altimeter"

    def __init__(self, input="altimeter", h_column="h_agl_m", rate_column="hdot_m_s",
                 sigma_h_m=SIGMA_ALTIMETER_H_M, sigma_hdot_m_s=SIGMA_ALTIMETER_HDOT_M_S,
                 r_ground_m=R_LANDING_SITE_PATHFINDER_M,
                 t_start_s=T_ALTIMETER_ON_S, t_end_s=T_ALTIMETER_OFF_S, stride=1, skip_flags=_DEFAULT_SKIP):
        cols = (h_column,) + ((rate_column,) if rate_column else ())
        super().__init__(input, cols, (1.0,) * len(cols), t_start_s, t_end_s, stride, skip_flags)
        comps = ("altitude", "altitude_rate")[: len(cols)]
        self._model = RadarAltimeter(r_ground_m, sigma_h_m, sigma_hdot_m_s, components=comps)
        self.names = self._model.names

    def bind(self, env) -> "PathfinderRadarAltimeter":
        return self

    def h(self, t, X):
        return self._model.h(t, X)

    def H(self, t, X):
        return self._model.H(t, X)

    def R(self, t):
        return self._model.R(t)

    def kernel_form(self):
        """The compiled filter loop's form (edlpipe.science.measurements.KernelForm)."""
        return self._model.kernel_form()


def _window_params(start, end):
    return (
        Param("t_start_s", "float", start, unit="s", doc="start of the active window, s after entry (inclusive)"),
        Param("t_end_s", "float", end, unit="s", doc="end of the active window, s after entry (inclusive)"),
        Param("stride", "int", 1, min=1, doc="use every stride-th valid sample"),
        Param("skip_flags", "int", _DEFAULT_SKIP, min=0,
              doc="flag bits that disqualify a sample (default GAIN_SWITCH_FILL | POST_IMPACT)"),
    )


def _make_accel(**opts) -> PathfinderAccelAxial:
    """Pathfinder ASI/MET axial accelerometer A_A (Christian Eq. 15; Table 5 noise; 0-277 s)."""
    return PathfinderAccelAxial(**opts)


def _make_altimeter(**opts) -> PathfinderRadarAltimeter:
    """Pathfinder radar altimeter height and height rate (Christian Eq. 17; Table 5 noise; 277-298 s)."""
    return PathfinderRadarAltimeter(**opts)


def _validate_window(opts) -> list[str]:
    if not opts["t_end_s"] >= opts["t_start_s"]:
        return [f"t_end_s must not be before t_start_s ({opts['t_start_s']:g} s); got {opts['t_end_s']:g}"]
    return []


def _validate_accel(opts) -> list[str]:
    problems = _validate_window(opts)
    if opts["density_gradient"] == "scale_height" and opts["scale_height_m"] is None:
        problems.append("scale_height_m required with density_gradient = 'scale_height'")
    n_states = len(opts["gain_switch_times_s"]) + 1
    if len(opts["sigma_gain_m_s2"]) not in (0, n_states):
        problems.append(f"sigma_gain_m_s2 must have {n_states} values (one per gain state between the "
                        f"{n_states - 1} gain_switch_times_s) or none; got {len(opts['sigma_gain_m_s2'])}")
    return problems


@hookimpl
def edlpipe_register_measurement_models():
    accel = ModelSpec(kind="measurement", name="pathfinder_accel_axial", factory=_make_accel,
                      validate=_validate_accel, params=(
        Param("input", "str", "accel", doc="ekf input slot holding the accelerometer dataset"),
        Param("column", "str", "a_z_m_s2", doc="axial acceleration column (m/s^2)"),
        Param("sign", "float", 1.0, unit="1", choices=(1.0, -1.0), doc="+1 if the column is positive for deceleration"),
        Param("sigma_gain_m_s2", "list[float]", list(SIGMA_GAIN_M_S2), unit="m/s^2", min=0,
              doc="1-sigma noise per gain state, measured on the record (empty: sigma_ug everywhere)"),
        Param("gain_switch_times_s", ListOf(Float(unit="s"), increasing=True), list(GAIN_SWITCH_TIMES_S), unit="s",
              doc="range changes of the record, entry clock (one fewer than sigma_gain_m_s2)"),
        Param("sigma_relative", "float", 0.0, unit="1", min=0,
              doc="noise part proportional to the measured value (sigma^2 = sigma_gain^2 + (f z)^2)"),
        Param("sigma_ug", "float", SIGMA_ACCEL_UG, unit="micro-g", min=0, min_exclusive=True,
              doc="1-sigma noise before the switch without gain states (Table 5: 1,500 micro-g)"),
        Param("sigma_after_g", "float", SIGMA_ACCEL_CHUTE_G, unit="g", min=0, min_exclusive=True,
              doc="1-sigma noise after the switch (sect. V.F: 0.1 g)"),
        Param("t_noise_switch_s", "float", MORTAR_FIRE_FROM_ENTRY_S, unit="s",
              doc="time the noise switches (parachute deployment, Table 2 mortar fire 171.4 s)"),
        Param("g_m_s2", "float", G_ASIMET_LAB_M_S2, unit="m/s^2", min=0, min_exclusive=True,
              doc="value of 1 g for the noise (sect. V.A lab value 9.795)"),
        *_window_params(0.0, T_ALTIMETER_ON_S),
        Param("density_gradient", "str", "model", choices=("local", "scale_height", "model"),
              doc="H row: local d(ln rho)/dh of the nominal atmosphere, -1/scale_height_m (Eq. 15 as printed), or "
                  "'model': central differences of the filter's own specific drag (Mach, Knudsen, registration)"),
        Param("scale_height_m", "float", None, unit="m", min=0, min_exclusive=True,
              doc="scale height for density_gradient = 'scale_height'"),
    ))
    alt = ModelSpec(kind="measurement", name="pathfinder_radar_altimeter", factory=_make_altimeter,
                    validate=_validate_window, params=(
        Param("input", "str", "altimeter", doc="ekf input slot holding the altimeter dataset"),
        Param("h_column", "str", "h_agl_m", doc="height above ground column (m)"),
        Param("rate_column", "str", "hdot_m_s", doc="height-rate column (m/s); empty string: height only"),
        Param("sigma_h_m", "float", SIGMA_ALTIMETER_H_M, unit="m", min=0, min_exclusive=True,
              doc="1-sigma height noise (Table 5: 0.3 m)"),
        Param("sigma_hdot_m_s", "float", SIGMA_ALTIMETER_HDOT_M_S, unit="m/s", min=0, min_exclusive=True,
              doc="1-sigma height-rate noise (Table 5: 1 m/s)"),
        Param("r_ground_m", "float", R_LANDING_SITE_PATHFINDER_M, unit="m", min=0, min_exclusive=True,
              doc="radius of the ground sphere (landing site, Withers et al. 2003 sect. 4.2)"),
        *_window_params(T_ALTIMETER_ON_S, T_ALTIMETER_OFF_S),
    ))
    return [accel, alt]
