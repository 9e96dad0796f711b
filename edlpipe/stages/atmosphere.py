"""The ``reconstruct_atmosphere`` stage (Christian et al. sections IV.F, V.G; Withers et al. sections 5.2-5.3, 6).

Density from the filtered axial deceleration along the best-estimate trajectory (Eq. 28 / Withers Eq. 22), with
the axial-force coefficient from the aero model iterated with Mach number and temperature to consistency, or
Withers' constant C = 2 (section 6.3); pressure from the hydrostatic equation integrated top-down from Withers'
boundary condition (Eq. 29-30, scale height fitted over the top ``top_span_m``) or bottom-up from a surface
pressure; temperature from the ideal gas law with a variable or constant mean molecular mass; Mach number and
dynamic pressure. Below the end of the usable deceleration profile (``t_cut_s``, parachute events) the density
comes from the optional ``atmosphere_nominal`` input (its exponential segment) at the trajectory's altitude.

Uncertainty: analytic first-order linearisation (:func:`edlpipe.science.atmosphere.propagate_uncertainty`) of the
accelerometer noise (independent samples: ``accel_sigma_gain_m_s2`` per gain state between the accelerometer
dataset's ``gain_switch_times_s``, else ``accel_sigma_m_s2``), the residual accelerometer bias
(``accel_bias_sigma_m_s2``, default the ``bias_sigma_m_s2`` the ingest recorded; correlated, so it grows as the
signal shrinks toward the top), the filter's speed 1-sigma (``v_rel_sigma_m_s``, correlated), its altitude 1-sigma
(``alt_sigma_m``), an aerodynamic bias (``aero_sigma_fraction``, default the aero model's ``coefficient_sigma`` by
flow regime: one database bias, fully correlated), and the model errors of the top boundary
condition (``p_top_sigma_fraction``) and of the molecular mass (``molecular_mass_sigma_fraction`` above
``molecular_mass_sigma_above_m``). Below the cut only the altitude term applies (the nominal's own uncertainty is
not known).

Output ``atmosphere``: ``t_s``, ``alt_m``, ``rho_kg_m3``, ``p_pa``, ``T_k``, ``rho_sigma_kg_m3``, ``p_sigma_pa``,
``T_sigma_k``, ``mach``, ``q_pa`` and ``v_rel_m_s``, ``source`` (0 = deceleration, 1 = nominal below the cut).
Output ``relative``: the atmosphere-relative trajectory at the same epochs (``t_s``, ``alt_m``, ``mach``, ``q_pa``,
``v_rel_m_s``, ``alpha_total_deg``).

``method = "atmosphere_relative"`` (Karlgaard & Tynis sections 4 and 5.2-5.3; an IMU-navigated entry such as
Phoenix): on the trajectory's epochs from entry to landing, flow angles from the inertial trajectory, attitude and
the pre-flight model's nominal winds and from the acceleration ratios (the aero database's C_N / C_A inverted),
dynamic pressure from the axial acceleration, density with the nominal winds inside ``band_bottom_m`` ..
``band_top_m``, the best-fitting dispersed profile of the ``preflight`` model (anchored) outside it, pressure
top-down from p = 0 at ``top_alt_m``, temperature from the ideal gas law, Mach from the temperature, 1-sigma by a
seeded Monte Carlo of the error sources; the aero lookups use the Mach and Knudsen numbers of the pre-flight
nominal, or of ``atmosphere_prior`` (a first pass's output: the same stage used again is the second pass).
With ``lower_constraint = "parachute"`` the profile below the band is the dispersed profile that also (or only:
``parachute_band_weight``) fits the shape of ln density under the parachute, the parachute's C_D factor profiled out
(:mod:`edlpipe.science.parachute_density`), blended by its density or its temperature (``parachute_blend``).
Outputs: ``atmosphere`` (``t_s``, ``alt_m``, ``rho_kg_m3``, ``p_pa``, ``T_k``, their ``*_sigma_*``, ``mach``,
``q_pa``, ``alpha_total_deg``, ``source`` = ``reconstructed`` / ``preflight_best_fit``) and ``relative`` (every
angle both ways, Mach and q with 1-sigma, winds: :mod:`edlpipe.adapters.atmosphere_relative`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from edlpipe import Input, Param, Stage, hookimpl
from edlpipe.errors import DataError
from edlpipe.schema import Float, ListOf, Tuple
from edlpipe.science import atmosphere as atm
from edlpipe.science.flight_model import TabulatedAtmosphere
from edlpipe.adapters.profiles import aero_coefficient, molecular_mass_knots, profile_inputs

if TYPE_CHECKING:  # imported where used, so that neither CLI start nor a cached run loads them
    import pandas as pd

__all__ = ["RECONSTRUCT_ATMOSPHERE"]


def _run(inputs, params, ctx):
    """Atmosphere (density, pressure, temperature, Mach, dynamic pressure, 1-sigma) along the trajectory."""
    import pandas as pd
    if params.method == "atmosphere_relative":
        from edlpipe.adapters.atmosphere_relative import run_atmosphere_relative
        return run_atmosphere_relative(inputs, params, ctx)
    traj = inputs["trajectory"]
    s = profile_inputs(inputs["accel"], traj, params.accel_column, inputs.get("attitude"), params.alpha_deg)
    for col in ("alt_sigma_m", "v_rel_sigma_m_s"):
        if col not in s:
            ctx.warn(f"reconstruct_atmosphere: trajectory has no {col}; its uncertainty is taken as 0")
            s[col] = np.zeros_like(s["t_s"])
    dec = (s["t_s"] >= 0.0) & (s["t_s"] <= params.t_cut_s) & (s["a_m_s2"] >= params.min_accel_m_s2)
    if dec.sum() < 10:
        raise DataError(f"input accel: fewer than 10 usable deceleration samples (>= min_accel_m_s2 = "
                        f"{params.min_accel_m_s2:g}, t <= t_cut_s = {params.t_cut_s:g}) inside the trajectory")
    first = int(np.flatnonzero(dec)[0])  # top of the profile: from the first usable sample on
    dec[:first] = False
    sel = {k: v[dec] for k, v in s.items()}
    rho_fixed = np.full(sel["t_s"].shape, np.nan)
    nominal = inputs.get("atmosphere_nominal")
    if nominal is not None:
        # below the cut: the trajectory's own epochs, density from the nominal atmosphere at their altitude
        low = traj[traj["t_s"] > max(params.t_cut_s, float(sel["t_s"][-1]))]
        table = TabulatedAtmosphere(nominal["alt_m"].to_numpy(float), nominal["rho_kg_m3"].to_numpy(float))
        extra = {"t_s": low["t_s"].to_numpy(float), "a_m_s2": np.full(len(low), np.nan),
                 "alt_m": low["alt_m"].to_numpy(float), "r_m": low["r_m"].to_numpy(float),
                 "v_rel_m_s": low["v_rel_m_s"].to_numpy(float), "lat_rad": np.radians(low["lat_deg"].to_numpy(float)),
                 "alt_sigma_m": low["alt_sigma_m"].to_numpy(float) if "alt_sigma_m" in low else np.zeros(len(low)),
                 "v_rel_sigma_m_s": np.zeros(len(low)),
                 "alpha_rad": np.full(len(low), np.radians(params.alpha_deg))}
        n_dec = sel["t_s"].size
        sel = {k: np.concatenate([v, extra[k]]) for k, v in sel.items()}
        rho_fixed = np.concatenate([rho_fixed, table.density(extra["alt_m"])])
    fixed = np.isfinite(rho_fixed)
    h, v = sel["alt_m"], sel["v_rel_m_s"]
    g = np.asarray(params.gravity.radial(sel["r_m"], sel["lat_rad"]), float)
    M = atm.molecular_mass(h, params.molecular_mass, *molecular_mass_knots(params))
    a = np.where(fixed, np.nan, sel["a_m_s2"])
    constant = 2.0 if params.drag_coefficient == "constant_2" else None
    coefficient = None
    if constant is None:  # params.aero is set: _validate
        coefficient = aero_coefficient(params.aero, sel["alpha_rad"], params.rarefied)

    def profile(rho_fixed):
        return atm.reconstruct_profile(
            a, v, h, g, params.mass_kg, params.ref_area_m2, coefficient=coefficient, C_constant=constant,
            M_kg_kmol=M, gamma=params.gamma, boundary=params.boundary, top_span_m=params.top_span_m,
            p_surface_pa=params.surface_pressure_pa, h_surface_m=params.surface_alt_m, rho_fixed_kg_m3=rho_fixed)

    prof = profile(rho_fixed)
    exp_sigma = np.zeros(h.shape)
    seg_meta = {}
    if fixed.any() and params.exponential_segment == "surface_anchor":
        # Christian V.D: "the best estimated atmosphere will have a different scale height" -- the segment is
        # refitted through the surface density and this profile's bottom at the BEST-ESTIMATE altitude of the cut
        rho_fixed, exp_sigma, seg_meta = _refit_exponential(params, h, prof, fixed, n_dec, sel, coefficient)
        prof = profile(rho_fixed)
    bad = ~(prof.p_pa > 0)
    if bad.any():
        ctx.warn(f"reconstruct_atmosphere: pressure <= 0 above {np.min(h[bad]) / 1e3:.1f} km (surface pressure "
                 "too low for this density profile; bottom-up integration is sensitive, Christian V.G)")
    if not prof.converged:
        ctx.warn(f"reconstruct_atmosphere: C/Mach iteration did not converge in {prof.n_iter} iterations")
    meta_in = inputs["accel"].attrs.get("meta", {})
    sig_a = _accel_sigma(sel["t_s"], params, meta_in)
    bias_sigma = params.accel_bias_sigma_m_s2
    if bias_sigma is None:
        bias_sigma = float((meta_in.get("bias_sigma_m_s2") or {}).get(params.accel_column, 0.0))
    M_sigma = (params.molecular_mass_sigma_fraction
               + params.molecular_mass_sigma_per_m * np.clip(h - params.molecular_mass_sigma_above_m, 0.0, None) / M)
    M_sigma = np.where(h > params.molecular_mass_sigma_above_m, M_sigma, 0.0)
    # an isothermal segment's temperature is off by the real lapse rate over it: a direct ln T term below the cut
    M_sigma = np.hypot(M_sigma, np.where(fixed, params.exponential_temperature_sigma_fraction, 0.0))
    aero_bias, aero_local = _aero_sigma(params, sel["alpha_rad"], prof)
    unc = atm.propagate_uncertainty(
        h, prof.rho_kg_m3, prof.p_pa, prof.T_k, g, np.where(fixed, 1.0, sel["a_m_s2"]), v,
        accel_sigma_m_s2=np.where(fixed, 0.0, sig_a), accel_bias_sigma_m_s2=np.where(fixed, 0.0, bias_sigma),
        v_sigma_m_s=np.where(fixed, 0.0, sel["v_rel_sigma_m_s"]), alt_sigma_m=sel["alt_sigma_m"],
        # one correlated relative-density term: the aero database bias above the cut, the exponential segment's
        # own uncertainty below (both common-sign along the profile); the database's shape error above the cut
        C_sigma_fraction=np.where(fixed, exp_sigma, aero_bias), C_local_sigma_fraction=np.where(fixed, 0.0, aero_local),
        p_top_sigma_fraction=params.p_top_sigma_fraction if params.boundary == "top" else 0.0,
        M_sigma_fraction=M_sigma, boundary=params.boundary, top_span_m=params.top_span_m)
    df = pd.DataFrame({
        "t_s": sel["t_s"], "alt_m": h, "rho_kg_m3": prof.rho_kg_m3, "p_pa": prof.p_pa, "T_k": prof.T_k,
        "rho_sigma_kg_m3": unc.rho_sigma_kg_m3, "p_sigma_pa": unc.p_sigma_pa, "T_sigma_k": unc.T_sigma_k,
        "mach": prof.mach, "q_pa": 0.5 * prof.rho_kg_m3 * v ** 2, "v_rel_m_s": v,
        "source": fixed.astype(np.int64),
    })
    df.attrs["meta"] = {"boundary": params.boundary, "h_ref_m": prof.h_ref_m, "p_ref_pa": prof.p_ref_pa,
                        "n_iter": prof.n_iter, "converged": bool(prof.converged),
                        "drag_coefficient": params.drag_coefficient, "molecular_mass": params.molecular_mass,
                        "gamma": params.gamma, "uncertainty": "analytic linearisation",
                        "t_cut_s": params.t_cut_s, "exponential_segment": params.exponential_segment, **seg_meta}
    df.attrs["units"] = {"source": "1", "mach": "1"}
    rel = pd.DataFrame({"t_s": df["t_s"], "alt_m": df["alt_m"], "mach": df["mach"], "q_pa": df["q_pa"],
                        "v_rel_m_s": df["v_rel_m_s"], "alpha_total_deg": np.degrees(sel["alpha_rad"])})
    rel.attrs["units"] = {"mach": "1"}
    return {"atmosphere": df, "relative": rel}


def _refit_exponential(params, h, prof, fixed, n_dec, sel, coefficient):
    """Exponential segment (Christian Eq. 29) through the surface density and the profile's bottom at the
    best-estimate altitude; returns the densities of the samples below the cut, their fractional 1-sigma and meta.

    1-sigma (fractional, fully correlated along the segment): at the join the profile's own density uncertainty
    (the aero database bias there) and the altitude registration sigma_h / H of the join (the best estimate's
    altitude 1-sigma at the cut over the fitted scale height), at the surface ``surface_density_sigma_fraction``,
    linear in altitude between them (the exponent is linear in h), plus ``exponential_model_sigma_fraction`` for an
    isothermal segment through a non-isothermal atmosphere."""
    dec = np.arange(h.size) < n_dec
    try:
        seg = atm.exponential_surface_anchor(h[dec], prof.rho_kg_m3[dec], float(h[n_dec - 1]),
                                             params.surface_density_kg_m3, params.surface_alt_m, params.join_window_m)
    except ValueError as exc:  # the profile's bottom denser than the surface: a data problem
        raise DataError(f"reconstruct_atmosphere: exponential_segment = 'surface_anchor': {exc}") from exc
    rho_fixed = np.where(fixed, seg.density(h), np.nan)
    sigma_hj = float(sel["alt_sigma_m"][n_dec - 1])
    kn = None
    aero = params.aero
    if coefficient is not None and params.rarefied and hasattr(aero, "knudsen"):
        kn = aero.knudsen(np.clip(prof.rho_kg_m3[n_dec - 1:n_dec], 1e-20, None))
    c_join = (float(np.ravel(aero.coefficient_sigma(sel["alpha_rad"][n_dec - 1:n_dec], prof.mach[n_dec - 1:n_dec],
                                                    kn))[0])
              if coefficient is not None and hasattr(aero, "coefficient_sigma") else CONSTANT_2_SIGMA_FRACTION)
    join = np.hypot(sigma_hj / seg.scale_height_m, c_join)
    w = np.clip((h - params.surface_alt_m) / (seg.h_join_m - params.surface_alt_m), 0.0, 1.0)
    sig = np.hypot(w * join + (1.0 - w) * params.surface_density_sigma_fraction, params.exponential_model_sigma_fraction)
    meta = {"refit_scale_height_m": seg.scale_height_m, "refit_h_join_m": seg.h_join_m,
            "refit_rho0_kg_m3": seg.rho0_kg_m3, "refit_join_sigma_fraction": float(join)}
    return rho_fixed, np.where(fixed, sig, 0.0), meta


CONSTANT_2_SIGMA_FRACTION = 0.20
"""1-sigma of Withers' C = 2 as a force coefficient: continuum C_A of a 70 deg cone is 1.3-1.7 (Table 4), 15-35 %
below 2 (Withers 6.3: C_D changes "by tens of percent" during entry)."""
LOCAL_FRACTION_DEFAULT = 1.0 / 3.0
"""Share of a coefficient 1-sigma that varies along the flight when the model does not say (as the shipped
databases: edlpipe_pathfinder.aero)."""


def _aero_sigma(params, alpha_rad, prof) -> tuple[np.ndarray, np.ndarray]:
    """``(bias, local)`` fractional 1-sigma of the force coefficient at the samples: the aero model's own
    ``coefficient_sigma_parts`` at the reconstructed Mach and Knudsen numbers; ``aero_sigma_fraction`` (a bias)
    when set; Withers' C = 2 (:data:`CONSTANT_2_SIGMA_FRACTION`, split by :data:`LOCAL_FRACTION_DEFAULT`); zeros
    for a model without an uncertainty. ``aero_local_sigma_fraction``, when set, replaces the local part."""
    shape = np.shape(prof.mach)
    local_given = params.aero_local_sigma_fraction
    if params.aero_sigma_fraction is not None:
        return (np.full(shape, float(params.aero_sigma_fraction)),
                np.full(shape, float(local_given or 0.0)))
    if params.drag_coefficient == "constant_2":  # Withers 6.3: the real C_D differs from 2 by tens of percent
        f = LOCAL_FRACTION_DEFAULT
        return (np.full(shape, np.sqrt(1.0 - f * f) * CONSTANT_2_SIGMA_FRACTION),
                np.full(shape, f * CONSTANT_2_SIGMA_FRACTION if local_given is None else float(local_given)))
    aero = params.aero
    if aero is None or not hasattr(aero, "coefficient_sigma_parts"):
        return np.zeros(shape), np.zeros(shape)
    kn = None
    if params.rarefied and hasattr(aero, "knudsen"):
        kn = aero.knudsen(np.clip(np.nan_to_num(prof.rho_kg_m3, nan=1e-20), 1e-20, None))
    bias, local = aero.coefficient_sigma_parts(alpha_rad, np.nan_to_num(prof.mach, nan=1.0), kn)
    if local_given is not None:
        local = np.full(shape, float(local_given))
    return np.nan_to_num(np.asarray(bias, float)), np.nan_to_num(np.asarray(local, float))


def _accel_sigma(t_s, params, meta) -> np.ndarray:
    """Per-sample accelerometer 1-sigma: per gain state between the dataset's switch times, else constant."""
    per_gain = list(params.accel_sigma_gain_m_s2 or [])
    if not per_gain:
        return np.full(np.shape(t_s), float(params.accel_sigma_m_s2))
    switches = np.asarray(meta.get("gain_switch_times_s", []), float)
    if len(per_gain) != switches.size + 1:
        raise DataError(f"reconstruct_atmosphere: accel_sigma_gain_m_s2 has {len(per_gain)} values; the accelerometer "
                        f"dataset has {switches.size} gain switches (meta gain_switch_times_s), so "
                        f"{switches.size + 1} are expected")
    return np.asarray(per_gain, float)[np.searchsorted(switches, np.asarray(t_s, float), side="right")]


