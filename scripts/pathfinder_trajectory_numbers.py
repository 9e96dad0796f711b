"""Mars Pathfinder dead-reckoning numbers from the real ASI/MET record (head-on attitude, Withers et al. 2003).

Prints the peak measured deceleration and, at mortar fire (171.4 s after entry, Christian Table 2), altitude above
the 3389.715 km landing-site radius, Mars-relative speed, flight-path angle and latitude/longitude for BOTH the
engineering (Christian Table 1 / Withers Eq. 16) and the PDS (Withers Eq. 15) entry states.

Data path: the built-in stages, called directly (no runner, no cache): ``read_telemetry`` (reader
``pathfinder_asimet``, entry epoch 38.202 s on the file clock, pre-entry samples kept) -> ``despike`` (defaults)
-> ``attitude`` (mode ``head_on``) -> ``integrate_trajectory`` (gravity ``mars_gmm1_j2``). If those stages are not
available, a documented fallback reads the CSV with numpy: the gain_switch_fill rows are dropped (straight-line
fills, not measurements; the spline bridges them) and nothing after the record's end needs dropping (the file ends
at 210.0 s on its clock, before impact).

Run: ``python scripts/pathfinder_trajectory_numbers.py``
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edlpipe import make_plugin_manager
from edlpipe.models import ModelRegistry
from edlpipe.testing import FakeContext, call_stage

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "pathfinder" / "asimet_accel_z.csv"
ENTRY_ON_FILE_CLOCK_S = 38.202  # Withers Sect. 4.2: 16:51:50.482 - 16:51:12.28 UTC
MORTAR_FIRE_S = 171.4  # Christian Table 2
LANDING_RADIUS_M = 3389715.0  # Withers Sect. 4.2


def _registry_and_stages():
    pm = make_plugin_manager()
    stages = {s.name: s for impl in pm.hook.edlpipe_register_stages() for s in impl}
    specs = []
    for hook in ("edlpipe_register_readers", "edlpipe_register_aero_models", "edlpipe_register_gravity_models",
                 "edlpipe_register_entry_states", "edlpipe_register_measurement_models",
                 "edlpipe_register_atmosphere_models"):
        for lst in getattr(pm.hook, hook)():
            specs.extend(lst)
    return stages, ModelRegistry((s, "script") for s in specs)


def attitude_from_stages(stages, models):
    """read_telemetry -> despike -> attitude(head_on), as the pipeline does."""
    raw = call_stage(stages["read_telemetry"], {}, {"source": str(DATA), "reader": "pathfinder_asimet",
                                                    "entry_epoch_offset_s": ENTRY_ON_FILE_CLOCK_S,
                                                    "keep_pre_entry": True}, models=models)["accel"]
    clean = call_stage(stages["despike"], {"accel": raw}, {}, models=models)["accel"]
    att = call_stage(stages["attitude"], {"accel": clean}, {"mode": "head_on"}, models=models)["attitude"]
    return att, "stages read_telemetry -> despike -> attitude(head_on)"


def attitude_fallback():
    """Simple clean-up: drop gain_switch_fill rows; head-on a_drag = a_z."""
    d = np.genfromtxt(DATA, delimiter=",", comments="#", skip_header=1)
    keep = d[:, 2] == 0
    att = pd.DataFrame({"t_s": d[keep, 0] - ENTRY_ON_FILE_CLOCK_S, "a_drag_m_s2": d[keep, 1], "a_lift_m_s2": 0.0,
                        "alpha_total_rad": 0.0, "clock_rad": np.nan})
    att.attrs["meta"] = {"mode": "head_on"}
    return att, "numpy fallback (gain_switch_fill rows dropped)"


def main() -> int:
    stages, models = _registry_and_stages()
    try:
        att, how = attitude_from_stages(stages, models)
    except Exception as exc:  # stages of other engineers not ready: documented fallback
        print(f"# stages unavailable ({type(exc).__name__}: {exc}); using the fallback", file=sys.stderr)
        att, how = attitude_fallback()
    print(f"# acceleration record: {how}; {len(att)} samples, t = {att.t_s.iloc[0]:.3f} .. {att.t_s.iloc[-1]:.3f} s")
    a = att.a_drag_m_s2.to_numpy()
    i = int(np.nanargmax(a))
    print(f"peak measured deceleration: {a[i]:.2f} m/s^2 ({a[i] / 9.795433:.2f} g at 1 g = 9.795433 m/s^2) "
          f"at t = {att.t_s.iloc[i]:.3f} s after entry")
    for name in ("pathfinder_engineering", "pathfinder_pds"):
        t0 = time.perf_counter()
        df = call_stage(stages["integrate_trajectory"], {"attitude": att},
                        {"entry_state": name, "gravity": "mars_gmm1_j2", "landing_radius_m": LANDING_RADIUS_M},
                        ctx=FakeContext("integrate_trajectory"), models=models)["trajectory"]
        dt = time.perf_counter() - t0
        row = {c: float(np.interp(MORTAR_FIRE_S, df.t_s, df[c])) for c in
               ("alt_m", "v_rel_m_s", "fpa_rel_deg", "lat_deg", "lon_deg", "azimuth_rel_deg")}
        print(f"{name}: at mortar fire t = {MORTAR_FIRE_S} s: alt {row['alt_m'] / 1e3:.3f} km above "
              f"{LANDING_RADIUS_M / 1e3:.3f} km, v_rel {row['v_rel_m_s']:.1f} m/s, fpa {row['fpa_rel_deg']:.2f} deg, "
              f"lat {row['lat_deg']:.3f} N, lon {row['lon_deg']:.3f} E, azimuth {row['azimuth_rel_deg']:.2f} deg "
              f"(integration {dt:.2f} s, {len(df)} rows)")
        last = df.iloc[-1]
        print(f"    end of record t = {last.t_s:.3f} s: alt {last.alt_m / 1e3:.3f} km, v_rel {last.v_rel_m_s:.1f} m/s, "
              f"lat {last.lat_deg:.3f} N, lon {last.lon_deg:.3f} E")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
