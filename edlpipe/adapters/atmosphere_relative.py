"""``reconstruct_atmosphere`` with ``method = "atmosphere_relative"`` (Karlgaard & Tynis sections 4, 5.2-5.3).

The atmosphere-relative reconstruction of an IMU-navigated entry (Phoenix), on the epochs of the best-estimate
trajectory (entry to landing):

1. Air-relative velocity: the trajectory's planet-relative velocity (areodetic NED from ``v_rel_m_s``,
   ``fpa_rel_deg``, ``azimuth_rel_deg``) less the NOMINAL wind of the pre-flight model, in body axes through the
   trajectory's attitude (roll/pitch/yaw against NED): flow angles alpha, beta, alpha_total ("IMU", with 1-sigma
   from the navigation covariance ``cov_*`` and the pre-flight wind spread; :mod:`edlpipe.science.flow_angles`).
   The ADB angles' 1-sigma: accelerometer noise, the aero ratio's uncertainty and the accelerometer misalignment
   (the filter's estimate sigma from ``imu_errors``: the axial force leaking into the normal axes).
2. Ambient atmosphere for the aero database lookups: the pre-flight nominal (first pass) or a previously
   reconstructed atmosphere (input ``atmosphere_prior``: the second pass, "the reconstructed atmosphere
   superimposed on the trajectory") -- Mach number and Knudsen number at each epoch.
3. Angles from the acceleration ratios ("ADB"): |a_n| / |a_x| = C_N / C_A (alpha_total, Mach) inverted.
4. Dynamic pressure from the axial acceleration, q = m |a_x| / (S C_A), density rho = 2 q / V_air^2, while the
   capsule aerodynamics hold (t <= t_cut_s) and inside the band [band_bottom_m, band_top_m].
   With ``smoothing_window_m`` > 0 the band's ln rho (and every Monte Carlo row of it) is smoothed by a
   local-linear fit in altitude over that window (:func:`~edlpipe.science.atmosphere_blend.local_linear_smooth`):
   it averages the accelerometer noise where the deceleration is small (the band top) and reproduces the
   exponential trend exactly; Phoenix uses 1 km, 1/6 of the pre-flight dispersions' shortest correlation length.
5. Blending (:mod:`edlpipe.science.atmosphere_blend`): the best-fitting dispersed profile of the pre-flight model,
   anchored at the band's edges, outside the band; pressure top-down from p = 0 at ``top_alt_m``; T = M p / (R rho);
   Mach = V_air / a(T); q = 0.5 rho V_air^2 outside the band. ``best_fit`` ranks the profiles: ``rms`` (the RMS
   ln-density residual on a 250 m grid; the default) or ``predictive`` (of the 100 best ``rms`` fits, the one
   whose profile outside the band -- temperature below it, ln-density shape above it -- is nearest the ensemble's
   Gaussian conditional prediction given the band (the reconstruction's error covariance from its Monte Carlo
   rows on 2 km bins), :func:`~edlpipe.science.atmosphere_blend.conditional_prediction`). Whatever the ranking, the Monte Carlo rows
   draw their member from the ``best_fit_pool`` best ``rms`` fits.

6. Lower constraint (``lower_constraint = "parachute"``): the binned ln density under the parachute, known up to
   ln k (:mod:`edlpipe.science.parachute_density`: drag along the air velocity, the air velocity from the drag
   direction and the vertical velocity, the nominal ``parachute_cd`` table, the body's aero, the
   ``parachute_mass_*`` steps), scores the member used BELOW the band and its own Monte Carlo pool
   (:func:`_select_below`: ln k and the C_D Mach slope profiled out, plus ``parachute_band_weight`` times the band's
   ``rms`` term); above the band the ``best_fit`` member is kept. With ``parachute_blend = "temperature"`` the
   lower member's temperature is used below the band (the band-bottom offset released to zero at the top of the
   parachute data; :func:`~edlpipe.science.atmosphere_blend.temperature_blend_below`), its lapse rate below the
   lowest parachute datum uncertain by ``parachute_extrapolation_lapse_sigma_k_km`` in the Monte Carlo rows.

Uncertainty: a seeded Monte Carlo (``uncertainty_samples`` rows) of the error sources through the whole nonlinear
chain: the aerodynamic C_A bias (``aero_sigma_*``, Mach-dependent fraction, one draw per row), the residual
accelerometer bias (one draw; from the filter's estimate sigma when ``imu_errors`` is wired), accelerometer noise
(with the correlation between epochs of the low-pass copy it was measured on, :func:`_noise_rows`), the
trajectory's speed error (``v_rel_sigma_m_s``, one draw scaling it), the wind error (the deviation of a randomly
drawn dispersed profile's wind from the nominal, projected on the air velocity), and the blending (each row anchors
a member drawn from the ``best_fit_pool`` best ``rms`` fits). The 1-sigma columns are the standard deviations of the
rows about the best estimate (row 0: no perturbation, the chosen member).
"""

