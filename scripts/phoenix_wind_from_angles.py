"""Could the telemetry reduce the along-track wind error near the bottom of the band (issue 12)? A feasibility number.

The density in 86.6-14.4 km is rho = 2 q / V_air^2 with V_air from the inertial trajectory less the pre-flight
nominal wind, so an along-track wind error dw gives a density error of about 2 dw cos(gamma) / V_air. The flow
angles measured two ways hold part of that wind: the ADB angles (the acceleration ratio C_N / C_A inverted) are
air-relative, the IMU angles (attitude and inertial velocity less the nominal wind) are not, so their difference
d = (alpha_ADB - alpha_IMU, beta_ADB - beta_IMU) = G dw + e, where G = d(alpha, beta) / d(wind north, east) (the
wind's component normal to the air velocity: the cross-track wind fully, the along-track one times sin(gamma)) and
e has the covariance R = R_ADB + R_IMU (the ADB angles' 1-sigma -- accelerometer noise, the aero ratio's
uncertainty, misalignment -- and the IMU angles' 1-sigma from the navigation covariance WITHOUT the wind part).
Per sample, dw = G^-1 d with covariance G^-1 R G^-T; its along-track 1-sigma is compared here with the pre-flight
wind spread (the sigma the reconstruction uses now), per altitude layer of the shipped flight, with the estimate's
mean and the truth's along-track error of the nominal wind.

    python scripts/phoenix_wind_from_angles.py [--work DIR]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from edlpipe.adapters.atmosphere_relative import _navigation_covariance
from edlpipe.runner import Session
from edlpipe.science import flow_angles as fa
from edlpipe.science.quaternion import to_dcm
from edlpipe_phoenix.atmosphere import phoenix_truth
from edlpipe_phoenix.preflight import phoenix_preflight

REPO = Path(__file__).resolve().parents[1]
PHOENIX = REPO / "pipelines" / "phoenix.toml"
LAYERS_M = ((14.4e3, 17e3), (17e3, 20e3), (20e3, 30e3), (30e3, 45e3))
T_CUT_S = 227.72  # parachute deployment: the capsule aerodynamics hold until then


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=None)
    a = ap.parse_args(argv)
    work = a.work or Path(tempfile.mkdtemp(prefix="phoenix-wind-"))
    session = Session(PHOENIX, work / "shipped")
    session.run(until="atmosphere")
    rel = session.load_dataset("atmosphere_relative").sort_values("t_s").reset_index(drop=True)
    traj = session.load_dataset("trajectory").sort_values("t_s").reset_index(drop=True)
    if not np.array_equal(rel["t_s"].to_numpy(), traj["t_s"].to_numpy()):
        raise SystemExit("atmosphere_relative and trajectory epochs differ")
    h, t = rel["alt_m"].to_numpy(float), rel["t_s"].to_numpy(float)
    gam = np.radians(traj["fpa_rel_deg"].to_numpy(float))
    az = np.radians(traj["azimuth_rel_deg"].to_numpy(float))
    V = traj["v_rel_m_s"].to_numpy(float)
    we, wn = (np.asarray(x, float) for x in phoenix_preflight().wind(h))  # the nominal winds the IMU angles used
    v_ned = np.stack([V * np.cos(gam) * np.cos(az), V * np.cos(gam) * np.sin(az), -V * np.sin(gam)], axis=-1)
    v_air_ned = v_ned - np.stack([wn, we, np.zeros(h.size)], axis=-1)
    C_nb = fa.dcm_ned_to_body(*(np.radians(traj[c].to_numpy(float)) for c in ("roll_deg", "pitch_deg", "yaw_deg")))
    v_b = np.einsum("nij,nj->ni", C_nb, v_air_ned)
    C_bi = to_dcm(traj[["q_w", "q_x", "q_y", "q_z"]].to_numpy(float))
    P = _navigation_covariance(traj)
    Pvb = fa.body_air_velocity_covariance(C_bi, np.einsum("nij,nj->ni", C_bi, v_b), P[:, 3:6, 3:6], P[:, 3:6, 6:9],
                                          P[:, 6:9, 6:9])  # no wind term: the navigation part only
    Ja, Jb, _ = fa.angle_jacobians(v_b)
    J = np.stack([Ja, Jb], axis=1)  # (n, 2, 3)
    R_imu = J @ Pvb @ np.swapaxes(J, 1, 2)
    R_adb = np.zeros_like(R_imu)
    R_adb[:, 0, 0] = np.radians(rel["alpha_adb_sigma_deg"].to_numpy(float)) ** 2
    R_adb[:, 1, 1] = np.radians(rel["beta_adb_sigma_deg"].to_numpy(float)) ** 2
    G = -J @ C_nb[:, :, :2]  # d(alpha, beta) / d(wind north, east): the air velocity changes by -C_nb dw
    d = np.radians(np.stack([(rel["alpha_adb_deg"] - rel["alpha_deg"]).to_numpy(float),
                             (rel["beta_adb_deg"] - rel["beta_deg"]).to_numpy(float)], axis=-1))
    we_t, wn_t = phoenix_truth().wind(h)  # the shipped flight's true atmosphere (default seed)
    e_a = np.stack([np.cos(az), np.sin(az)], axis=-1)  # along track (north, east)
    dw_true = np.einsum("ni,ni->n", np.stack([wn_t - wn, we_t - we], axis=-1), e_a)
    print("layer            V_air  gamma  | along-track wind, 1-sigma: from the angles  (ADB only, IMU only)  "
          "pre-flight | estimate  truth")
    for lo, hi in LAYERS_M:
        m = (h >= lo) & (h < hi) & (t <= T_CUT_S) & np.isfinite(d).all(axis=1)
        Gi = np.linalg.inv(G[m])
        sig = {}
        for name, R in (("both", R_imu[m] + R_adb[m]), ("adb", R_adb[m]), ("imu", R_imu[m])):
            cov = Gi @ R @ np.swapaxes(Gi, 1, 2)
            sig[name] = np.sqrt(np.einsum("ni,nij,nj->n", e_a[m], cov, e_a[m]))
        est = np.einsum("ni,ni->n", np.einsum("nij,nj->ni", Gi, d[m]), e_a[m])
        print(f"{lo / 1e3:4.1f}-{hi / 1e3:4.1f} km  {V[m].mean():6.0f} {np.degrees(gam[m]).mean():6.1f}  | "
              f"{np.median(sig['both']):26.1f} m/s  ({np.median(sig['adb']):5.1f}, {np.median(sig['imu']):5.1f})  "
              f"{rel['wind_sigma_m_s'].to_numpy(float)[m].mean():7.1f} m/s | {np.median(est):+6.1f}  "
              f"{dw_true[m].mean():+6.1f} m/s")


if __name__ == "__main__":
    main()
