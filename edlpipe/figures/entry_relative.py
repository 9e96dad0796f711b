"""Figures of an atmosphere-relative reconstruction (Karlgaard & Tynis Figures 11-15): the attitude against NED with
its uncertainty (Fig. 11), the flow angles from the inertial trajectory and from the acceleration ratios (Fig. 12),
Mach number, dynamic pressure and wind-relative speed (Fig. 13), density, pressure and temperature along the
trajectory (Fig. 14), and the as-flown profile against altitude compared with the pre-flight mean (Fig. 15). Every
panel has units, the events (dotted) and 3-sigma bands; the reconstructed band and the pre-flight part are told
apart."""

from __future__ import annotations

import numpy as np

from .common import COLORS, FigureContext, mark_events_altitude, mark_events_time, note, title

__all__ = ["attitude_figure", "flow_angles_figure", "relative_figure", "atmosphere_time_figure",
           "as_flown_figure"]

_ADB = "C1"
_POINTS = 1500  # rows drawn per line (the 20 Hz records are thinned: the same curves, a fraction of the raster work)


def _thin(df, points: int = _POINTS):
    """Every k-th row so that at most ``points`` remain (the last row kept)."""
    step = max(1, len(df) // points)
    if step == 1:
        return df
    idx = list(range(0, len(df), step))
    if idx[-1] != len(df) - 1:
        idx.append(len(df) - 1)
    return df.iloc[idx]


def _log_band(ax, y, s, x, vertical=False, color=COLORS["estimate"]):
    """3-sigma band of a positive quantity on a log axis: y exp(+-3 s / y) (symmetric in ln)."""
    f = np.exp(3.0 * s / y)
    if vertical:
        ax.fill_betweenx(x, y / f, y * f, color=color, alpha=0.22, lw=0, label="3-sigma")
    else:
        ax.fill_between(x, y / f, y * f, color=color, alpha=0.22, lw=0, label="3-sigma")


def _band(ax, t, y, s, color, label, k=3.0, lw=1.2, ls="-"):
    ax.plot(t, y, color=color, lw=lw, ls=ls, label=label)
    ax.fill_between(t, y - k * s, y + k * s, color=color, alpha=0.22, lw=0, label=f"{label} 3-sigma")


def _events_legend(ax, fc):
    mark_events_time(ax, fc.events, labels=True)


def attitude_figure(Figure, fc: FigureContext, traj):
    """Roll, pitch, yaw against NED (3-2-1) and the attitude 3-sigma (Karlgaard & Tynis Fig. 11)."""
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    traj = _thin(traj.sort_values("t_s"))
    t = traj["t_s"].to_numpy(float)
    for ax, col, sig, name in zip(axes[:3], ("roll_deg", "pitch_deg", "yaw_deg"),
                                  ("roll_sigma_deg", "pitch_sigma_deg", "yaw_sigma_deg"), ("roll", "pitch", "yaw")):
        ax.plot(t, traj[col], color=COLORS["estimate"], lw=1.0, label=f"{name} (best estimate)")
        ax.set_ylabel(f"{name} relative to NED (deg)")
        mark_events_time(ax, fc.events, labels=(name == "roll"))
        ax.legend(loc="lower left", fontsize=7)
    ax = axes[3]
    for col, name, color in (("attitude_sigma_deg", "total", "k"), ("att_north_sigma_deg", "about north", "C0"),
                             ("att_east_sigma_deg", "about east", "C2"), ("att_down_sigma_deg", "about down", "C3")):
        if col in traj:
            ax.plot(t, 3 * traj[col], color=color, lw=1.0, label=f"{name}")
    ax.set_ylabel("attitude uncertainty, 3-sigma (deg)")
    ax.legend(loc="upper right", fontsize=7)
    mark_events_time(ax, fc.events)
    for ax in axes:
        ax.set_xlabel("time from entry (s)")
        ax.grid(alpha=0.3)
    title(fig, fc, "body attitude relative to north-east-down and its uncertainty (Karlgaard & Tynis Fig. 11)")
    return fig


def flow_angles_figure(Figure, fc: FigureContext, rel, t_max_s=None):
    """alpha, beta, alpha_total from the inertial trajectory with the nominal winds ("IMU") and from the
    acceleration ratios ("ADB"), 3-sigma bands; and both alpha_total 3-sigma (Karlgaard & Tynis Fig. 12)."""
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    sel = np.ones(len(rel), bool) if t_max_s is None else (rel["t_s"] <= t_max_s).to_numpy()
    r = _thin(rel[sel].sort_values("t_s"), 2500)  # the ADB noise is part of the picture: a finer thinning
    t = r["t_s"].to_numpy(float)
    t_range = (float(t[0]), float(t[-1]))
    rows = (("alpha_deg", "alpha_sigma_deg", "alpha_adb_deg", "alpha_adb_sigma_deg", "angle of attack alpha (deg)"),
            ("beta_deg", "beta_sigma_deg", "beta_adb_deg", "beta_adb_sigma_deg", "sideslip beta (deg)"),
            ("alpha_total_deg", "alpha_total_sigma_deg", "alpha_total_adb_deg", "alpha_total_adb_sigma_deg",
             "total angle of attack (deg)"))
    for ax, (imu, imu_s, adb, adb_s, ylabel) in zip(axes[:3], rows):
        ax.plot(t, r[adb], color=_ADB, lw=0.6, alpha=0.8, label="ADB (acceleration ratios)")
        if adb_s in r:
            y, s = r[adb].to_numpy(float), r[adb_s].to_numpy(float)
            ax.fill_between(t, y - 3 * s, y + 3 * s, color=_ADB, alpha=0.18, lw=0, label="ADB 3-sigma")
        _band(ax, t, r[imu].to_numpy(float), r[imu_s].to_numpy(float), COLORS["estimate"],
              "IMU (trajectory, attitude, nominal winds)", lw=0.9)
        ax.set_ylabel(ylabel)
        lim = np.nanpercentile(np.abs(r[imu]), 99.5) * 1.6 + 1.0
        ax.set_ylim(-lim if "total" not in imu else 0.0, lim)
        mark_events_time(ax, fc.events, labels=(imu == "alpha_deg"), t_range=t_range)
        ax.legend(loc="lower left" if "total" not in imu else "upper right", fontsize=7)
    ax = axes[3]
    ax.semilogy(t, 3 * r["alpha_total_sigma_deg"], color=COLORS["estimate"], lw=1.0, label="IMU")
    ax.semilogy(t, 3 * r["alpha_total_adb_sigma_deg"], color=_ADB, lw=0.8, label="ADB")
    ax.set_ylabel("total angle of attack uncertainty, 3-sigma (deg)")
    ax.legend(loc="upper right", fontsize=7)
    mark_events_time(ax, fc.events, t_range=t_range)
    note(ax, "ADB: only while the capsule aerodynamics hold (to parachute deployment)")
    for ax in axes:
        ax.set_xlabel("time from entry (s)")
        ax.set_xlim(*t_range)
        ax.grid(alpha=0.3)
    title(fig, fc, "aerodynamic flow angles, inertial (IMU) and from the acceleration ratios (ADB) "
                   "(Karlgaard & Tynis Fig. 12)")
    return fig


def relative_figure(Figure, fc: FigureContext, rel):
    """Mach number, dynamic pressure and wind-relative speed with 3-sigma bands (Karlgaard & Tynis Fig. 13)."""
    fig = Figure(figsize=(12, 9.5), layout="constrained")
    axes = fig.subplots(3, 2, gridspec_kw={"width_ratios": (3, 2)})
    rel = _thin(rel.sort_values("t_s"))
    t = rel["t_s"].to_numpy(float)
    rows = (("mach", "mach_sigma", "Mach number (1)", 1.0, "1"),
            ("q_pa", "q_sigma_pa", "dynamic pressure (Pa)", 1.0, "Pa"),
            ("v_air_m_s", "v_air_sigma_m_s", "wind-relative speed (m/s)", 1.0, "m/s"))
    for i, (col, sig, ylabel, _, unit) in enumerate(rows):
        ax, sax = axes[i]
        y, s = rel[col].to_numpy(float), rel[sig].to_numpy(float)
        _band(ax, t, y, s, COLORS["estimate"], "reconstruction (second pass)")
        if col == "mach" and "mach_ambient" in rel:
            ax.plot(t, rel["mach_ambient"], color=COLORS["nominal"], lw=0.9, ls="--",
                    label="with the first pass's atmosphere")
        ax.set_ylabel(ylabel)
        mark_events_time(ax, fc.events, labels=(i == 0))
        ax.legend(loc="center right", fontsize=7)
        sax.plot(t, 3 * s, color=COLORS["estimate"], lw=1.0)
        sax.set_ylabel(f"3-sigma ({unit})")
        mark_events_time(sax, fc.events)
    for ax in axes.ravel():
        ax.set_xlabel("time from entry (s)")
        ax.grid(alpha=0.3)
    title(fig, fc, "atmosphere-relative trajectory: Mach number, dynamic pressure, wind-relative speed "
                   "(Karlgaard & Tynis Fig. 13)")
    return fig


def atmosphere_time_figure(Figure, fc: FigureContext, atmos):
    """Density, pressure, temperature along the trajectory with 3-sigma bands; the pre-flight part marked
    (Karlgaard & Tynis Fig. 14)."""
    fig = Figure(figsize=(12, 9.5), layout="constrained")
    axes = fig.subplots(3, 2, gridspec_kw={"width_ratios": (3, 2)})
    atmos = _thin(atmos.sort_values("t_s"))
    t = atmos["t_s"].to_numpy(float)
    pre = (atmos["source"] != "reconstructed").to_numpy()
    rows = (("rho_kg_m3", "rho_sigma_kg_m3", "density (kg/m^3)", True),
            ("p_pa", "p_sigma_pa", "pressure (Pa)", True), ("T_k", "T_sigma_k", "temperature (K)", False))
    for i, (col, sig, ylabel, log) in enumerate(rows):
        ax, sax = axes[i]
        y, s = atmos[col].to_numpy(float), atmos[sig].to_numpy(float)
        if log:
            _log_band(ax, y, s, t)
        else:
            ax.fill_between(t, y - 3 * s, y + 3 * s, color=COLORS["estimate"], alpha=0.22, lw=0, label="3-sigma")
        ax.plot(t, np.where(pre, np.nan, y), color=COLORS["estimate"], lw=1.3, label="reconstructed (accelerations)")
        ax.plot(t, np.where(pre, y, np.nan), color=COLORS["modelled"], lw=1.3, ls="--",
                label="best-fit pre-flight profile")
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        mark_events_time(ax, fc.events, labels=(i == 0))
        ax.legend(loc="lower right" if log else "upper left", fontsize=7)
        sax.plot(t, 300.0 * s / y if log else 3 * s, color=COLORS["estimate"], lw=1.0)
        sax.set_ylabel("3-sigma (% of the value)" if log else "3-sigma (K)")
        if log:
            sax.set_yscale("log")
        mark_events_time(sax, fc.events)
    for ax in axes.ravel():
        ax.set_xlabel("time from entry (s)")
        ax.grid(alpha=0.3)
    title(fig, fc, "atmosphere along the trajectory (Karlgaard & Tynis Fig. 14)")
    return fig


def as_flown_figure(Figure, fc: FigureContext, atmos, preflight=None, band_m=None):
    """The as-flown profile against areodetic altitude: density, pressure, temperature with 3-sigma bands, and
    density and pressure in percent of the pre-flight mean (Karlgaard & Tynis Fig. 15)."""
    fig = Figure(figsize=(13, 9.5), layout="constrained")
    axes = fig.subplots(2, 3)
    a = _thin(atmos.sort_values("t_s"))
    h = a["alt_m"].to_numpy(float) * 1e-3
    pre = (a["source"] != "reconstructed").to_numpy()
    mean = None
    if preflight is not None:
        hm = a["alt_m"].to_numpy(float)
        mean = {"rho_kg_m3": np.asarray(preflight.density(hm), float),
                "p_pa": np.asarray(preflight.pressure(hm), float) if hasattr(preflight, "pressure") else None,
                "T_k": np.asarray(preflight.temperature(hm), float)}
    rows = (("rho_kg_m3", "rho_sigma_kg_m3", "density (kg/m^3)", True),
            ("p_pa", "p_sigma_pa", "pressure (Pa)", True), ("T_k", "T_sigma_k", "temperature (K)", False))
    for j, (col, sig, label, log) in enumerate(rows):
        ax, dax = axes[0, j], axes[1, j]
        y, s = a[col].to_numpy(float), a[sig].to_numpy(float)
        if log:
            _log_band(ax, y, s, h, vertical=True)
        else:
            ax.fill_betweenx(h, y - 3 * s, y + 3 * s, color=COLORS["estimate"], alpha=0.22, lw=0, label="3-sigma")
        ax.plot(np.where(pre, np.nan, y), h, color=COLORS["estimate"], lw=1.3, label="reconstructed")
        ax.plot(np.where(pre, y, np.nan), h, color=COLORS["modelled"], lw=1.3, ls="--", label="best-fit pre-flight")
        if mean is not None and mean[col] is not None:
            ax.plot(mean[col], h, color=COLORS["nominal"], lw=0.9, ls=":", label="pre-flight mean")
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        if mean is not None and mean[col] is not None:
            if log:
                d, ds = 100.0 * (y / mean[col] - 1.0), 100.0 * s / mean[col]
                dax.set_xlabel(f"{label.split(' (')[0]} vs the pre-flight mean (%)")
            else:
                d, ds = y - mean[col], s
                dax.set_xlabel("T minus the pre-flight mean (K)")
            dax.fill_betweenx(h, d - 3 * ds, d + 3 * ds, color=COLORS["estimate"], alpha=0.22, lw=0,
                              label="3-sigma")
            dax.plot(np.where(pre, np.nan, d), h, color=COLORS["estimate"], lw=1.2, label="reconstructed")
            dax.plot(np.where(pre, d, np.nan), h, color=COLORS["modelled"], lw=1.2, ls="--",
                     label="best-fit pre-flight")
            dax.axvline(0.0, color=COLORS["nominal"], lw=0.8, ls=":")
            obs = (atmos.attrs.get("meta") or {}).get("parachute_observation")
            if col == "rho_kg_m3" and obs and preflight is not None:  # lower_constraint = "parachute"
                ho = np.asarray(obs["alt_m"], float)
                o = np.argsort(a["alt_m"].to_numpy(float))
                ln_out = np.interp(ho, a["alt_m"].to_numpy(float)[o], np.log(y[o]))
                ln_o = np.asarray(obs["ln_rho_plus_ln_k"], float)
                ln_o = ln_o - np.mean(ln_o - ln_out)  # its level is unknown (ln k): matched to the profile's
                dax.plot(100.0 * (np.exp(ln_o) / np.asarray(preflight.density(ho), float) - 1.0), ho * 1e-3, ".",
                         ms=3, color="C1", label="parachute-phase shape (level matched)")
                dax.legend(loc="upper right", fontsize=7)
            lim = np.nanpercentile(np.abs(d), 99) * 1.3 + (2.0 if log else 1.0)
            dax.set_xlim(-lim, lim)
        else:
            note(dax, "no pre-flight model wired")
        for x in (ax, dax):
            x.set_ylabel("areodetic altitude (km)")
            x.grid(alpha=0.3)
            if band_m is not None:
                for edge in band_m:
                    x.axhline(edge * 1e-3, color="C3", lw=0.8, ls="-.")
        mark_events_altitude(ax, fc.events, a, labels=(j == 2))
        ax.legend(loc="lower left", fontsize=7)
    if band_m is not None:
        note(axes[1, 0], f"dash-dot: the reconstructed band {band_m[1] / 1e3:.1f}-{band_m[0] / 1e3:.1f} km "
                         "(best-fit pre-flight profile outside)")
    title(fig, fc, "as-flown atmosphere, entry to landing, and its difference from the pre-flight mean "
                   "(Karlgaard & Tynis Figs. 14-15)")
    return fig