from __future__ import annotations

import numpy as np

from edlpipe.contracts import DispersedAtmosphereModel
from edlpipe.errors import DataError
from edlpipe.science import atmosphere as atm
from edlpipe.science import atmosphere_blend as ab
from edlpipe.science import flow_angles as fa
from edlpipe.science import parachute_density as pdn
from edlpipe.science.atmosphere_blend import blend_ln_density, rank_members, top_down_pressure
from edlpipe.science.quaternion import to_dcm

__all__ = ["run_atmosphere_relative", "RELATIVE_COLUMNS"]

RELATIVE_COLUMNS = (
    "t_s", "alt_m", "v_air_m_s", "v_air_sigma_m_s", "mach", "mach_sigma", "q_pa", "q_sigma_pa",
    "alpha_deg", "beta_deg", "alpha_total_deg", "alpha_sigma_deg", "beta_sigma_deg", "alpha_total_sigma_deg",
    "alpha_adb_deg", "beta_adb_deg", "alpha_total_adb_deg", "alpha_adb_sigma_deg", "beta_adb_sigma_deg",
    "alpha_total_adb_sigma_deg",
    "wind_east_m_s", "wind_north_m_s", "wind_sigma_m_s", "mach_ambient", "C_A", "source",
)
_COV = ("x", "y", "z", "vx", "vy", "vz", "psix", "psiy", "psiz")


def _navigation_covariance(traj) -> np.ndarray:
    """(n, 9, 9) from the trajectory's lower-triangle ``cov_<a>_<b>_<unit>`` columns."""
    names = {}
    for c in traj.columns:
        if c.startswith("cov_"):
            parts = c.split("_")
            names[(parts[1], parts[2])] = c
    n = len(traj)
    P = np.zeros((n, 9, 9))
    for i, a in enumerate(_COV):
        for j, b in enumerate(_COV[: i + 1]):
            col = names.get((a, b))
            if col is None:
                raise DataError(f"input trajectory lacks the covariance column cov_{a}_{b}_* (the navigation "
                                "covariance of ekf_imu; method 'atmosphere_relative' needs it for the 1-sigma)")
            P[:, i, j] = P[:, j, i] = traj[col].to_numpy(float)
    return P


def _need(df, name, cols):
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise DataError(f"input {name} lacks column(s) {missing}; has {list(df.columns)[:20]}")


def _misalignment_sigma(imu_errors) -> float:
    """RMS 1-sigma (rad) of the filter's accelerometer misalignment estimates (0 without them): the leak of the
    axial force into the normal axes, which limits the ADB ratio at high dynamic pressure."""
    if imu_errors is None or "state" not in imu_errors:
        return 0.0
    sel = imu_errors["state"].astype(str).str.startswith("accel_misalignment")
    return float(np.sqrt(np.mean(imu_errors.loc[sel, "sigma"].to_numpy(float) ** 2))) if sel.any() else 0.0


def _bias_body(imu_errors, accel_meta, warn):
    """Accelerometer bias (body axes, m/s^2) and its 1-sigma from the filter's estimated IMU errors."""
    if imu_errors is None:
        return np.zeros(3), None
    _need(imu_errors, "imu_errors", ("state", "estimate", "sigma"))
    rows = {s: (e, sg) for s, e, sg in zip(imu_errors["state"], imu_errors["estimate"], imu_errors["sigma"])}
    keys = [f"accel_bias_{a}" for a in "xyz"]
    if not all(k in rows for k in keys):
        warn("reconstruct_atmosphere: imu_errors has no accel_bias_x/y/z rows; accelerations not compensated")
        return np.zeros(3), None
    M = np.asarray(accel_meta.get("imu_to_body", np.eye(3).ravel()), float).reshape(3, 3)
    b = M @ np.array([rows[k][0] for k in keys], float)
    s = np.sqrt(np.diag(M @ np.diag(np.array([rows[k][1] for k in keys], float) ** 2) @ M.T))
    return b, s


