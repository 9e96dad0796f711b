"""How well can ANY ranking of the pre-flight profiles give the surface temperature? The ensemble's own answer.

Issue 12 asks for the surface temperature within 5 K, where the profile below 14.4 km is a dispersed pre-flight
profile chosen by its fit to the reconstructed density in 86.6-14.4 km. This script measures what the pre-flight
model's own statistics allow, independently of the simulator's truth: pseudo-truths are drawn from the same model
with another seed (the climatology then is exactly right), each "reconstructed" in the band as its own ln density
plus one Monte Carlo error row of the shipped flight's reconstruction (C_A bias, accelerometer bias and noise, speed
and wind errors: the rows the stage ranks with), then ranked by every ``best_fit`` method of the
``reconstruct_atmosphere`` stage. The chosen member's surface temperature (with the anchoring's temperature offset
at the band bottom, decaying with the density ratio) is compared with the pseudo-truth's. Also printed: the error of
the ensemble's conditional mean itself, and the prior spread.

``parachute`` (``lower_constraint = "parachute"``, ``best_fit = "rms"``): the pseudo-truth's own ln density at the
shipped flight's parachute-phase altitude bins, plus ln k (k drawn from 1 +- 10 %), a C_D Mach-slope error drawn
from the stage's ``parachute_cd_mach_slope_sigma`` and noise drawn from the observation's own error covariance;
scored with ``parachute_band_weight`` 1 (``parachute``) and 0 (``parachute alone``); with the stage's
``parachute_blend = "temperature"`` the surface temperature is the chosen member's own.

    python scripts/phoenix_blend_selftest.py [--n 300] [--seed 99] [--work DIR]      # ~1-2 min
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from edlpipe.adapters import atmosphere_relative as ar
from edlpipe.overrides import parse_override
from edlpipe.runner import Params, Session
from edlpipe.testing import FakeContext
from edlpipe_phoenix.preflight import phoenix_preflight

REPO = Path(__file__).resolve().parents[1]
PHOENIX = REPO / "pipelines" / "phoenix.toml"
METHODS = ("rms", "predictive", "parachute", "parachute alone")


def capture_rows(session):
    """Run the first atmosphere pass's function on the cached inputs and capture what it ranks the members with."""
    node = next(n for n in session.pipeline.nodes if n.id == "atmosphere_first_pass")
    inputs = {slot: session.load_dataset(ds) for slot, ds in node.inputs.items()}
    params = Params(session._build_params(node))
    seen = {}
    band_fit, select, select_below = ar._band_fit, ar._select, ar._select_below

    def spy_fit(h, band, rows, pre):
        seen.update(h=h, band=band, rows=rows.copy(), pre=pre)
        return band_fit(h, band, rows, pre)

    def spy(fit, h, pre, p):
        seen.update(params=p)
        return select(fit, h, pre, p)

    def spy_below(fit, pre, p, chute):
        seen.update(chute=chute)
        return select_below(fit, pre, p, chute)

    ar._band_fit, ar._select, ar._select_below = spy_fit, spy, spy_below
    try:
        ar.run_atmosphere_relative(inputs, params, FakeContext())
    finally:
        ar._band_fit, ar._select, ar._select_below = band_fit, select, select_below
    return seen


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=300, help="pseudo-truths")
    ap.add_argument("--seed", type=int, default=99, help="seed of the pseudo-truths (the model's own is 2007)")
    ap.add_argument("--work", type=Path, default=None)
    a = ap.parse_args(argv)
    work = a.work or Path(tempfile.mkdtemp(prefix="phoenix-selftest-"))
    session = Session(PHOENIX, work / "shipped", overrides=[parse_override(
        "stages.atmosphere_first_pass.lower_constraint=parachute")])
    session.run(until="atmosphere_first_pass")
    c = capture_rows(session)
    h, band, rows, pre, params, chute = c["h"], c["band"], c["rows"], c["pre"], c["params"], c.get("chute")
    E = rows[1:, band] - rows[0, band]
    hb = h[band]
    truths = phoenix_preflight(seed=a.seed, n_profiles=a.n)
    rng = np.random.default_rng(0)
    rng_c = np.random.default_rng(1)  # the parachute observation's draws (the band rows' stream as before)
    surf, bot = float(h.min()), float(hb.min())
    err = {m: [] for m in METHODS}
    cond = []
    for k in range(a.n):
        y = truths.members_ln_density(hb, [k])[0]
        Y = np.vstack([y + E[rng.integers(0, E.shape[0])], E])
        Y[1:] += Y[0]  # the error rows about this realisation
        R = np.full((Y.shape[0], h.size), np.nan)
        R[:, band] = Y
        T_s, T_b = truths.members_temperature([surf, bot], [k])[0]
        ck = None
        if chute is not None:
            mach = chute["mach"]
            ln_k, slope = np.log(1.0 + 0.1 * rng_c.standard_normal()), rng_c.standard_normal()
            ck = {**chute, "ln_rho": truths.members_ln_density(chute["alt_m"], [k])[0] + ln_k
                  + params.parachute_cd_mach_slope_sigma * slope * (mach - mach.mean())
                  + np.linalg.cholesky(chute["cov"]) @ rng_c.standard_normal(mach.size)}
        fit = ar._band_fit(h, band, R, pre)  # the band's rms ranking, shared by every method
        for m in METHODS:
            if m.startswith("parachute"):
                w = 0.0 if m.endswith("alone") else 1.0
                best, _, info = ar._select_below(fit, pre, Params({**dict(params), "parachute_band_weight": w}), ck)
            else:
                best, _, info = ar._select(fit, h, pre, Params({**dict(params), "best_fit": m,
                                                           "lower_constraint": "none"}))
            Tm_s, Tm_b = pre.members_temperature([surf, bot], [best])[0]
            ln_b, ln_s = pre.members_ln_density([bot, surf], [best])[0]
            if m.startswith("parachute") and params.parachute_blend == "temperature":
                err[m].append(Tm_s - T_s)  # the member's own temperature below the parachute data's top
            else:
                err[m].append(Tm_s + (T_b - Tm_b) * np.exp(ln_b - ln_s) - T_s)
            if m == "predictive":
                cond.append(info["predicted_surface_T_k"] - T_s)
    print(f"{a.n} pseudo-truths from phoenix_preflight(seed={a.seed}); surface at {surf / 1e3:.2f} km; errors of the "
          "chosen member's surface temperature:")
    for m, e in [*err.items(), ("conditional mean (not a member)", cond)]:
        e = np.asarray(e)
        print(f"  {m:>32}: mean {e.mean():+.2f} K, sd {e.std():.2f} K, |error| <= 5 K for "
              f"{100 * np.mean(np.abs(e) <= 5):.0f} %")
    print(f"  prior spread of the members' surface temperature: {pre.members_temperature([surf]).std():.2f} K")


if __name__ == "__main__":
    main()
