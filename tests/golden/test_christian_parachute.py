"""Christian, Verges & Braun (AIAA 2007-6192), Sec. VI: parachute C_D Monte Carlo (Tables 6-8) and the
altimeter deceleration fits (Eq. 41-42).

The Monte Carlo uses the Table 6 inputs as written out in docs/parachute_mc.md (checked here against the copied
Table 6 CSV), 1,000 samples at the stage's default seed and 10^6 samples; tolerances as set by the issue: mean
within 0.002, 3-sigma within 8 %, increase of the mean 7.0 +- 0.7 %.
"""

import csv
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from edlpipe.science.polyfit import fit_at_height
from edlpipe.stages.parachute import PARACHUTE_CD_MONTE_CARLO
from edlpipe.testing import call_stage
from edlpipe_pathfinder.altimeter import RadarAltimeterReader

# ---- published values ---------------------------------------------------------------------------------------
TABLE7_8 = {  # Table 7 (quasi-steady, Eq. 38) and Table 8 (with the deceleration term, Eq. 40)
    "quasi_steady": {"mean": 0.4108, "3sigma": 0.0515},
    "with_deceleration": {"mean": 0.4419, "3sigma": 0.0549},
}
TABLE8_PCT_DIFF_MEAN = 7.04  # Table 8 "% Diff." of the mean, (with - quasi) / with
DECEL_SEC_VIB_M_S2 = 0.240  # Sec. VI.B, used in Eq. 40
EQ41 = (0.11994, -134.42, 29553.0)  # quadratic fit, t in s after entry
EQ42 = (0.00793393, -6.65954017, 1796.0, -153749.0)  # cubic fit
T_1000M_S = 284.83  # Sec. VI.B: the 1,000 m point
D2H_EQ41_M_S2 = 0.23988  # Sec. VI.B, quadratic
D2H_EQ42_M_S2 = 0.23985  # Sec. VI.B, cubic (and quartic)
# --------------------------------------------------------------------------------------------------------------

MEAN_TOL = 0.002
SIGMA_REL_TOL = 0.08
REPO = Path(__file__).resolve().parents[2]


def _doc_toml() -> dict:
    text = (REPO / "docs" / "parachute_mc.md").read_text()
    block = re.search(r"```toml\n(\[stages\.parachute_cd\].*?)```", text, re.S).group(1)
    return tomllib.loads(block)["stages"]["parachute_cd"]


INPUTS = _doc_toml()["distributions"]


@pytest.fixture(scope="module", params=[1000, 1_000_000], ids=["n1000_default_seed", "n1e6"])
def summary(request):
    out = call_stage(PARACHUTE_CD_MONTE_CARLO, {},
                     {"distributions": INPUTS, "n_samples": request.param, "deceleration_source": "given",
                      "deceleration_m_s2": DECEL_SEC_VIB_M_S2, "max_stored_samples": 0})
    return out["parachute_cd_summary"].set_index("case")


def test_pipeline_uses_the_documented_table6():
    pipeline = tomllib.loads((REPO / "pipelines" / "pathfinder.toml").read_text())
    assert pipeline["stages"]["parachute_cd"]["distributions"] == INPUTS


def test_doc_inputs_are_table6():
    with open(REPO / "data" / "pathfinder" / "parachute_mc_inputs_table6.csv") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    names = {"m": "m_kg", "g": "g_m_s2", "A_BS": "A_bs_m2", "A_Lan": "A_lan_m2", "A_Par": "A_par_m2",
             "Vol": "vol_m3", "C_D_BS": "C_D_bs", "C_D_Lan": "C_D_lan", "T": "T_k", "p_surface": "p_surface_pa",
             "v": "v_m_s"}
    assert set(INPUTS) == set(names.values())
    for r in rows:
        spec = INPUTS[names[r["parameter"]]]
        scale = 100.0 if r["unit"] == "mbar" else 1.0  # mbar -> Pa
        assert spec["mean"] == pytest.approx(float(r["mean"]) * scale)
        kind = {"none": "fixed"}.get(r["distribution"], r["distribution"])
        assert spec["distribution"] == kind
        if kind == "fixed":
            continue
        width = spec.get("sigma", spec.get("half_width"))
        assert width == pytest.approx(float(r["uncertainty"]) * scale)
        assert spec["width_unit"] == ("percent" if r["uncertainty_kind"].startswith("percent") else "absolute")
        if kind == "gaussian":
            assert spec["sigma_kind"] == "3sigma" and r["uncertainty_kind"].endswith("3sigma")


def test_default_seed_is_documented():
    assert _doc_toml()["seed"] == PARACHUTE_CD_MONTE_CARLO.param("seed").default


@pytest.mark.parametrize("case", list(TABLE7_8))
def test_mean_tables7_8(summary, case):
    assert summary.loc[case, "cd_mean"] == pytest.approx(TABLE7_8[case]["mean"], abs=MEAN_TOL)


@pytest.mark.parametrize("case", list(TABLE7_8))
def test_3sigma_tables7_8(summary, case):
    assert summary.loc[case, "cd_3sigma"] == pytest.approx(TABLE7_8[case]["3sigma"], rel=SIGMA_REL_TOL)


def test_increase_of_mean_table8(summary):
    qs, wd = summary.loc["quasi_steady", "cd_mean"], summary.loc["with_deceleration", "cd_mean"]
    assert 100 * (wd - qs) / wd == pytest.approx(TABLE8_PCT_DIFF_MEAN, abs=0.7)  # Table 8 definition
    assert 100 * (wd - qs) / qs == pytest.approx(7.0, abs=0.7)  # relative to the quasi-steady value


def test_published_second_derivatives_eq41_eq42():
    assert np.polyval(np.polyder(EQ41, 2), T_1000M_S) == pytest.approx(D2H_EQ41_M_S2, abs=5e-6)
    assert np.polyval(np.polyder(EQ42, 2), T_1000M_S) == pytest.approx(D2H_EQ42_M_S2, abs=5e-6)


@pytest.mark.parametrize("order", [2, 3, 4])
def test_fitted_deceleration_from_eq41_data(order):
    t = np.arange(276.0, 298.0 + 1e-9, 0.125)  # 8 Hz over Eq. 41's validity range
    (fit,) = fit_at_height(t, np.polyval(EQ41, t), 1000.0, orders=(order,), half_window_s=5.0)
    assert fit.decel_m_s2 == pytest.approx(DECEL_SEC_VIB_M_S2, abs=0.002)
    assert fit.decel_m_s2 == pytest.approx(D2H_EQ41_M_S2, abs=5e-6)
    assert fit.t_eval_s == pytest.approx(T_1000M_S, abs=0.06)  # Eq. 41 as printed crosses 1000 m at 284.78 s


@pytest.mark.parametrize("order", [2, 3, 4])
def test_fitted_deceleration_from_reconstructed_8hz_file(order):
    """The shipped 8 Hz file (Eq. 41 with the noise level Sec. VI.B's fits imply): 0.240 +- 0.002 m/s^2 for every
    order (the issue), and within the fit's own 3-sigma of Eq. 41's second derivative."""
    data = RadarAltimeterReader().read(REPO / "data" / "pathfinder" / "radar_altimeter_8hz.csv")
    (fit,) = fit_at_height(data["t_file_s"], data["h_agl_m"], 1000.0, orders=(order,))
    assert fit.decel_m_s2 == pytest.approx(DECEL_SEC_VIB_M_S2, abs=0.002)
    assert abs(fit.decel_m_s2 - D2H_EQ41_M_S2) < 3 * fit.decel_sigma_m_s2