def run_atmosphere_relative(inputs, params, ctx):
    """The stage function of method ``atmosphere_relative`` (module docstring)."""
    import pandas as pd

    traj = inputs["trajectory"].sort_values("t_s", kind="stable").reset_index(drop=True)
    _need(traj, "trajectory", ("t_s", "alt_m", "lat_deg", "r_m", "v_rel_m_s", "fpa_rel_deg", "azimuth_rel_deg",
                               "roll_deg", "pitch_deg", "yaw_deg", "q_w", "q_x", "q_y", "q_z", "v_rel_sigma_m_s"))
    accel = inputs["accel"]
    cols = (params.accel_column, *params.normal_columns)
    _need(accel, "accel", ("t_s",) + cols)
    pre = params.preflight
    if not isinstance(pre, DispersedAtmosphereModel):
        raise DataError("reconstruct_atmosphere: the preflight model is not an edlpipe.contracts."
                        "DispersedAtmosphereModel (nominal profile + dispersed profiles)")
    if params.winds is not None and not hasattr(params.winds, "wind"):
        raise DataError("reconstruct_atmosphere: the winds model has no wind(alt_m) (east, north)")
    t = traj["t_s"].to_numpy(float)
    h = traj["alt_m"].to_numpy(float)
    n = t.size
    # -- 1. air-relative velocity and the IMU flow angles ----------------------------------------------------
    V = traj["v_rel_m_s"].to_numpy(float)
    gam = np.radians(traj["fpa_rel_deg"].to_numpy(float))
    az = np.radians(traj["azimuth_rel_deg"].to_numpy(float))
    v_ned = np.stack([V * np.cos(gam) * np.cos(az), V * np.cos(gam) * np.sin(az), -V * np.sin(gam)], axis=-1)
    we, wn = (np.asarray(x, float) for x in (params.winds or pre).wind(h))
    v_air_ned = v_ned - np.stack([wn, we, np.zeros(n)], axis=-1)
    C_nb = fa.dcm_ned_to_body(*(np.radians(traj[c].to_numpy(float)) for c in ("roll_deg", "pitch_deg", "yaw_deg")))
    v_b = np.einsum("nij,nj->ni", C_nb, v_air_ned)
    V_air = np.linalg.norm(v_b, axis=-1)
    alpha, beta, alpha_t = fa.angles_from_body_velocity(v_b)
    C_bi = to_dcm(traj[["q_w", "q_x", "q_y", "q_z"]].to_numpy(float))
    P = _navigation_covariance(traj)
    sig_w = _wind_sigma(pre, h)
    Pvb = fa.body_air_velocity_covariance(C_bi, np.einsum("nij,nj->ni", C_bi, v_b), P[:, 3:6, 3:6],
                                          P[:, 3:6, 6:9], P[:, 6:9, 6:9], C_nb, sig_w)
    J = fa.angle_jacobians(v_b)
    sig_alpha, sig_beta, sig_alpha_t = (np.sqrt(np.einsum("ni,nij,nj->n", j, Pvb, j)) for j in J)
    u_b = v_b / V_air[:, None]
    sig_V = np.sqrt(np.einsum("ni,nij,nj->n", u_b, Pvb, u_b))
    # -- 2. ambient atmosphere (first pass: pre-flight nominal; second pass: the prior reconstruction) -----------
    prior = inputs.get("atmosphere_prior")
    M_kg = float(params.molar_mass_kg_kmol or atm.M_MARS_LOWER_KG_KMOL)
    if prior is None:
        T_amb = np.asarray(pre.temperature(h), float)
        rho_amb = np.asarray(pre.density(h), float)
    else:
        _need(prior, "atmosphere_prior", ("t_s", "rho_kg_m3", "T_k"))
        pt = prior["t_s"].to_numpy(float)
        T_amb = np.interp(t, pt, prior["T_k"].to_numpy(float))
        rho_amb = np.exp(np.interp(t, pt, np.log(prior["rho_kg_m3"].to_numpy(float))))
    mach_amb = V_air / atm.sound_speed(T_amb, M_kg, params.gamma)
    aero = params.aero
    kn = aero.knudsen(np.clip(rho_amb, 1e-20, None)) if params.rarefied and hasattr(aero, "knudsen") else None
    # -- 3. accelerations at the epochs (bias-compensated with the filter's estimate) -----------------------------
    ta = accel["t_s"].to_numpy(float)
    b_body, b_sig = _bias_body(inputs.get("imu_errors"), accel.attrs.get("meta", {}), ctx.warn)
    a_b = np.stack([np.interp(t, ta, accel[c].to_numpy(float)) for c in cols], axis=-1) - b_body[None, :]
    a_x = np.abs(a_b[:, 0])
    a_n = np.hypot(a_b[:, 1], a_b[:, 2])
    bias_sigma = params.accel_bias_sigma_m_s2
    if bias_sigma is None:
        bias_sigma = float(b_sig[0]) if b_sig is not None else 0.0
    aero_ok = (t >= 0.0) & (t <= params.t_cut_s) & (a_x >= params.min_accel_m_s2)
    # ADB angles
    alpha_max = float(np.max(np.abs(getattr(aero, "alpha_nodes_rad", np.radians([20.0])))))

    sel = np.flatnonzero(aero_ok)

    def ratio_of_alpha(A, Mach):
        ca, cn = aero.coefficients(A, Mach, None if kn is None else np.broadcast_to(kn[sel], A.shape))
        return np.asarray(cn, float) / np.asarray(ca, float)

    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(aero_ok, a_n / a_x, np.nan)
    adb_t = np.full(n, np.nan)
    adb_sig = np.full(n, np.nan)
    frac = _aero_fraction(params, mach_amb)
    if sel.size:
        at, slope = fa.adb_total_alpha(ratio[sel], mach_amb[sel], ratio_of_alpha, alpha_max)
        adb_t[sel] = at
        # noise of the three axes, the aero ratio's uncertainty, and the axial force leaking into the normal axes
        # through the accelerometer misalignment (the filter's estimate sigma, ~0.1 mrad: ~0.08 deg near 1 deg)
        s_ratio = np.sqrt((params.accel_sigma_m_s2 * np.sqrt(1.0 + ratio[sel] ** 2) / a_x[sel]) ** 2
                          + (np.sqrt(2.0) * frac[sel] * ratio[sel]) ** 2 + _misalignment_sigma(inputs.get("imu_errors")) ** 2)
        adb_sig[sel] = slope * s_ratio
    adb_alpha, adb_beta = fa.adb_angles(a_b, adb_t)
    adb_sig_alpha, adb_sig_beta = fa.adb_angle_sigmas(a_b, adb_t, adb_sig, params.accel_sigma_m_s2)
    # -- 4. dynamic pressure and density from the axial acceleration ---------------------------------------------
    C_A = np.asarray(aero.coefficients(alpha_t, mach_amb, kn)[0], float)
    with np.errstate(invalid="ignore", divide="ignore"):
        q_acc = params.mass_kg * a_x / (params.ref_area_m2 * C_A)
    in_band = aero_ok & (h <= params.band_top_m) & (h >= params.band_bottom_m) & np.isfinite(q_acc)
    if in_band.sum() < 10:
        raise DataError(f"reconstruct_atmosphere: fewer than 10 trajectory epochs with usable deceleration between "
                        f"band_bottom_m = {params.band_bottom_m:g} and band_top_m = {params.band_top_m:g} m "
                        f"(t <= t_cut_s = {params.t_cut_s:g}, |a_x| >= min_accel_m_s2 = {params.min_accel_m_s2:g})")
    k_in = np.flatnonzero(in_band)
    side = np.where(t < t[k_in[0]], 1, np.where(t > t[k_in[-1]], -1, 0))
    band = side == 0
    # -- 5. blending, pressure, temperature: best estimate (row 0) and Monte Carlo rows -----------------------------
    h_top = np.arange(np.ceil((h.max() + 1.0) / 500.0) * 500.0, params.top_alt_m + 1.0, 500.0)
    h_all = np.concatenate([h, h_top])
    side_all = np.concatenate([side, np.ones(h_top.size, int)])
    lat = np.radians(traj["lat_deg"].to_numpy(float))
    r = traj["r_m"].to_numpy(float)
    g_all = np.asarray(params.gravity.radial(np.concatenate([r, r.max() + (h_top - h.max())]),
                                             np.concatenate([lat, np.full(h_top.size, lat[0])])), float)
    S = int(params.uncertainty_samples)
    rng = np.random.default_rng(np.random.SeedSequence(params.uncertainty_seed))
    # error sources (row 0 unperturbed)
    xi = rng.standard_normal((4, S + 1))
    xi[:, 0] = 0.0
    wind_members = rng.integers(0, pre.n_profiles, S + 1)
    v_sig_traj = traj["v_rel_sigma_m_s"].to_numpy(float)
    dV = xi[2][:, None] * v_sig_traj[None, :]
    uniq = np.unique(wind_members)
    me, mn = pre.members_wind(h, uniq)
    idx = np.searchsorted(uniq, wind_members)
    dwe, dwn = me[idx] - we[None, :], mn[idx] - wn[None, :]
    dwe[0] = dwn[0] = 0.0
    # air velocity changes by -dw; its component along the air velocity
    u_n, u_e = v_air_ned[:, 0] / V_air, v_air_ned[:, 1] / V_air
    dV = dV - (dwe * u_e[None, :] + dwn * u_n[None, :])
    noise = _noise_rows(rng, t, band, S + 1, accel.attrs.get("meta", {}))
    noise[0] = 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        dlnq = (xi[0][:, None] * frac[None, :] + xi[1][:, None] * bias_sigma / a_x[None, :]
                + noise * params.accel_sigma_m_s2 / a_x[None, :])
    V_s = V_air[None, :] + dV
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN outside the band (not used there)
        ln_rho_band = np.log(2.0 * q_acc)[None, :] + dlnq - 2.0 * np.log(V_s)
    if params.smoothing_window_m > 0:
        ln_rho_band[:, band] = ab.local_linear_smooth(h[band], ln_rho_band[:, band], params.smoothing_window_m)
    chute = None
    if params.lower_constraint == "parachute":
        chute = _parachute_observation(t, h, v_ned, C_nb, a_b, T_amb, M_kg, kn, v_sig_traj, params)
    fit = _band_fit(h, band, ln_rho_band, pre)
    best, pool, fit_info = _select(fit, h, pre, params)
    members = np.concatenate([[best], pool[rng.integers(0, pool.size, S)]])
    below = members
    fit_info["lower_constraint"] = params.lower_constraint
    if chute is not None:  # below the band: the member that fits the parachute phase too (its own pool)
        best_b, pool_b, info_b = _select_below(fit, pre, params, chute)
        fit_info.update(info_b)
        below = np.concatenate([[best_b], pool_b[rng.integers(0, pool_b.size, S)]])
    uniq_m = np.unique(np.concatenate([members, below]))
    ln_all = pre.members_ln_density(h_all, uniq_m)
    ln_mem = np.where((side_all < 0)[None, :], ln_all[np.searchsorted(uniq_m, below)],
                      ln_all[np.searchsorted(uniq_m, members)])
    ln_rec = np.concatenate([np.where(band[None, :], ln_rho_band, 0.0), np.zeros((S + 1, h_top.size))], axis=1)
    ln_rho = blend_ln_density(h_all, ln_rec, ln_mem, side_all, params.anchor_window_m)
    rho_all = np.exp(ln_rho)
    p_all = top_down_pressure(h_all, rho_all, g_all, params.top_alt_m, 0.0)
    rho_s, p_s = rho_all[:, :n], p_all[:, :n]
    T_s = M_kg * p_s / (atm.R_UNIVERSAL_J_KMOL_K * rho_s)
    if chute is not None and params.parachute_blend == "temperature":
        # below the band: the lower member's temperature, the band-bottom offset released to zero at the top of the
        # parachute data, integrated hydrostatically from the band bottom (atmosphere_blend.temperature_blend_below)
        k_b = k_in[np.argmin(h[k_in])]
        lo = side < 0
        grid = np.arange(h[k_b], h[lo].min() - 50.0, -50.0) if lo.any() else np.array([h[k_b]])
        uniq_b = np.unique(below)
        T_grid = pre.members_temperature(grid, uniq_b)[np.searchsorted(uniq_b, below)]
        # below the lowest parachute datum the member's temperature is an extrapolation: its lapse rate there is
        # uncertain by parachute_extrapolation_lapse_sigma_k_km (one draw per Monte Carlo row; row 0 unperturbed)
        z_low = float(np.min(chute["alt_m"]))
        xi_l = np.random.default_rng(np.random.SeedSequence(params.uncertainty_seed, spawn_key=(7,))
                                     ).standard_normal(S + 1)
        xi_l[0] = 0.0
        T_grid = T_grid + (xi_l[:, None] * params.parachute_extrapolation_lapse_sigma_k_km * 1e-3
                           * np.maximum(z_low - grid, 0.0)[None, :])
        o_h = np.argsort(h_all)
        g_grid = np.interp(grid, h_all[o_h], g_all[o_h])
        rho_b, p_b, T_b = ab.temperature_blend_below(h[lo], grid, T_grid, T_s[:, k_b], p_s[:, k_b],
                                                     float(np.max(chute["alt_m"])), g_grid, M_kg,
                                                     atm.R_UNIVERSAL_J_KMOL_K)
        rho_s, p_s, T_s = rho_s.copy(), p_s.copy(), T_s.copy()
        rho_s[:, lo], p_s[:, lo], T_s[:, lo] = rho_b, p_b, T_b
    mach_s = V_s / atm.sound_speed(T_s, M_kg, params.gamma)
    q_s = 0.5 * rho_s * V_s**2

    def sd(x):
        return np.sqrt(np.mean((x[1:] - x[0]) ** 2, axis=0))

    source = np.where(band, "reconstructed", "preflight_best_fit")
    atmos = pd.DataFrame({
        "t_s": t, "alt_m": h, "rho_kg_m3": rho_s[0], "p_pa": p_s[0], "T_k": T_s[0],
        "rho_sigma_kg_m3": sd(rho_s), "p_sigma_pa": sd(p_s), "T_sigma_k": sd(T_s),
        "mach": mach_s[0], "q_pa": q_s[0], "alpha_total_deg": np.degrees(alpha_t), "source": source,
    })
    rel = pd.DataFrame({
        "t_s": t, "alt_m": h, "v_air_m_s": V_air, "v_air_sigma_m_s": np.sqrt(np.mean(dV[1:] ** 2, axis=0)),
        "mach": mach_s[0], "mach_sigma": sd(mach_s), "q_pa": q_s[0], "q_sigma_pa": sd(q_s),
        "alpha_deg": np.degrees(alpha), "beta_deg": np.degrees(beta), "alpha_total_deg": np.degrees(alpha_t),
        "alpha_sigma_deg": np.degrees(sig_alpha), "beta_sigma_deg": np.degrees(sig_beta),
        "alpha_total_sigma_deg": np.degrees(sig_alpha_t),
        "alpha_adb_deg": np.degrees(adb_alpha), "beta_adb_deg": np.degrees(adb_beta),
        "alpha_total_adb_deg": np.degrees(adb_t), "alpha_adb_sigma_deg": np.degrees(adb_sig_alpha),
        "beta_adb_sigma_deg": np.degrees(adb_sig_beta), "alpha_total_adb_sigma_deg": np.degrees(adb_sig),
        "wind_east_m_s": we, "wind_north_m_s": wn, "wind_sigma_m_s": sig_w, "mach_ambient": mach_amb,
        "C_A": C_A, "source": source,
    }, columns=list(RELATIVE_COLUMNS))
    if "event" in traj.columns:
        rel["event"] = traj["event"].to_numpy()
    meta = {
        "method": "atmosphere_relative", "pass": "second (prior reconstruction)" if prior is not None else
        "first (pre-flight nominal)", "band_m": [params.band_bottom_m, params.band_top_m],
        "band_t_s": [float(t[k_in[0]]), float(t[k_in[-1]])], "best_fit_member": int(best),
        "best_fit_pool": [int(x) for x in pool], **fit_info,
        "top_alt_m": params.top_alt_m, "p_top_pa": 0.0, "molar_mass_kg_kmol": M_kg, "gamma": params.gamma,
        "accel_bias_body_m_s2": [float(x) for x in b_body], "accel_bias_sigma_m_s2": float(bias_sigma),
        "uncertainty": f"Monte Carlo, {S} rows, seed {params.uncertainty_seed}",
        "winds": "nominal winds of the pre-flight model" if params.winds is None else "the winds model",
    }
    atmos.attrs["meta"] = meta
    rel.attrs["meta"] = meta
    atmos.attrs["units"] = {"mach": "1", "source": "1"}
    rel.attrs["units"] = {"mach": "1", "mach_sigma": "1", "mach_ambient": "1", "C_A": "1", "source": "1"}
    return {"atmosphere": atmos, "relative": rel}


