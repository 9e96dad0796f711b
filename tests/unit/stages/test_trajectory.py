"""Stage adapter tests for ``integrate_trajectory`` (edlpipe/stages/trajectory.py) via call_stage."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from edlpipe.models import ModelRegistry
from edlpipe.science import dynamics3dof as d3
from edlpipe.science.gravity import J2Gravity
from edlpipe.science.inertial import AeroHistory, integrate_inertial
from edlpipe.science.planet import OMEGA_MARS_RAD_S as W
from edlpipe.stages import gravity as gravity_module
from edlpipe.stages import trajectory as traj_module
from edlpipe.testing import FakeContext, call_stage
from edlpipe_pathfinder import entry_states

LANDING_R_M = 3389715.0  # Withers Sect. 4.2
COLUMNS = ["t_s", "r_m", "alt_m", "lat_deg", "lon_deg", "v_rel_m_s", "fpa_rel_deg", "heading_rel_deg",
           "azimuth_rel_deg", "x_eci_m", "y_eci_m", "z_eci_m", "vx_eci_m_s", "vy_eci_m_s", "vz_eci_m_s",
           "v_inertial_m_s", "a_drag_m_s2"]


@pytest.fixture(scope="module")
def stage():
    (s,) = traj_module.edlpipe_register_stages()
    return s


@pytest.fixture(scope="module")
def models():
    specs = [*gravity_module.edlpipe_register_gravity_models(), *entry_states.edlpipe_register_entry_states()]
    return ModelRegistry((s, "test") for s in specs)


def _attitude(t0=0.0, t1=120.0, rate=32.0):
    t = np.arange(t0, t1 + 1e-9, 1 / rate)
    a = 150.0 * np.exp(-(((t - 80.0) / 18.0) ** 2))
    df = pd.DataFrame({"t_s": t, "a_drag_m_s2": a, "a_lift_m_s2": 0.0, "alpha_total_rad": 0.0,
                       "clock_rad": np.nan})
    df.attrs["meta"] = {"mode": "head_on"}
    return df


def _run(stage, models, att, **params):
    base = {"entry_state": "pathfinder_engineering", "gravity": "mars_gmm1_j2", "landing_radius_m": LANDING_R_M}
    base.update(params)
    ctx = FakeContext("integrate_trajectory")
    return call_stage(stage, {"attitude": att}, base, ctx=ctx, models=models)["trajectory"], ctx


def test_columns_and_initial_row_reproduce_engineering_state(stage, models):
    att = _attitude()
    before = att.copy(deep=True)
    df, _ = _run(stage, models, att)
    assert list(df.columns) == COLUMNS
    pd.testing.assert_frame_equal(att, before)  # inputs not mutated
    first = df.iloc[0]
    assert first.t_s == 0.0
    assert first.r_m == pytest.approx(3522.2e3, abs=1e-6)
    assert first.lat_deg == pytest.approx(22.6303, abs=1e-9)
    assert first.lon_deg == pytest.approx(337.9976, abs=1e-9)
    assert first.v_inertial_m_s == pytest.approx(7264.2, abs=1e-9)
    assert first.alt_m == pytest.approx(3522.2e3 - LANDING_R_M, abs=1e-6)
    assert first.fpa_rel_deg < 0  # negative down in datasets
    assert first.azimuth_rel_deg == pytest.approx(np.mod(450.0 - first.heading_rel_deg, 360.0), abs=1e-9)
    assert df.attrs["meta"]["entry_state"] == "pathfinder_engineering"


def test_stage_equals_science_function(stage, models):
    """The adapter adds nothing: same states as integrate_inertial on the same inputs."""
    att = _attitude()
    df, _ = _run(stage, models, att)
    es = models.build("entry_state", "pathfinder_engineering")
    st = es.state()
    tr = integrate_inertial(AeroHistory(att.t_s.to_numpy(), att.a_drag_m_s2.to_numpy()), 0.0, st["r_eci_m"],
                            st["v_eci_m_s"], J2Gravity(), W)
    np.testing.assert_allclose(df[["x_eci_m", "y_eci_m", "z_eci_m"]].to_numpy(), tr.r_m, rtol=0, atol=1e-6)
    X = d3.cartesian_to_state(tr.r_m, tr.v_m_s, W, t_s=tr.t_s)
    np.testing.assert_allclose(df.v_rel_m_s, X[d3.V], rtol=1e-12)
    np.testing.assert_allclose(df.fpa_rel_deg, -np.rad2deg(X[d3.GAMMA]), atol=1e-10)
    # a_drag column is the head-on deceleration magnitude that was applied
    np.testing.assert_allclose(df.a_drag_m_s2, att.a_drag_m_s2, rtol=1e-9, atol=1e-9)


def test_pds_state_before_record_propagates_with_gravity_only(stage, models):
    df, ctx = _run(stage, models, _attitude(), entry_state="pathfinder_pds")
    assert df.t_s.iloc[0] == pytest.approx(-38.202)
    assert df.r_m.iloc[0] == pytest.approx(3597.2e3, abs=1e-6)
    assert df.t_s.iloc[1] == pytest.approx(0.0)
    assert any("precedes the record" in w for w in ctx.warnings)
    # gravity only over 38.2 s: the vehicle speeds up (inertial energy conserved to RK4 accuracy)
    v = df.v_inertial_m_s.to_numpy()
    pos = df[["x_eci_m", "y_eci_m", "z_eci_m"]].to_numpy()
    energy = v**2 / 2 - J2Gravity().potential(pos)  # inertial: conserved for the axisymmetric field
    assert v[1] > v[0] and energy[1] == pytest.approx(energy[0], rel=1e-10)


def test_t_end_and_surface_stop(stage, models):
    df, _ = _run(stage, models, _attitude(), t_end_s=50.0)
    assert df.t_s.iloc[-1] == pytest.approx(50.0)
    df2, _ = _run(stage, models, _attitude(), landing_radius_m=3.505e6)
    assert df2.r_m.iloc[-1] < 3.505e6 and (df2.r_m.iloc[:-1] >= 3.505e6).all()
    df3, _ = _run(stage, models, _attitude(), landing_radius_m=3.505e6, stop_at_surface=False)
    assert df3.t_s.iloc[-1] == pytest.approx(120.0)


def test_gyro_mode_requires_columns(stage, models):
    att = _attitude()
    att.attrs["meta"] = {"mode": "gyro"}
    with pytest.raises(ValueError, match="gyro"):
        _run(stage, models, att)


def test_params_validate(stage):
    assert stage.param("gravity").default == "mars_gmm1_j2"
    assert stage.param("landing_radius_m").required
    with pytest.raises(ValueError):
        stage.param("substeps").check(0)
    assert math.isclose(stage.param("rotation_rate_rad_s").default, W)