def _validate_parachute(params) -> list[str]:
    """The parameters of lower_constraint = 'parachute'."""
    problems = []
    if params.best_fit != "rms":
        problems.append(f"best_fit expected 'rms' with lower_constraint = 'parachute'; got '{params.best_fit}'")
    w = list(params.parachute_window_t_s or [])
    if len(w) != 2 or not w[0] < w[1]:
        problems.append(f"parachute_window_t_s expected [start, end] with start < end (s); got {w}")
    if params.parachute_area_m2 is None:
        problems.append("parachute_area_m2 required with lower_constraint = 'parachute'")
    nm, nc = len(params.parachute_cd_mach or []), len(params.parachute_cd or [])
    if nm < 2 or nm != nc:
        problems.append(f"parachute_cd expected one value per parachute_cd_mach knot (at least 2); got {nc} values "
                        f"for {nm} knots")
    elif list(params.parachute_cd_mach) != sorted(params.parachute_cd_mach):
        problems.append(f"parachute_cd_mach expected increasing; got {list(params.parachute_cd_mach)}")
    mt, mk = list(params.parachute_mass_t_s or []), list(params.parachute_mass_kg or [])
    if len(mt) != len(mk) or mt != sorted(mt) or any(m <= 0 for m in mk):
        problems.append(f"parachute_mass_kg expected one positive mass per parachute_mass_t_s time (increasing); "
                        f"got {len(mk)} masses for {len(mt)} times")
    return problems