PREDICTIVE_CANDIDATES = 100
FEATURE_STEP_M = 2000.0
BELOW_STEP_M = 1000.0
ABOVE_STEP_M = 4000.0


def _parachute_observation(t, h, v_ned, C_nb, a_b, T_amb, M_kg, kn, v_sigma, params):
    """The binned parachute-phase ln-density shape and its 1-sigma (:mod:`edlpipe.science.parachute_density`).

    Epochs inside ``parachute_window_t_s``; the air velocity from the drag direction and the vertical velocity;
    Mach from the ambient temperature (pre-flight nominal or the prior reconstruction) for the nominal
    ``parachute_cd`` table; the body's drag from the aero database at the total angle of attack of that air
    velocity; the mass by the ``parachute_mass_*`` steps."""
    t0, t1 = params.parachute_window_t_s
    w = np.flatnonzero((t >= t0) & (t <= t1))
    if w.size < 10:
        raise DataError(f"reconstruct_atmosphere: fewer than 10 trajectory epochs inside parachute_window_t_s = "
                        f"[{t0:g}, {t1:g}] s (lower_constraint = 'parachute')")
    f_ned = np.einsum("nji,nj->ni", C_nb[w], a_b[w])  # body -> NED: the transpose of C_nb
    v_air, tan_th = pdn.air_velocity_from_drag(f_ned, v_ned[w])
    V = np.linalg.norm(v_air, axis=-1)
    _, _, alpha_t = fa.angles_from_body_velocity(np.einsum("nij,nj->ni", C_nb[w], v_air))
    mach = V / atm.sound_speed(T_amb[w], M_kg, params.gamma)
    ca, cn = (np.asarray(c, float) for c in params.aero.coefficients(alpha_t, mach, None if kn is None else kn[w]))
    area = (params.parachute_area_m2 * np.interp(mach, params.parachute_cd_mach, params.parachute_cd)
            + params.ref_area_m2 * (ca * np.cos(alpha_t) + cn * np.sin(alpha_t)))
    steps_t = list(params.parachute_mass_t_s or [])
    mass = (np.asarray(params.parachute_mass_kg, float)[np.clip(np.searchsorted(steps_t, t[w], side="right") - 1,
                                                                 0, None)] if steps_t else params.mass_kg)
    y = pdn.ln_density_shape(f_ned, v_air, mass, area)
    D = -np.einsum("ni,ni->n", f_ned, v_air) / V
    hb, (yb, Db, Vb, vdb, tb, Mb, sv), cnt = ab.binned_profile(
        h[w], np.vstack([y, D, V, v_ned[w, 2], tan_th, mach, v_sigma[w]]), params.parachute_bin_m)
    if hb.size < 3:
        raise DataError("reconstruct_atmosphere: fewer than 3 altitude bins of parachute-phase density "
                        f"(parachute_window_t_s = [{t0:g}, {t1:g}] s, parachute_bin_m = {params.parachute_bin_m:g})")
    cov = pdn.ln_density_covariance(
        Db, Vb, vdb, tb, cnt, hb, accel_sigma_m_s2=params.accel_sigma_m_s2,
        direction_sigma_rad=np.radians(params.parachute_direction_sigma_deg),
        vertical_wind_sigma_m_s=params.parachute_vertical_wind_sigma_m_s,
        vertical_wind_correlation_m=params.parachute_vertical_wind_correlation_m, v_down_sigma_m_s=sv)
    return {"alt_m": hb, "ln_rho": yb, "cov": cov, "sigma": np.sqrt(np.diag(cov)), "mach": Mb}


