"""``reconstruct_atmosphere`` against simulated truth (Christian IV.F; Withers 5.2-5.3, 6.3).

Truth: ``_entry_truth`` (isothermal 200 K atmosphere in inverse-square gravity, Mach-dependent C_A). The stage
must return the true density, pressure and temperature with the aero model, scale density (not temperature) with
Withers' C = 2, integrate bottom-up from the true surface pressure, continue below the cut with the nominal
atmosphere, and give 1-sigma columns that follow the linearisation.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from edlpipe.science import atmosphere as atm
from edlpipe.stages.atmosphere import RECONSTRUCT_ATMOSPHERE
from edlpipe.testing import FakeContext, call_stage

_spec = importlib.util.spec_from_file_location("_entry_truth", Path(__file__).with_name("_entry_truth.py"))
truth_mod = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(truth_mod)

COLUMNS = ["t_s", "alt_m", "rho_kg_m3", "p_pa", "T_k", "rho_sigma_kg_m3", "p_sigma_pa", "T_sigma_k", "mach", "q_pa"]


@pytest.fixture(scope="module")
def truth():
    accel, traj, model = truth_mod.simulate()
    traj = traj.copy()
    traj["alt_sigma_m"] = 50.0
    traj["v_rel_sigma_m_s"] = 0.5
    return accel, traj


def _run(truth, ctx=None, inputs=None, **kw):
    accel, traj = truth
    params = {"aero": truth_mod.MachAero(), "gravity": truth_mod.GRAV, "molecular_mass": "constant",
              "t_cut_s": 130.0, "rarefied": False, "min_accel_m_s2": 0.05, "mass_kg": truth_mod.MASS,
              "ref_area_m2": truth_mod.AREA, "accel_sigma_m_s2": 1500e-6 * 9.795}
    params.update(kw)
    ins = {"accel": accel, "trajectory": traj}
    ins.update(inputs or {})
    return call_stage(RECONSTRUCT_ATMOSPHERE, ins, params, ctx=ctx)["atmosphere"]


def test_recovers_truth_with_aero_model(truth):
    at = _run(truth)
    assert list(at.columns[:len(COLUMNS)]) == COLUMNS
    np.testing.assert_allclose(at["rho_kg_m3"], truth_mod.rho_true(at["alt_m"]), rtol=1e-4)
    np.testing.assert_allclose(at["p_pa"], truth_mod.p_true(at["alt_m"]), rtol=1e-3)
    np.testing.assert_allclose(at["T_k"], truth_mod.T_TRUE, rtol=1e-3)
    np.testing.assert_allclose(at["mach"], at["v_rel_m_s"] / truth_mod.A_SOUND, rtol=1e-3)
    np.testing.assert_allclose(at["q_pa"], 0.5 * at["rho_kg_m3"] * at["v_rel_m_s"] ** 2, rtol=1e-12)
    assert at.attrs["meta"]["uncertainty"] == "analytic linearisation"


def test_constant_C2_scales_density_not_temperature(truth):
    ref = _run(truth)
    c2 = _run(truth, drag_coefficient="constant_2", aero=None)
    C_true = 1.5 + 0.01 * ref["mach"]
    np.testing.assert_allclose(c2["rho_kg_m3"] / ref["rho_kg_m3"], C_true / 2.0, rtol=1e-3)
    # Withers 6.3: T depends on C only through the ratio of its integral to its local value (C varies 10 % here)
    assert np.max(np.abs(c2["T_k"] / ref["T_k"] - 1.0)) < 0.05


def test_surface_boundary_with_nominal_below_the_cut(truth):
    """Bottom-up from the true surface pressure; below t_cut the density comes from the nominal input."""
    accel, traj = truth
    h = np.linspace(-3e3, 140e3, 2000)
    nominal = pd.DataFrame({"alt_m": h, "rho_kg_m3": truth_mod.rho_true(h), "source": 1})
    # extend the trajectory to the surface with a slow vertical descent after the cut
    t_low = np.arange(131.0, 260.0, 1.0)
    h_end = traj.loc[traj["t_s"] <= 130.0, "alt_m"].iloc[-1]
    low = pd.DataFrame({"t_s": t_low, "alt_m": np.linspace(h_end - 100.0, 0.0, t_low.size),
                        "lat_deg": traj["lat_deg"].iloc[-1], "v_rel_m_s": 60.0, "alt_sigma_m": 50.0,
                        "v_rel_sigma_m_s": 0.5})
    low["r_m"] = low["alt_m"] + truth_mod.R_S
    traj2 = pd.concat([traj[traj["t_s"] <= 130.0], low], ignore_index=True)
    at = _run((accel, traj2), inputs={"atmosphere_nominal": nominal}, boundary="surface",
              surface_pressure_pa=float(truth_mod.p_true(0.0)), surface_alt_m=0.0)
    assert set(at["source"]) == {0, 1}
    assert at["alt_m"].min() == pytest.approx(0.0, abs=1.0)
    # bottom-up: the trapezoid error of the ~14 scale heights below carries to the top; compare to p_surface
    assert np.max(np.abs(at["p_pa"] - truth_mod.p_true(at["alt_m"]))) / truth_mod.p_true(0.0) < 1e-4
    low_rows = at[at["alt_m"] < 30e3]
    np.testing.assert_allclose(low_rows["T_k"], truth_mod.T_TRUE, rtol=2e-3)


def test_sigma_columns_follow_the_linearisation(truth):
    at = _run(truth, accel_sigma_m_s2=0.0)
    # with accelerometer noise off: density 1-sigma = rho * sqrt((2 sigma_V/V)^2 + (sigma_h dln rho/dh)^2)
    H = atm.R_UNIVERSAL_J_KMOL_K * truth_mod.T_TRUE * (truth_mod.R_S + at["alt_m"]) ** 2 / (
        truth_mod.GRAV.gm_m3_s2 * truth_mod.M_TRUE)
    expected = at["rho_kg_m3"] * np.hypot(2 * 0.5 / at["v_rel_m_s"], 50.0 / H)
    np.testing.assert_allclose(at["rho_sigma_kg_m3"], expected, rtol=2e-2)
    noisy = _run(truth, accel_sigma_m_s2=0.01)
    assert np.all(noisy["rho_sigma_kg_m3"] >= at["rho_sigma_kg_m3"] * (1 - 1e-12))
    assert np.all(noisy[["p_sigma_pa", "T_sigma_k"]].to_numpy() > 0)


def test_missing_sigma_columns_warn(truth):
    accel, traj = truth
    ctx = FakeContext()
    _run((accel, traj.drop(columns=["alt_sigma_m", "v_rel_sigma_m_s"])), ctx=ctx)
    assert any("alt_sigma_m" in w for w in ctx.warnings)


def test_surface_pressure_too_low_warns(truth):
    ctx = FakeContext()
    _run(truth, ctx=ctx, boundary="surface", surface_pressure_pa=50.0)
    assert any("pressure <= 0" in w for w in ctx.warnings)


def test_molecular_mass_modes_scale_temperature(truth):
    const = _run(truth)
    var = _run(truth, molecular_mass="variable")
    ratio = var["T_k"] / const["T_k"]
    low = var["alt_m"] < 100e3
    np.testing.assert_allclose(ratio[low], 43.49 / 43.2685, rtol=1e-3)
    assert np.all(ratio[var["alt_m"] > 110e3] < 43.49 / 43.2685)