def _validate(params, ctx) -> list[str]:
    problems = []
    if params.method == "atmosphere_relative":
        if params.aero is None:
            problems.append("aero required with method = 'atmosphere_relative'")
        if params.preflight is None:
            problems.append("preflight (a dispersed pre-flight atmosphere model, e.g. phoenix_preflight) required "
                            "with method = 'atmosphere_relative'")
        if params.band_bottom_m >= params.band_top_m:
            problems.append(f"band_bottom_m expected below band_top_m = {params.band_top_m:g}; got "
                            f"{params.band_bottom_m:g}")
        if params.top_alt_m <= params.band_top_m:
            problems.append(f"top_alt_m expected above band_top_m = {params.band_top_m:g}; got {params.top_alt_m:g}")
        if len(params.aero_sigma_mach or []) != len(params.aero_sigma_fractions or []):
            problems.append(f"aero_sigma_fractions expected one value per aero_sigma_mach knot "
                            f"({len(params.aero_sigma_mach or [])}); got {len(params.aero_sigma_fractions or [])}")
        if params.lower_constraint == "parachute":
            problems.extend(_validate_parachute(params))
        if "accel" not in ctx.inputs or "trajectory" not in ctx.inputs:
            problems.append("inputs accel and trajectory required")
        return problems
    for slot in ("imu_errors", "atmosphere_prior"):
        if slot in ctx.inputs:
            problems.append(f"inputs.{slot} expected only with method = 'atmosphere_relative'")
    if params.drag_coefficient == "aero_model" and params.aero is None:
        problems.append("aero required with drag_coefficient = 'aero_model' (or use 'constant_2')")
    if params.boundary == "surface" and params.surface_pressure_pa is None:
        problems.append("surface_pressure_pa required with boundary = 'surface'")
    if params.exponential_segment == "surface_anchor":
        if params.surface_density_kg_m3 is None:
            problems.append("surface_density_kg_m3 required with exponential_segment = 'surface_anchor'")
        if "atmosphere_nominal" not in ctx.inputs:
            problems.append("inputs.atmosphere_nominal required with exponential_segment = 'surface_anchor' (it "
                            "gives the samples below the cut)")
    return problems