def _parachute_misfit(chute, pre, params):
    """Reduced chi-square of every dispersed profile against the parachute-phase shape, ln k (and the C_D Mach
    slope) profiled out; and the ln k estimates."""
    cols = [np.ones_like(chute["mach"])]
    priors = [params.parachute_cd_sigma_fraction if params.parachute_cd_sigma_fraction else np.inf]
    if params.parachute_cd_mach_slope_sigma > 0:
        cols.append(chute["mach"] - chute["mach"].mean())
        priors.append(params.parachute_cd_mach_slope_sigma)
    return pdn.profiled_misfit(chute["ln_rho"], chute["cov"], pre.members_ln_density(chute["alt_m"]),
                               np.stack(cols, axis=1), priors)


def _band_fit(h, band, rows, pre):
    """The band's altitudes (sorted), its ln-density rows in that order, and every dispersed profile's ``rms`` fit
    to the estimate (row 0): ``(hb, Y, order, rms)``, shared by :func:`_select` and :func:`_select_below`."""
    hb = h[band]
    o = np.argsort(hb, kind="stable")
    hb, Y = hb[o], rows[:, band][:, o]
    order, rms = rank_members(hb, Y[0], lambda g: pre.members_ln_density(g))
    return hb, Y, order, rms


def _select(fit, h, pre, params):
    """The dispersed profile used outside the band (above it; below it too unless ``lower_constraint`` says
    otherwise: :func:`_select_below`), the pool the Monte Carlo rows draw from, and meta."""
    hb, Y, order, rms = fit
    P = max(1, int(params.best_fit_pool))
    method = params.best_fit
    info = {"best_fit_method": method}
    if method == "rms":
        pool = order[:P]
        info["best_fit_rms_ln_rho"] = float(rms[pool[0]])
        return int(pool[0]), pool, info
    # predictive: the reconstruction's error covariance from its own Monte Carlo rows, on 2 km bins of the band
    g, Yg, _ = ab.binned_profile(hb, Y, FEATURE_STEP_M)
    E = Yg[1:] - Yg[0]
    C = E.T @ E / E.shape[0]
    C = C + np.eye(g.size) * (1e-9 * np.trace(C) / g.size + 1e-12)
    F = pre.members_ln_density(g)
    below = np.arange(h.min(), hb[0], BELOW_STEP_M)
    above = np.arange(hb[-1] + ABOVE_STEP_M, h.max() + ABOVE_STEP_M, ABOVE_STEP_M)
    X = np.concatenate([pre.members_temperature(below),
                        pre.members_ln_density(above) - pre.members_ln_density(hb[-1:])], axis=1)
    groups = np.r_[np.zeros(below.size, int), np.ones(above.size, int)]
    x_hat, sd = ab.conditional_prediction(F, X, Yg[0], C)
    near, dist = ab.predictive_choice(order[:PREDICTIVE_CANDIDATES], X, x_hat, sd, groups)
    info.update({"best_fit_rms_ln_rho": float(rms[near[0]]), "predicted_surface_T_k": float(x_hat[0]),
                 "predicted_surface_T_sigma_k": float(sd[0]), "best_fit_distance": float(dist[0])})
    return int(near[0]), order[:P], info


