"""The parachute drag-coefficient figures: Monte Carlo histograms, quasi-steady (Christian et al. Eq. 38, Fig. 16)
and with the deceleration term (Eq. 40, Fig. 18), with the published mean and 3-sigma (Tables 7 and 8) drawn
beside the run's; and the first-order variance shares of the inputs."""

from __future__ import annotations

import numpy as np

from .common import COLORS, FigureContext, title

__all__ = ["cd_histogram_figure", "sensitivity_figure", "CASE_COLUMNS"]

CASE_COLUMNS = {"quasi_steady": ("cd_quasi_steady", "quasi-steady, Eq. 38 (Christian Fig. 16)"),
                "with_deceleration": ("cd_with_deceleration", "with the deceleration term, Eq. 40 (Fig. 18)")}


def cd_histogram_figure(Figure, fc: FigureContext, samples, published=()):
    """``published``: dicts with ``case`` (a key of :data:`CASE_COLUMNS`), ``mean``, ``three_sigma``, ``source``."""
    fig = Figure(figsize=(13, 5), layout="constrained")
    axes = fig.subplots(1, 2)
    pub = {p["case"]: p for p in published}
    for ax, (case, (col, name)) in zip(axes, CASE_COLUMNS.items()):
        if col not in samples:
            ax.set_visible(False)
            continue
        x = samples[col].to_numpy(float)
        x = x[np.isfinite(x)]
        m, s = x.mean(), x.std(ddof=1)
        ax.hist(x, bins=40, density=True, color=COLORS["estimate"], alpha=0.6, histtype="stepfilled",
                label=f"this run, N = {x.size}")  # one outline, not 40 patches: the same bars, drawn cheaper
        ax.axvline(m, color=COLORS["estimate"], lw=1.5, label=f"mean {m:.4f}")
        ax.axvspan(m - 3 * s, m + 3 * s, color=COLORS["estimate"], alpha=0.10, label=f"+-3 sigma ({3 * s:.4f})")
        text = f"run: {m:.4f} +- {3 * s:.4f} (3 sigma)"
        if case in pub:
            p = pub[case]
            ax.axvline(p["mean"], color=COLORS["published"], lw=1.5, ls="--",
                       label=f"{p['source']}: {p['mean']:.4f}")
            for sign in (-1, 1):
                ax.axvline(p["mean"] + sign * p["three_sigma"], color=COLORS["published"], lw=0.9, ls=":",
                           label=f"{p['source']}: +-3 sigma ({p['three_sigma']:.4f})" if sign > 0 else None)
            text += f"\npublished: {p['mean']:.4f} +- {p['three_sigma']:.4f}; difference {m - p['mean']:+.4f}"
        ax.set_title(f"{name}\n{text}", fontsize=9)
        ax.set_xlabel("parachute drag coefficient C_D (1)")
        ax.set_ylabel("probability density (1)")
        ax.legend(fontsize=7, loc="upper right")
        ax.grid(alpha=0.3)
    title(fig, fc, "parachute drag coefficient, Monte Carlo at 1,000 m above ground")
    return fig


def sensitivity_figure(Figure, fc: FigureContext, sens):
    table = sens.pivot_table(index="input", columns="case", values="variance_share", aggfunc="sum").fillna(0.0)
    table = table.loc[table.max(axis=1).sort_values().index]
    fig = Figure(figsize=(9, 0.45 * len(table) + 2.5), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(table))
    width = 0.8 / max(len(table.columns), 1)
    r2 = (sens.attrs.get("meta", {}) or {}).get("r2", {})
    for i, case in enumerate(table.columns):
        vals = table[case].to_numpy()
        r2_text = f", linear-model R^2 {r2[case]:.3f}" if case in r2 else ""
        ax.barh(y + i * width, vals, height=width, label=str(case).replace("_", " ") + r2_text)
        for yi, v in zip(y + i * width, vals):
            ax.text(v, yi, f" {100 * v:.1f} %" if v > 0 else " fixed (no spread)", va="center", fontsize=7,
                    color="0.3")
    ax.set_yticks(y + 0.4 - width / 2, table.index)
    ax.set_xlabel("share of the C_D variance (1; first-order, linear model)")
    ax.set_ylabel("Monte Carlo input")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, axis="x")
    title(fig, fc, "parachute C_D: which inputs its uncertainty comes from")
    return fig