RECONSTRUCT_ATMOSPHERE = Stage(
    name="reconstruct_atmosphere",
    validate=_validate,
    func=_run,
    code_modules=("edlpipe.adapters.atmosphere_relative", "edlpipe.science.parachute_density"),  # imported inside _run: in the cache key all the same
    inputs=(Input("accel", doc="filtered acceleration (axial deceleration column)"),
            Input("trajectory", doc="best-estimate trajectory, with alt_sigma_m and v_rel_sigma_m_s"),
            Input("atmosphere_nominal", optional=True, doc="nominal atmosphere used below t_cut_s"),
            Input("attitude", optional=True, doc="alpha_total_rad; else alpha_deg"),
            Input("imu_errors", optional=True,
                  doc="atmosphere_relative: the filter's estimated IMU errors (accel_bias_x/y/z rows, instrument "
                      "axes): the accelerations are bias-compensated and the bias 1-sigma enters the uncertainty"),
            Input("atmosphere_prior", optional=True,
                  doc="atmosphere_relative: a reconstructed atmosphere (t_s, rho_kg_m3, T_k; a first pass's "
                      "output) whose Mach and Knudsen numbers replace the pre-flight nominal's in the aero lookups "
                      "(the second pass)")),
    outputs=("atmosphere", "relative"),
    params=(
        Param("method", "str", "deceleration_profile", choices=("deceleration_profile", "atmosphere_relative"),
              doc="'deceleration_profile': axial deceleration along the trajectory, C_A iterated with Mach "
                  "(Withers 5.2; Pathfinder); 'atmosphere_relative': Karlgaard & Tynis 4-5.3 (flow angles both "
                  "ways, q from the axial acceleration, nominal winds, pre-flight blending, Monte Carlo 1-sigma)"),
        Param("preflight", "model:atmosphere", None,
              doc="atmosphere_relative: pre-flight model with dispersed profiles (nominal winds, first-pass "
                  "ambient atmosphere, blending; edlpipe.contracts.DispersedAtmosphereModel)"),
        Param("winds", "model:atmosphere", None,
              doc="atmosphere_relative: model whose wind(alt_m) gives the winds (default: the preflight model's "
                  "nominal winds)"),
        Param("normal_columns", "list[str]", ["a_y_m_s2", "a_z_m_s2"], length=2,
              doc="atmosphere_relative: body-frame normal acceleration columns (y, z) for the ADB angles"),
        Param("band_top_m", "float", 86.6e3, unit="m",
              doc="atmosphere_relative: top of the reconstructed band (Karlgaard & Tynis 5.3: 86.6 km)"),
        Param("band_bottom_m", "float", 14.4e3, unit="m",
              doc="atmosphere_relative: bottom of the reconstructed band (Karlgaard & Tynis 5.3: 14.4 km)"),
        Param("top_alt_m", "float", 200e3, unit="m",
              doc="atmosphere_relative: altitude of p = 0 for the top-down hydrostatic integral (5.3: 200 km)"),
        Param("anchor_window_m", "float", 2000.0, unit="m", min=0, min_exclusive=True,
              doc="atmosphere_relative: layer at each band edge over which the best-fit profile is anchored"),
        Param("best_fit_pool", "int", 50, min=1,
              doc="atmosphere_relative: the best-fitting dispersed profiles (by 'rms') the uncertainty draws from"),
        Param("best_fit", "str", "rms", choices=("rms", "predictive"),
              doc="atmosphere_relative: ranking of the dispersed profiles: 'rms' of the ln-density residual on a "
                  "250 m grid; 'predictive': of the 100 best 'rms' fits, the one nearest the ensemble's "
                  "conditional prediction outside the band (atmosphere_blend.conditional_prediction)"),
        Param("lower_constraint", "str", "none", choices=("none", "parachute"),
              doc="atmosphere_relative: what else scores the dispersed profile used below the band (and the Monte "
                  "Carlo pool): 'none' (the band's density only); 'parachute': also the shape of ln density under "
                  "the parachute from the sensed drag, the parachute's C_D factor profiled out "
                  "(edlpipe.science.parachute_density; needs best_fit = 'rms' and the parachute_* parameters)"),
        Param("parachute_window_t_s", "list[float]", [], unit="s",
              doc="atmosphere_relative, lower_constraint 'parachute': [start, end] of the parachute-phase epochs "
                  "(after the inflation transient, before backshell separation)"),
        Param("parachute_area_m2", "float", None, unit="m^2", min=0, min_exclusive=True,
              doc="atmosphere_relative, 'parachute': parachute reference area S_0"),
        Param("parachute_cd_mach", "list[float]", [], unit="1", min=0,
              doc="atmosphere_relative, 'parachute': Mach knots of the nominal parachute drag coefficient"),
        Param("parachute_cd", "list[float]", [], unit="1", min=0,
              doc="atmosphere_relative, 'parachute': nominal parachute C_D at parachute_cd_mach (its level is "
                  "profiled out; only its Mach shape matters)"),
        Param("parachute_mass_t_s", "list[float]", [], unit="s",
              doc="atmosphere_relative, 'parachute': times from which parachute_mass_kg holds (empty: mass_kg)"),
        Param("parachute_mass_kg", "list[float]", [], unit="kg", min=0,
              doc="atmosphere_relative, 'parachute': system mass from each parachute_mass_t_s on"),
        Param("parachute_band_weight", "float", 1.0, unit="1", min=0,
              doc="atmosphere_relative, 'parachute': weight of the band's rms term in the score of the profile "
                  "below the band (1: the band as one independent datum; 0: the parachute phase alone)"),
        Param("parachute_blend", "str", "density", choices=("density", "temperature"),
              doc="atmosphere_relative, 'parachute': below the band, the lower member's density anchored at the "
                  "band bottom ('density', as with 'none'), or its temperature with the band-bottom offset released "
                  "to zero at the top of the parachute data, integrated hydrostatically ('temperature')"),
        Param("parachute_extrapolation_lapse_sigma_k_km", "float", 0.0, unit="K/km", min=0,
              doc="atmosphere_relative, 'parachute' with parachute_blend 'temperature': 1-sigma of the lapse rate "
                  "below the lowest parachute datum relative to the member's (the surface is extrapolated)"),
        Param("parachute_bin_m", "float", 250.0, unit="m", min=0, min_exclusive=True,
              doc="atmosphere_relative, 'parachute': altitude bin of the ln-density shape observations"),
        Param("parachute_cd_sigma_fraction", "float", None, unit="1", min=0, min_exclusive=True,
              doc="atmosphere_relative, 'parachute': prior 1-sigma of ln k, the flight C_D over the nominal "
                  "(default: none, k free)"),
        Param("parachute_cd_mach_slope_sigma", "float", 0.0, unit="1", min=0,
              doc="atmosphere_relative, 'parachute': 1-sigma of d ln C_D / d Mach, the table's shape error "
                  "(a profiled nuisance; 0: the shape taken as exact)"),
        Param("parachute_direction_sigma_deg", "float", 1.0, unit="deg", min=0,
              doc="atmosphere_relative, 'parachute': 1-sigma of the drag direction as the air-velocity direction "
                  "(the body's normal force, attitude)"),
        Param("parachute_vertical_wind_sigma_m_s", "float", 0.0, unit="m/s", min=0,
              doc="atmosphere_relative, 'parachute': 1-sigma of the vertical wind (taken as zero)"),
        Param("parachute_vertical_wind_correlation_m", "float", 1000.0, unit="m", min=0, min_exclusive=True,
              doc="atmosphere_relative, 'parachute': correlation length in altitude of the vertical wind error"),
        Param("smoothing_window_m", "float", 0.0, unit="m", min=0,
              doc="atmosphere_relative: width of the local-linear smoothing in altitude of the reconstructed ln "
                  "density in the band, applied to the Monte Carlo rows too (0: none)"),
        Param("molar_mass_kg_kmol", "float", None, unit="kg/kmol", min=0, min_exclusive=True,
              doc="atmosphere_relative: mean molar mass (default 43.49)"),
        Param("aero_sigma_mach", "list[float]", [], unit="1", min=0,
              doc="atmosphere_relative: Mach knots of the C_A 1-sigma fraction (else aero_sigma_fraction)"),
        Param("aero_sigma_fractions", "list[float]", [], unit="1", min=0,
              doc="atmosphere_relative: C_A 1-sigma fraction at the aero_sigma_mach knots"),
        Param("uncertainty_samples", "int", 200, min=10, max=5000,
              doc="atmosphere_relative: Monte Carlo rows of the 1-sigma"),
        Param("uncertainty_seed", "int", 12, min=0, doc="atmosphere_relative: seed of the Monte Carlo"),
        Param("boundary", "str", "top", choices=("top", "surface"),
              doc="hydrostatic boundary: Withers Eq. 29-30 at the top, or surface_pressure_pa (bottom-up)"),
        Param("surface_pressure_pa", "float", None, unit="Pa", min=0, min_exclusive=True,
              doc="surface pressure for boundary 'surface'"),
        Param("surface_alt_m", "float", 0.0, unit="m", doc="altitude of surface_pressure_pa"),
        Param("molecular_mass", "str", "variable", choices=("variable", "constant"),
              doc="43.49 kg/kmol, decreasing above 100 km (Withers 6.2), or 43.2685 (Christian IV.F)"),
        Param("drag_coefficient", "str", "aero_model", choices=("aero_model", "constant_2"),
              doc="C_A from the aero model (iterated with Mach), or Withers' C = 2 (section 6.3)"),
        Param("aero", "model:aero", None, doc="capsule aerodynamics (Table 4), for 'aero_model'"),
        Param("gravity", "model:gravity", doc="gravity model (radial component)"),
        Param("mass_kg", "float", unit="kg", min=0, min_exclusive=True,
              doc="vehicle mass above the cut (Pathfinder 585.3)"),
        Param("ref_area_m2", "float", unit="m^2", min=0, min_exclusive=True, doc="reference area (Pathfinder 5.526)"),
        Param("accel_sigma_m_s2", "float", unit="m/s^2", min=0,
              doc="accelerometer noise per sample (Pathfinder: 1,500 micro-g = 0.0147 m/s^2, Christian Table 5)"),
        Param("accel_sigma_gain_m_s2", "list[float]", [], unit="m/s^2", min=0,
              doc="noise per gain state instead (one more value than the accel dataset's gain_switch_times_s)"),
        Param("accel_bias_sigma_m_s2", "float", None, unit="m/s^2", min=0,
              doc="1-sigma of the residual accelerometer bias (default: the ingest's bias_sigma_m_s2, else 0)"),
        Param("aero_sigma_fraction", "float", None, unit="1", min=0,
              doc="fractional 1-sigma aerodynamic bias (default: the aero model's coefficient_sigma by regime)"),
        Param("aero_local_sigma_fraction", "float", None, unit="1", min=0,
              doc="fractional 1-sigma of the aero error that varies along the flight, independent between samples "
                  "(default: the aero model's local part; 0 with aero_sigma_fraction; 1/3 of C = 2's 20 %)"),
        Param("p_top_sigma_fraction", "float", 0.0, unit="1", min=0,
              doc="model error of the top boundary pressure (Withers Eq. 29, isothermal top layer), fraction"),
        Param("molecular_mass_sigma_fraction", "float", 0.0, unit="1", min=0,
              doc="fractional 1-sigma of the mean molecular mass above molecular_mass_sigma_above_m"),
        Param("molecular_mass_sigma_above_m", "float", 100e3, unit="m",
              doc="altitude above which the molecular mass is uncertain (homopause)"),
        Param("molecular_mass_sigma_per_m", "float", 0.0, unit="kg/kmol/m", min=0,
              doc="1-sigma of M growing above molecular_mass_sigma_above_m (e.g. the size of the assumed decrease)"),
        Param("molecular_mass_table", ListOf(Tuple(Float(unit="m"), Float(min=0, unit="kg/kmol"),
                                                   names=("alt_m", "M_kg_kmol")), increasing=True), [],
              unit="[m, kg/kmol]",
              doc="tabulated mean molecular mass [[alt_m, kg/kmol], ...] for molecular_mass = 'variable' "
                  "(e.g. the PDS edlddrds profile); empty: 43.49 decreasing above 100 km"),
        Param("exponential_segment", "str", "nominal", choices=("nominal", "surface_anchor"),
              doc="below the cut: the nominal atmosphere's density at the trajectory's altitude, or an exponential "
                  "refitted through surface_density_kg_m3 and this profile's bottom (Christian V.D)"),
        Param("surface_density_kg_m3", "float", None, unit="kg/m^3", min=0, min_exclusive=True,
              doc="measured surface density (at surface_alt_m) for exponential_segment = 'surface_anchor'"),
        Param("surface_density_sigma_fraction", "float", 0.0, unit="1", min=0,
              doc="fractional 1-sigma of that surface density"),
        Param("exponential_model_sigma_fraction", "float", 0.0, unit="1", min=0,
              doc="model error of an isothermal segment through the real atmosphere, fraction"),
        Param("exponential_temperature_sigma_fraction", "float", 0.0, unit="1", min=0,
              doc="temperature model error below the cut (an isothermal segment against the real lapse rate)"),
        Param("join_window_m", "float", 500.0, unit="m", min=0, min_exclusive=True,
              doc="the join density is a log-linear fit over this layer above the join"),
        Param("accel_column", "str", "a_z_m_s2", doc="axial deceleration column"),
        Param("alpha_deg", "float", 0.0, unit="deg", doc="total angle of attack without an attitude input"),
        Param("t_cut_s", "float", unit="s",
              doc="end of the usable deceleration profile (Pathfinder 171; Phoenix: parachute deployment)"),
        Param("min_accel_m_s2", "float", 0.005, unit="m/s^2", min=0, doc="top of the usable profile"),
        Param("top_span_m", "float", 10e3, unit="m", min=0, min_exclusive=True,
              doc="top layer for the scale-height boundary condition (Withers 6.2: 10 km)"),
        Param("gamma", "float", atm.GAMMA_MARS, unit="1", min=1, min_exclusive=True, doc="ratio of specific heats (CO2)"),
        Param("rarefied", "bool", True, doc="pass the Knudsen number to the aero model"),
    ),
)


@hookimpl
def edlpipe_register_stages():
    return [RECONSTRUCT_ATMOSPHERE]