def _select_below(fit, pre, params, chute):
    """``lower_constraint = "parachute"``: the dispersed profile used BELOW the band and its Monte Carlo pool,
    ranked by the parachute-phase shape's chi-square (:func:`_parachute_misfit`: ln k and the C_D Mach slope
    profiled out, the observation's error covariance) plus ``parachute_band_weight`` times the band's ``rms``
    ln-density residual squared over the reconstruction's Monte Carlo ln-density variance in the band (1: the band
    counted as ONE independent datum, its error being mostly a common offset and slow trend; 0: the parachute phase
    alone, the band entering below it only through the anchoring at its bottom). Above the band the ``best_fit``
    member is kept."""
    _, Y, _, rms = fit
    var_band = max(float(np.mean((Y[1:] - Y[0]) ** 2)) if Y.shape[0] > 1 else 0.0, 1e-8)
    Jc, beta = _parachute_misfit(chute, pre, params)
    J = params.parachute_band_weight * rms**2 / var_band + Jc
    pool = np.argsort(J, kind="stable")[: max(1, int(params.best_fit_pool))]
    b = int(pool[0])
    info = {"lower_constraint": "parachute", "best_fit_member_below": b,
            "best_fit_rms_ln_rho_below": float(rms[b]), "band_ln_rho_sigma": float(np.sqrt(var_band)),
            "parachute_band_weight": float(params.parachute_band_weight),
            "parachute_chi2": float(Jc[b]), "parachute_ln_k": float(beta[b, 0]),
            "parachute_bins": int(chute["alt_m"].size),
            "parachute_alt_m": [float(chute["alt_m"].min()), float(chute["alt_m"].max())],
            "parachute_ln_rho_sigma_median": float(np.median(chute["sigma"])),
            "parachute_observation": {"alt_m": [round(float(x), 2) for x in chute["alt_m"]],
                                      "ln_rho_plus_ln_k": [float(x) for x in chute["ln_rho"]],
                                      "ln_rho_sigma": [float(x) for x in chute["sigma"]]}}
    return b, pool, info


