"""Every issue-12 number (Phoenix atmosphere-relative reconstruction, blending, second pass) against the simulator's
truth: density, pressure and temperature errors and 3-sigma coverage per altitude band, surface temperature, Mach
and dynamic pressure at parachute deployment, Table 6 published / truth / reconstructed, first pass against second.

    python scripts/phoenix_atmosphere_numbers.py                 # the shipped flight (default seed)
    python scripts/phoenix_atmosphere_numbers.py --true-winds    # ... with the simulator's winds as the winds model
    python scripts/phoenix_atmosphere_numbers.py --ca-bias 0.03  # a flight simulated with C_A 3 % above nominal
    python scripts/phoenix_atmosphere_numbers.py --seeds 1 2     # other seeds (initial state drawn from the prior)
    python scripts/phoenix_atmosphere_numbers.py --weather 1 2   # other true atmospheres (phoenix_truth seeds)
    python scripts/phoenix_atmosphere_numbers.py --summary --weather 1 2 3   # + the shipped flight, one line each
    python scripts/phoenix_atmosphere_numbers.py --best-fit predictive ...    # the ranking of the dispersed profiles
    python scripts/phoenix_atmosphere_numbers.py --lower-constraint none ...  # without the parachute-phase shape
    python scripts/phoenix_atmosphere_numbers.py --chute-cd-scale 1.1 ...     # the simulator's parachute C_D x 1.1

``--summary`` prints one line per flight (the shipped one first: its truth is phoenix_truth with the default seed)
instead of the full tables: surface-temperature error and 1-sigma, the density's max / rms error in 86.6-14.4 km,
the lowest 3-sigma coverage of rho, p and T over every band, the T max error in 60-14.4 km, and whether the
parachute-deployment Mach and q are inside their 3-sigma.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pandas as pd

from edlpipe.overrides import parse_override
from edlpipe.runner import Session
from edlpipe_phoenix import study
from edlpipe_phoenix.constants import TABLE6

REPO = Path(__file__).resolve().parents[1]
PHOENIX = REPO / "pipelines" / "phoenix.toml"
SIMULATE = REPO / "pipelines" / "phoenix_simulate.toml"
SHIPPED = REPO / "data" / "phoenix" / "simulated"
TRUE_WINDS = ['stages.atmosphere_first_pass.winds={ name = "phoenix_truth" }',
              'stages.atmosphere.winds={ name = "phoenix_truth" }']


def true_winds(weather=None):
    """Overrides: the simulator's winds (of the true atmosphere with seed ``weather``; None: the shipped one's)."""
    if weather is None:
        return list(TRUE_WINDS)
    return [f'stages.{s}.winds={{ name = "phoenix_truth", seed = {int(weather)} }}'
            for s in ("atmosphere_first_pass", "atmosphere")]


def report(label, session, truth, truth_events=None):
    for ds in ("atmosphere_first_pass", "atmosphere"):
        ev = study.evaluate_atmosphere(session, truth, ds)
        c = ev["chute"]
        print(f"\n== {label}: {ds} (best-fit member {ev['meta']['best_fit_member']}, rms ln rho "
              f"{ev['meta']['best_fit_rms_ln_rho']:.4f})")
        print(ev["bands"].to_string(index=False, float_format=lambda x: f"{x:.4g}"))
        print(f"surface T {ev['surface_T_k']:.2f} K, truth {ev['surface_T_true_k']:.2f} K, error "
              f"{ev['surface_T_k'] - ev['surface_T_true_k']:+.2f} K, 1-sigma {ev['surface_T_sigma_k']:.2f} K")
        print(f"parachute deployment: Mach {c['mach']:.3f} +- {3 * c['mach_sigma']:.3f} (3-sigma), truth "
              f"{c['mach_true']:.3f}; q {c['q_pa']:.1f} +- {3 * c['q_sigma_pa']:.1f} Pa, truth {c['q_true_pa']:.1f} Pa;"
              f" Mach / q inside 3-sigma over the flight {100 * ev['mach_inside_3sigma']:.2f} / "
              f"{100 * ev['q_inside_3sigma']:.2f} %")
    if truth_events is not None:
        events = session.load_dataset("events").set_index("event")
        te = truth_events.set_index("event")
        rows = []
        for name, t, mach, q, v, alt, fpa, alpha in TABLE6:
            r, tr = events.loc[name], te.loc[name]
            rows.append({"event": name, "t pub": t, "t truth": tr.t_s, "t rec": r.t_s, "Mach pub": mach,
                         "Mach truth": tr.mach, "Mach rec": r.mach, "Mach 3s": 3 * r.mach_sigma, "q pub": q,
                         "q truth": tr.q_pa, "q rec": r.q_pa, "q 3s": 3 * r.q_sigma_pa, "alt pub": alt,
                         "alt truth": tr.alt_m / 1e3, "alt rec": r.alt_m / 1e3, "alpha pub": alpha,
                         "alpha truth": tr.alpha_total_deg, "alpha rec": r.alpha_total_deg,
                         "alpha 3s": 3 * r.alpha_total_sigma_deg})
        print("\nTable 6 (pub = Karlgaard & Tynis, truth = simulator, rec = reconstruction, 3s = its 3-sigma):")
        print(pd.DataFrame(rows).to_string(index=False, float_format=lambda x: f"{x:.2f}"))


def summary_line(label, session, truth):
    ev = study.evaluate_atmosphere(session, truth, "atmosphere")
    b = ev["bands"].set_index("band")
    cover = min(float(b[c].min()) for c in ("rho_inside_3sigma", "p_inside_3sigma", "T_inside_3sigma"))
    band = b.loc["86.6-14.4 km"]
    dT = ev["surface_T_k"] - ev["surface_T_true_k"]
    c = ev["chute"]
    chute_ok = (abs(c["mach"] - c["mach_true"]) <= 3 * c["mach_sigma"]
                and abs(c["q_pa"] - c["q_true_pa"]) <= 3 * c["q_sigma_pa"])
    return {"flight": label, "surface T err K": dT, "surface T 1s K": ev["surface_T_sigma_k"],
            "T truth K": ev["surface_T_true_k"], "rho max % (band)": 100 * band["rho_max_rel_err"],
            "rho rms % (band)": 100 * band["rho_rms_rel_err"],
            "T max K 60-14.4": float(b.loc["60-14.4 km", "T_max_abs_err_k"]),
            "min 3s coverage %": 100 * cover, "chute Mach, q in 3s": "yes" if chute_ok else "NO",
            "best member": ev["meta"]["best_fit_member"],
            "member below": ev["meta"].get("best_fit_member_below", ev["meta"]["best_fit_member"])}


def print_summary(rows):
    df = pd.DataFrame(rows)
    print(df.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    e = df["surface T err K"].abs()
    print(f"surface T: |error| <= 5 K in {int((e <= 5).sum())} of {len(df)} flights; max {e.max():.2f} K, rms "
          f"{(df['surface T err K'] ** 2).mean() ** 0.5:.2f} K, mean {df['surface T err K'].mean():+.2f} K; density "
          f"max error in the band <= 2 % in {int((df['rho max % (band)'] <= 2).sum())} of {len(df)}; lowest 3-sigma "
          f"coverage {df['min 3s coverage %'].min():.2f} %; parachute Mach and q inside 3-sigma in "
          f"{int((df['chute Mach, q in 3s'] == 'yes').sum())} of {len(df)}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--true-winds", action="store_true")
    ap.add_argument("--ca-bias", type=float, default=None)
    ap.add_argument("--seeds", type=int, nargs="*", default=[])
    ap.add_argument("--weather", type=int, nargs="*", default=[],
                    help="phoenix_truth seeds: other weather (temperature, pressure, winds) of the true atmosphere")
    ap.add_argument("--best-fit", choices=("rms", "predictive"), default=None,
                    help="stages' best_fit (the ranking of the dispersed profiles; default: the pipeline's)")
    ap.add_argument("--lower-constraint", choices=("none", "parachute"), default=None,
                    help="stages' lower_constraint (what else scores the profile below the band; default: the "
                         "pipeline's)")
    ap.add_argument("--chute-cd-scale", type=float, default=None,
                    help="simulate every flight (also the 'shipped' one) with the parachute drag coefficient scaled")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="another override of pipelines/phoenix.toml for every reconstruction (repeatable), e.g. "
                         "stages.atmosphere.parachute_vertical_wind_sigma_m_s=0.0")
    ap.add_argument("--summary", action="store_true", help="one line per flight (shipped + --weather)")
    ap.add_argument("--work", type=Path, default=None)
    a = ap.parse_args(argv)
    work = a.work or Path(tempfile.mkdtemp(prefix="phoenix-atmosphere-"))
    fit = [f"stages.{s}.best_fit={a.best_fit}" for s in ("atmosphere_first_pass", "atmosphere")] if a.best_fit else []
    lower = a.lower_constraint or ("none" if a.best_fit == "predictive" else None)  # 'parachute' needs 'rms'
    if lower:
        fit += [f"stages.{s}.lower_constraint={lower}" for s in ("atmosphere_first_pass", "atmosphere")]
    chute_sim = ([f'stages.simulate.vehicle={{ name = "phoenix", parachute_cd_scale = {a.chute_cd_scale!r} }}']
                 if a.chute_cd_scale is not None else [])
    fit += list(a.sets)
    extra = (true_winds() if a.true_winds else []) + fit

    def weather_extra(w):  # the true winds of THAT weather
        return (true_winds(w) if a.true_winds else []) + fit
    if a.summary:
        if chute_sim:  # the shipped weather flown again with the scaled parachute
            flight = study.simulate_flight(SIMULATE, work / "shipped_sim", work / "shipped_simcache", 20080525,
                                           initial_state="target_landing", extra=chute_sim)
            sets = [f"stages.imu.source={flight.imu_file}", f"stages.radar.source={flight.radar_file}",
                    *study.fix_overrides(flight, fix_error=False), *extra]
            shipped = Session(PHOENIX, work / "shipped", overrides=[parse_override(s) for s in sets])
            shipped.run(until="events")
            rows = [summary_line("shipped weather", shipped, flight.truth)]
        else:
            shipped = Session(PHOENIX, work / "shipped", overrides=[parse_override(s) for s in extra])
            shipped.run(until="events")
            rows = [summary_line("shipped", shipped, pd.read_csv(SHIPPED / "truth.csv.gz", keep_default_na=False,
                                                                na_values={"event": []}))]
        for w in a.weather:
            sim = [f'stages.simulate.atmosphere={{ name = "phoenix_truth", seed = {w} }}', *chute_sim]
            flight = study.simulate_flight(SIMULATE, work / f"weather{w}", work / f"weather{w}_sim", 20080525,
                                           initial_state="target_landing", extra=sim)
            sets = [f"stages.imu.source={flight.imu_file}", f"stages.radar.source={flight.radar_file}",
                    *study.fix_overrides(flight, fix_error=False), *weather_extra(w)]
            session = Session(PHOENIX, work / f"weather{w}_rec", overrides=[parse_override(s) for s in sets])
            session.run(until="events")
            rows.append(summary_line(f"weather {w}", session, flight.truth))
        print_summary(rows)
        return
    if a.ca_bias is None and not a.seeds and not a.weather:
        truth = pd.read_csv(SHIPPED / "truth.csv.gz", keep_default_na=False, na_values={"event": []})
        session = Session(PHOENIX, work / "shipped", overrides=[parse_override(s) for s in extra])
        session.run()
        report("shipped flight" + (" (true winds)" if a.true_winds else ""), session, truth,
               pd.read_csv(SHIPPED / "truth_events.csv"))
    if a.ca_bias is not None:
        flight = study.simulate_flight(SIMULATE, work / "ca_bias", work / "ca_bias_sim", 20080525,
                                       initial_state="target_landing",
                                       extra=[f"stages.simulate.ca_bias={a.ca_bias}"])
        session = study.reconstruct(PHOENIX, flight, work / "ca_bias_rec", fix_error=False, extra=extra)
        report(f"ca_bias = {a.ca_bias:+g}", session, flight.truth)
    for w in a.weather:
        sim = [f'stages.simulate.atmosphere={{ name = "phoenix_truth", seed = {w} }}', *chute_sim]
        flight = study.simulate_flight(SIMULATE, work / f"weather{w}", work / f"weather{w}_sim", 20080525,
                                       initial_state="target_landing", extra=sim)
        session = study.reconstruct(PHOENIX, flight, work / f"weather{w}_rec", fix_error=False, extra=weather_extra(w))
        report(f"weather (phoenix_truth seed) {w}", session, flight.truth)
    for seed in a.seeds:
        flight = study.simulate_flight(SIMULATE, work / f"seed{seed}", work / f"seed{seed}_sim", seed)
        session = study.reconstruct(PHOENIX, flight, work / f"seed{seed}_rec", extra=extra)
        report(f"seed {seed}", session, flight.truth)


if __name__ == "__main__":
    main()
