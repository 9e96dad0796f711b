"""The Phoenix atmosphere-relative reconstruction, blending and second pass (pipelines/phoenix.toml, stages
``atmosphere_first_pass`` and ``atmosphere``: Karlgaard & Tynis 4, 5.2-5.3) against the simulator's truth.

Normal suite (the shipped flight, default seed):
- the ``atmosphere`` dataset has exactly the issue's columns, entry to landing, ``source`` reconstructed /
  preflight_best_fit; the ``events`` table has every Table 6 row with Mach, q and alpha filled;
- truth inside the reported 3-sigma for density, pressure, temperature, Mach and q (fraction of the 20 Hz rows);
- density within 2 % of truth between 86.6 and 14.4 km when the winds are known (the simulator's winds as the
  ``winds`` model): the method's own accuracy; with the pre-flight nominal winds the along-track wind error limits
  it near the bottom of the band (the figure is printed, and inside 3-sigma);
- temperature within 5 K between 60 and 14.4 km; the surface temperature within 5 K and inside its 3-sigma (the
  parachute-phase lower constraint; its shape observation against the truth); Mach and q at
  parachute deployment within 3-sigma of truth; Table 6 printed (published, truth, reconstructed).

Slow: weathers 1-3 with the parachute's C_D 10 % above its table (ln k recovered, coverage); a flight with
simulate_entry ``ca_bias = +0.03`` (truth inside 3-sigma of the density in the band), another
weather (phoenix_truth seed 3), and seeds 1-2 (entry state and instrument errors; the same weather). ``scripts/phoenix_atmosphere_numbers.py`` prints every figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from edlpipe.overrides import parse_override
from edlpipe.runner import Session
from edlpipe_phoenix import study
from edlpipe_phoenix.constants import TABLE6

REPO = Path(__file__).resolve().parents[2]
PHOENIX = REPO / "pipelines" / "phoenix.toml"
SIMULATE = REPO / "pipelines" / "phoenix_simulate.toml"
SHIPPED = REPO / "data" / "phoenix" / "simulated"
ATMOSPHERE_COLUMNS = ["t_s", "alt_m", "rho_kg_m3", "p_pa", "T_k", "rho_sigma_kg_m3", "p_sigma_pa", "T_sigma_k",
                      "mach", "q_pa", "alpha_total_deg", "source"]  # issue 12, "Outputs"
TRUE_WINDS = ['stages.atmosphere_first_pass.winds={ name = "phoenix_truth" }',
              'stages.atmosphere.winds={ name = "phoenix_truth" }']


def _truth():
    return pd.read_csv(SHIPPED / "truth.csv.gz", keep_default_na=False, na_values={"event": []})


def _print(label, ev):
    b = ev["bands"]
    print(f"\n{label}:\n" + b.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    c = ev["chute"]
    print(f"surface T {ev['surface_T_k']:.2f} K (truth {ev['surface_T_true_k']:.2f}, 1-sigma "
          f"{ev['surface_T_sigma_k']:.2f}); parachute Mach {c['mach']:.3f} +- {3 * c['mach_sigma']:.3f} (3s; truth "
          f"{c['mach_true']:.3f}), q {c['q_pa']:.1f} +- {3 * c['q_sigma_pa']:.1f} Pa (truth {c['q_true_pa']:.1f}); "
          f"Mach / q inside 3-sigma {100 * ev['mach_inside_3sigma']:.1f} / {100 * ev['q_inside_3sigma']:.1f} %")
    return b.set_index("band")


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    cache = tmp_path_factory.mktemp("phoenix-atmosphere") / "cache"
    session = Session(PHOENIX, cache)
    session.run()
    return session, _truth(), cache


@pytest.fixture(scope="module")
def shipped_true_winds(shipped):
    _, truth, cache = shipped
    session = Session(PHOENIX, cache, overrides=[parse_override(s) for s in TRUE_WINDS])
    session.run()  # only the two atmosphere stages and events recompute
    return session, truth


def test_atmosphere_has_the_interface_columns_entry_to_landing_and_events_are_complete(shipped):
    session, truth, _ = shipped
    atmos = session.load_dataset("atmosphere")
    assert list(atmos.columns) == ATMOSPHERE_COLUMNS
    assert set(atmos["source"]) == {"reconstructed", "preflight_best_fit"}
    traj = session.load_dataset("trajectory")
    assert atmos["t_s"].min() == traj["t_s"].min() and atmos["t_s"].max() == traj["t_s"].max()
    rec = atmos[atmos["source"] == "reconstructed"]
    assert rec["alt_m"].max() <= 86.6e3 and rec["alt_m"].min() >= 14.4e3 and rec["alt_m"].max() > 85e3
    assert np.isfinite(atmos[ATMOSPHERE_COLUMNS[1:-1]].to_numpy(float)).all()
    assert (atmos["rho_sigma_kg_m3"] > 0).all() and (atmos["T_sigma_k"] > 0).all()
    events = session.load_dataset("events").set_index("event")
    assert list(events.index) == [row[0] for row in TABLE6]
    assert np.isfinite(events[["t_s", "mach", "q_pa", "v_rel_m_s", "alt_m", "fpa_rel_deg",
                               "alpha_total_deg"]].to_numpy(float)).all()
    for m in (25, 20, 15, 10, 5):
        assert events.loc[f"mach_{m}", "mach"] == pytest.approx(m, abs=1e-6)
    # the second pass is the same stage with the first pass's atmosphere as its prior
    first = session.load_dataset("atmosphere_first_pass")
    assert "second" in atmos.attrs["meta"]["pass"] and "first" in first.attrs["meta"]["pass"]


def test_truth_inside_3_sigma_temperature_within_5_k_and_parachute_conditions(shipped):
    session, truth, _ = shipped
    ev = study.evaluate_atmosphere(session, truth)
    b = _print("shipped flight (pre-flight nominal winds)", ev)
    assert (b[["rho_inside_3sigma", "p_inside_3sigma", "T_inside_3sigma"]] >= 0.99).all().all(), b
    assert ev["mach_inside_3sigma"] >= 0.99 and ev["q_inside_3sigma"] >= 0.99
    assert b.loc["60-14.4 km", "T_max_abs_err_k"] < 5.0
    # surface temperature: the pre-flight profile that fits the parachute phase's density shape (lower_constraint
    # = "parachute"), its temperature below the band: within the 5 K on this flight (-4.06 K; 21 of 24
    # weathers, docs/phoenix.md), and the reported sigma covers the error
    assert ev["meta"]["lower_constraint"] == "parachute"
    assert abs(ev["surface_T_k"] - ev["surface_T_true_k"]) <= 5.0
    assert abs(ev["surface_T_k"] - ev["surface_T_true_k"]) <= 3 * ev["surface_T_sigma_k"]
    assert b.loc["86.6-14.4 km", "rho_rms_rel_err"] < 0.02
    c = ev["chute"]
    assert abs(c["mach"] - c["mach_true"]) <= 3 * c["mach_sigma"]
    assert abs(c["q_pa"] - c["q_true_pa"]) <= 3 * c["q_sigma_pa"]


def test_flow_angles_both_ways_cover_the_truth(shipped):
    """Total angle of attack from the trajectory (IMU) and from the acceleration ratios (ADB) against the truth's,
    while the capsule aerodynamics hold (to parachute deployment): inside 3-sigma for >= 99 % of the rows."""
    session, truth, _ = shipped
    rel = session.load_dataset("atmosphere_relative")
    reg = truth[truth["event"] == ""]
    rel = rel[rel["t_s"] <= 227.72]
    at = np.interp(rel["t_s"], reg["t_s"], reg["alpha_total_deg"])
    for col, sig in (("alpha_total_deg", "alpha_total_sigma_deg"), ("alpha_total_adb_deg", "alpha_total_adb_sigma_deg")):
        e = (rel[col] - at).to_numpy(float)
        ok = np.isfinite(e)
        inside = np.mean(np.abs(e[ok]) <= 3 * rel[sig].to_numpy(float)[ok])
        print(f"\n{col}: inside 3-sigma {100 * inside:.2f} % of {ok.sum()} rows, rms error {np.sqrt(np.mean(e[ok] ** 2)):.3f} deg")
        assert inside >= 0.99


def test_density_within_2_percent_in_the_band_when_the_winds_are_known(shipped_true_winds):
    session, truth = shipped_true_winds
    ev = study.evaluate_atmosphere(session, truth)
    b = _print("shipped flight, the simulator's winds", ev)
    assert b.loc["86.6-14.4 km", "rho_max_rel_err"] < 0.02
    assert b.loc["86.6-14.4 km", "rho_inside_3sigma"] >= 0.99
    # the band top (accelerometer noise at ~0.27 m/s^2) after the 1 km local-linear smoothing: 1.60 % before
    assert b.loc["86.6-60 km", "rho_max_rel_err"] < 0.01


def test_smoothing_averages_the_band_top_noise_and_its_sigma_follows(shipped, shipped_true_winds):
    """smoothing_window_m = 0 against the pipeline's 1000 m (the simulator's winds, so that the band top's
    accelerometer noise is the largest error): the error and the 1-sigma at 80-86.6 km both shrink, and the truth
    stays inside 3-sigma (the Monte Carlo noise rows carry the low-pass copy's correlation and the same smoothing)."""
    session, truth = shipped_true_winds
    _, _, cache = shipped
    off = Session(PHOENIX, cache, overrides=[parse_override(s) for s in TRUE_WINDS + [
        f"stages.{st}.smoothing_window_m=0.0" for st in ("atmosphere_first_pass", "atmosphere")]])
    off.run(until="atmosphere")
    rows = []
    for label, sess in (("smoothed 1 km", session), ("not smoothed", off)):
        a = sess.load_dataset("atmosphere")
        top = a[(a["alt_m"] >= 80e3) & (a["alt_m"] <= 86.6e3) & (a["source"] == "reconstructed")]
        reg = truth[truth["event"] == ""]
        rho_t = np.exp(np.interp(top["t_s"], reg["t_s"], np.log(reg["rho_kg_m3"])))
        err = (top["rho_kg_m3"] - rho_t).to_numpy()
        rows.append((np.max(np.abs(err) / rho_t), np.median(top["rho_sigma_kg_m3"] / top["rho_kg_m3"]),
                     np.mean(np.abs(err) <= 3 * top["rho_sigma_kg_m3"])))
        print(f"\n{label}: 80-86.6 km density max error {100 * rows[-1][0]:.2f} %, median 1-sigma "
              f"{100 * rows[-1][1]:.2f} %, inside 3-sigma {100 * rows[-1][2]:.1f} %")
    (e_on, s_on, in_on), (e_off, s_off, in_off) = rows
    assert e_on < 0.5 * e_off and s_on < s_off
    assert in_on >= 0.99 and in_off >= 0.99


@pytest.mark.parametrize("best_fit", ["predictive"])
def test_other_rankings_of_the_dispersed_profiles_keep_the_sigma_honest(shipped, best_fit):
    """best_fit = 'predictive' (of the best fits, the one nearest the ensemble's conditional prediction outside the
    band) on the shipped flight: the truth inside 3-sigma in every band; the surface temperature printed (it does
    not meet the 5 K robustly over many weathers either: docs/phoenix.md)."""
    _, truth, cache = shipped
    session = Session(PHOENIX, cache, overrides=[parse_override(s) for st in ("atmosphere_first_pass", "atmosphere")
                                                 for s in (f"stages.{st}.best_fit={best_fit}",
                                                           f"stages.{st}.lower_constraint=none")])
    session.run(until="events")
    ev = study.evaluate_atmosphere(session, truth)
    b = _print(f"shipped flight, best_fit = {best_fit}", ev)
    assert ev["meta"]["best_fit_method"] == best_fit
    assert (b[["rho_inside_3sigma", "p_inside_3sigma", "T_inside_3sigma"]] >= 0.99).all().all(), b
    assert abs(ev["surface_T_k"] - ev["surface_T_true_k"]) <= 3 * ev["surface_T_sigma_k"]
    if best_fit == "predictive":
        assert 225.0 < ev["meta"]["predicted_surface_T_k"] < 240.0 and ev["meta"]["predicted_surface_T_sigma_k"] > 0


@pytest.fixture(scope="module")
def shipped_parachute(shipped):
    _, truth, cache = shipped
    session = Session(PHOENIX, cache, overrides=[parse_override(f"stages.{st}.lower_constraint=parachute")
                                                 for st in ("atmosphere_first_pass", "atmosphere")])
    session.run(until="events")
    return session, truth


def test_parachute_phase_density_shape_matches_the_truth_up_to_a_constant(shipped_parachute):
    """lower_constraint = 'parachute': the binned ln density under the parachute (drag direction as the air-velocity
    direction, nominal C_D table, k free) against the simulator's truth. The shipped flight has the nominal parachute
    (k = 1): the offset is ln k ~ 0; the shape error is inside the observation's 3-sigma in every bin."""
    session, truth = shipped_parachute
    meta = session.load_dataset("atmosphere").attrs["meta"]
    assert meta["lower_constraint"] == "parachute"
    obs = meta["parachute_observation"]
    h = np.asarray(obs["alt_m"])
    reg = truth[truth["event"] == ""].sort_values("alt_m")
    d = np.asarray(obs["ln_rho_plus_ln_k"]) - np.interp(h, reg["alt_m"], np.log(reg["rho_kg_m3"]))
    sig = np.asarray(obs["ln_rho_sigma"])
    print(f"\nparachute phase: {h.size} bins {h.min() / 1e3:.2f}-{h.max() / 1e3:.2f} km; ln k (observation - truth) "
          f"{d.mean():+.4f}; shape error sd {d.std():.4f}, max {np.abs(d - d.mean()).max():.4f}; median 1-sigma "
          f"{np.median(sig):.4f}; fitted ln k of the chosen member {meta['parachute_ln_k']:+.4f}")
    assert h.size >= 30 and h.min() < 0.0 and h.max() > 8000.0
    assert abs(d.mean()) < 0.01
    assert np.all(np.abs(d - d.mean()) <= 3 * sig)
    assert d.std() < 0.005


def test_table6_published_truth_and_reconstructed(shipped):
    session, truth, _ = shipped
    events = session.load_dataset("events").set_index("event")
    te = pd.read_csv(SHIPPED / "truth_events.csv").set_index("event")
    print("\nTable 6: published | simulated truth | reconstructed (Mach, q Pa, alt km, fpa deg, alpha deg)")
    for name, t, mach, q, v, alt, fpa, alpha in TABLE6:
        r, tr = events.loc[name], te.loc[name]
        print(f"{name:21s} t {t:7.2f} | {tr.t_s:7.2f} | {r.t_s:7.2f}  M {mach:6.2f} | {tr.mach:6.2f} | {r.mach:6.2f}"
              f"+-{3 * r.mach_sigma:.2f}  q {q:8.2f} | {tr.q_pa:8.2f} | {r.q_pa:8.2f}+-{3 * r.q_sigma_pa:.1f}  "
              f"alt {alt:7.2f} | {tr.alt_m / 1e3:7.2f} | {r.alt_m / 1e3:7.2f}  alpha {alpha:5.2f} | "
              f"{tr.alpha_total_deg:5.2f} | {r.alpha_total_deg:5.2f}")
    r = events.loc["parachute_deployment"]
    assert abs(r.q_pa - te.loc["parachute_deployment", "q_pa"]) <= 3 * r.q_sigma_pa


@pytest.mark.slow
def test_ca_bias_plus_3_percent_truth_inside_3_sigma(tmp_path):
    flight = study.simulate_flight(SIMULATE, tmp_path / "flight", tmp_path / "sim", 20080525,
                                   initial_state="target_landing", extra=["stages.simulate.ca_bias=0.03"])
    session = study.reconstruct(PHOENIX, flight, tmp_path / "rec", fix_error=False)
    truth = flight.truth
    ev = study.evaluate_atmosphere(session, truth)
    b = _print("ca_bias = +0.03 (simulator's C_A 3 % above the nominal database)", ev)
    assert b.loc["86.6-14.4 km", "rho_inside_3sigma"] >= 0.99
    assert (b[["rho_inside_3sigma", "T_inside_3sigma"]] >= 0.99).all().all(), b
    c = ev["chute"]
    assert abs(c["mach"] - c["mach_true"]) <= 3 * c["mach_sigma"]
    assert abs(c["q_pa"] - c["q_true_pa"]) <= 3 * c["q_sigma_pa"]


@pytest.mark.slow
def test_other_weather_truth_inside_3_sigma(tmp_path):
    """Another realisation of the true atmosphere (phoenix_truth seed 3: the one whose upper atmosphere showed the
    pre-flight model's small-scale dispersions alone under-covering above 86.6 km)."""
    sim = ['stages.simulate.atmosphere={ name = "phoenix_truth", seed = 3 }']
    flight = study.simulate_flight(SIMULATE, tmp_path / "flight", tmp_path / "sim", 20080525,
                                   initial_state="target_landing", extra=sim)
    session = study.reconstruct(PHOENIX, flight, tmp_path / "rec", fix_error=False)
    ev = study.evaluate_atmosphere(session, flight.truth)
    b = _print("weather: phoenix_truth seed 3", ev)
    assert (b[["rho_inside_3sigma", "p_inside_3sigma", "T_inside_3sigma"]] >= 0.99).all().all(), b
    assert ev["mach_inside_3sigma"] >= 0.99 and ev["q_inside_3sigma"] >= 0.99


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_other_seeds_truth_inside_3_sigma(seed, tmp_path):
    flight = study.simulate_flight(SIMULATE, tmp_path / "flight", tmp_path / "sim", seed)
    session = study.reconstruct(PHOENIX, flight, tmp_path / "rec")
    ev = study.evaluate_atmosphere(session, flight.truth)
    b = _print(f"seed {seed}", ev)
    assert (b[["rho_inside_3sigma", "p_inside_3sigma", "T_inside_3sigma"]] >= 0.99).all().all(), b
    c = ev["chute"]
    assert abs(c["mach"] - c["mach_true"]) <= 3 * c["mach_sigma"]
    assert abs(c["q_pa"] - c["q_true_pa"]) <= 3 * c["q_sigma_pa"]


@pytest.mark.slow
@pytest.mark.parametrize("weather", [1, 2, 3])
def test_parachute_scaled_10_percent_other_weather_truth_inside_3_sigma(weather, tmp_path):
    """lower_constraint = 'parachute' on another weather flown with the parachute's drag coefficient 10 % above its
    nominal table (the reconstruction uses the nominal table: ln k is profiled out): ln k recovered, the truth
    inside 3-sigma in every band, the surface temperature inside its 3-sigma (printed)."""
    sim = [f'stages.simulate.atmosphere={{ name = "phoenix_truth", seed = {weather} }}',
           'stages.simulate.vehicle={ name = "phoenix", parachute_cd_scale = 1.1 }']
    flight = study.simulate_flight(SIMULATE, tmp_path / "flight", tmp_path / "sim", 20080525,
                                   initial_state="target_landing", extra=sim)
    session = study.reconstruct(PHOENIX, flight, tmp_path / "rec", fix_error=False)
    ev = study.evaluate_atmosphere(session, flight.truth)
    b = _print(f"weather {weather}, parachute C_D x 1.1", ev)
    meta = ev["meta"]
    obs = meta["parachute_observation"]
    reg = flight.truth[flight.truth["event"] == ""].sort_values("alt_m")
    d = np.asarray(obs["ln_rho_plus_ln_k"]) - np.interp(obs["alt_m"], reg["alt_m"], np.log(reg["rho_kg_m3"]))
    print(f"ln k (observation - truth) {d.mean():+.4f} (ln 1.1 = {np.log(1.1):.4f} on the parachute's ~92 % share)")
    assert 0.07 < d.mean() < 0.1 and d.std() < 0.005
    assert (b[["rho_inside_3sigma", "p_inside_3sigma", "T_inside_3sigma"]] >= 0.99).all().all(), b
    assert abs(ev["surface_T_k"] - ev["surface_T_true_k"]) <= 3 * ev["surface_T_sigma_k"]