def _noise_rows(rng, t, band, rows, meta):
    """Unit-variance accelerometer-noise rows at the epochs ``t`` (zero outside the band).

    The accelerations are the zero-phase Butterworth low-pass copy (``lowpass_order``, ``lowpass_cutoff_hz``,
    ``lowpass_fs_hz`` in the input's meta) of white sensor noise, so the noise of neighbouring 20 Hz epochs is
    correlated (about 0.4 at 50 ms for 5 Hz, order 2): white noise on a uniform grid (half the epoch spacing)
    over the band's time span is
    filtered in the frequency domain with the filter's two-pass gain ``|H(f)|^2 = 1 / (1 + (f / fc)^(2 order))``,
    normalised to unit variance and interpolated to the epochs. Without that meta: independent per epoch."""
    out = np.zeros((rows, t.size))
    tb = t[band]
    order, fc = meta.get("lowpass_order"), meta.get("lowpass_cutoff_hz")
    if not order or not fc or tb.size < 2:
        out[:, band] = rng.standard_normal((rows, tb.size))
        return out
    dt = 0.5 * float(np.median(np.diff(tb)))  # regular epochs fall on the grid; Nyquist far above fc
    m = int(np.ceil((tb.max() - tb.min()) / dt)) + 2
    nfft = 1 << int(np.ceil(np.log2(2 * m)))  # zero-padded: no wrap-around correlation
    f = np.fft.rfftfreq(nfft, dt)
    gain = 1.0 / (1.0 + (f / float(fc)) ** (2 * int(order)))
    w = np.fft.irfft(np.fft.rfft(rng.standard_normal((rows, nfft)), axis=1) * gain[None, :], nfft, axis=1)[:, :m]
    w /= np.sqrt(np.sum(gain**2 * np.where((f > 0) & (f < f[-1]), 2.0, 1.0)) / nfft)  # unit variance
    grid = tb.min() + dt * np.arange(m)
    k = np.clip(np.searchsorted(grid, tb) - 1, 0, m - 2)
    u = (tb - grid[k]) / dt
    out[:, band] = w[:, k] * (1.0 - u) + w[:, k + 1] * u
    return out


def _wind_sigma(pre, h) -> np.ndarray:
    """1-sigma of a horizontal wind component over the dispersed profiles at ``h`` (mean of east and north)."""
    grid = np.linspace(np.min(h), np.max(h), 200)
    e, n = pre.members_wind(grid)
    return np.interp(h, grid, 0.5 * (np.std(e, axis=0) + np.std(n, axis=0)))


def _aero_fraction(params, mach) -> np.ndarray:
    """Fractional 1-sigma of C_A against Mach (``aero_sigma_mach`` / ``aero_sigma_fractions`` knots, else the
    constant ``aero_sigma_fraction``)."""
    knots_m = list(params.aero_sigma_mach or [])
    if knots_m:
        return np.interp(mach, knots_m, list(params.aero_sigma_fractions))
    return np.full(np.shape(mach), float(params.aero_sigma_fraction))
