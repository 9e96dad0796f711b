"""The innovations figure: each measurement component's innovation divided by its predicted sigma against time (a
consistent filter keeps 99.7 % inside +-3) and, beside it, their histogram against the standard normal density."""

from __future__ import annotations

import numpy as np

from .common import FigureContext, fixed_layout, mark_events_time, title

__all__ = ["innovation_figure", "normalised_innovations"]


def normalised_innovations(inn) -> dict:
    """(measurement, component) -> (t_s, innovation / innovation_sigma) arrays."""
    out = {}
    for (meas, comp), g in inn.groupby(["measurement", "component"], sort=True):
        s = g["innovation_sigma"].to_numpy(float)
        with np.errstate(divide="ignore", invalid="ignore"):
            nu = g["innovation"].to_numpy(float) / s
        out[(meas, comp)] = (g["t_s"].to_numpy(float), nu)
    return out


def innovation_figure(Figure, fc: FigureContext, inn):
    groups = normalised_innovations(inn)
    n = max(len(groups), 1)
    fig = Figure(figsize=(13, 2.8 * n + 1.0))
    axes = fig.subplots(n, 2, squeeze=False, gridspec_kw={"width_ratios": (4, 1)})
    fixed_layout(fig, axes, left=0.8, right=0.15, top=0.85, bottom=0.5, wspace=0.4, hspace=0.75)
    grid = np.linspace(-5, 5, 201)
    pdf = np.exp(-0.5 * grid ** 2) / np.sqrt(2 * np.pi)
    for i, ((meas, comp), (t, nu)) in enumerate(groups.items()):
        ax, hax = axes[i]
        ok = np.isfinite(nu)
        inside = float(np.mean(np.abs(nu[ok]) <= 3.0)) if ok.any() else float("nan")
        rms = float(np.sqrt(np.mean(nu[ok] ** 2))) if ok.any() else float("nan")
        ax.plot(t[ok], nu[ok], ".", ms=2.0 if ok.sum() > 200 else 5.0, color="C0", label="innovation / sigma")
        for k, ls, color in ((1, "-", "0.5"), (3, "--", "C3")):
            ax.axhline(k, color=color, lw=0.9, ls=ls, label=f"+-{k}")
            ax.axhline(-k, color=color, lw=0.9, ls=ls)
        lim = max(4.0, min(float(np.nanpercentile(np.abs(nu[ok]), 99.9)) * 1.2, 50.0)) if ok.any() else 4.0
        ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"{comp}\ninnovation / sigma (1)", fontsize=9)
        ax.set_title(f"{meas}: {comp}  |  N = {int(ok.sum())}, {100 * inside:.1f} % inside 3 sigma, rms {rms:.2f} "
                     "(1 for a consistent filter)", fontsize=9, loc="left")
        if t.size:
            pad = max(2.0, 0.02 * (t.max() - t.min()))
            ax.set_xlim(t.min() - pad, t.max() + pad)
            mark_events_time(ax, fc.events, labels=True, t_range=(t.min() - pad, t.max() + pad))
        nbins = int(np.clip(2 * np.sqrt(max(ok.sum(), 1)), 8, 41))
        # one filled outline ("stepfilled") instead of a patch per bin: the same bars, a third of the drawing cost
        hax.hist(np.clip(nu[ok], -lim, lim), bins=np.linspace(-lim, lim, nbins), density=True, color="C0", alpha=0.7,
                 orientation="horizontal", histtype="stepfilled", label="innovations")
        hax.plot(pdf, grid, color="C3", lw=1.0, label="N(0, 1)")
        hax.set_ylim(-lim, lim)
        hax.set_xlabel("probability density (1)", fontsize=8)
        ax.grid(alpha=0.3)
        hax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="lower right", ncol=3)  # below -3: the top carries the event labels
    axes[0, 1].legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time from entry (s)")
    title(fig, fc, "filter innovations normalised by their predicted 1-sigma")
    return fig
