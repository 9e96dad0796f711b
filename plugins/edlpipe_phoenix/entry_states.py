"""Mars Phoenix entry-state model ``phoenix_od77`` (kind ``entry_state``).

The OD77 state is a Cartesian inertial state in EMEJ2000 at t0 (Karlgaard & Tynis). edlpipe's inertial frame has
z along the spin axis and x through the prime meridian at the pipeline epoch (:mod:`edlpipe.science.frames`).
The Mars-centred Mars-fixed (MCMF) frame at t0 is given by a quaternion with ``r_MCMF = q r q*`` (Hamilton, scalar
first; the convention a test pins: it puts the entry point ~37 deg of longitude west of the landing site, as an
eastward entry must). So edlpipe's inertial frame is the MCMF frame frozen at t0: the OD77 position and inertial
velocity are rotated by q (the rotation is a frame change at one instant, so no omega x r term), and the frame
angle at t0 is 0. The quaternion is ~131 deg about z with x, y parts of ~5e-5 (EMEJ2000's z is 1.2e-4 rad off the
spin axis); rotating by the full quaternion keeps that tilt exact instead of dropping it (dropping it would move
the entry longitude by 0.02 deg at 69 N).

The built object is a :class:`edlpipe.science.entry_state.PublishedEntryState` holding the state as radius,
latitude, longitude, inertial speed, flight-path angle and azimuth, so every stage that takes Pathfinder's states
takes this one. No covariance is published in usable form (Blanchard & Desai 2011, "transformed"): the sigmas are
empty and a filter must be given ``p0_sigma_*``.
"""

from __future__ import annotations

import numpy as np

from edlpipe import ModelSpec, Param, hookimpl
from edlpipe.science import quaternion as Q
from edlpipe.science.entry_state import PublishedEntryState, inertial_to_published
from edlpipe.science.planet import OMEGA_MARS_RAD_S

from .constants import OD77_R_EMEJ2000_M, OD77_V_EMEJ2000_M_S, Q_EMEJ2000_TO_MCMF_T0

__all__ = ["mcmf_rotation_deg", "od77_inertial", "od77"]


def mcmf_rotation_deg(q_inertial_to_fixed=Q_EMEJ2000_TO_MCMF_T0) -> tuple[float, float]:
    """Rotation of the MCMF frame about z at t0 (deg) and the tilt of its z axis from EMEJ2000's z (rad)."""
    q = np.asarray(q_inertial_to_fixed, dtype=float)
    q = q / np.linalg.norm(q)
    x_fixed = Q.rotate(q, np.array([1.0, 0.0, 0.0]))
    z_fixed = Q.rotate(q, np.array([0.0, 0.0, 1.0]))
    return float(np.degrees(np.arctan2(x_fixed[1], x_fixed[0]))), float(np.arccos(np.clip(z_fixed[2], -1.0, 1.0)))


def od77_inertial() -> tuple[np.ndarray, np.ndarray]:
    """OD77 position (m) and inertial velocity (m/s) in edlpipe's inertial frame (MCMF axes at t0)."""
    q = np.asarray(Q_EMEJ2000_TO_MCMF_T0, dtype=float)
    q = q / np.linalg.norm(q)
    return Q.rotate(q, np.asarray(OD77_R_EMEJ2000_M)), Q.rotate(q, np.asarray(OD77_V_EMEJ2000_M_S))


def od77(rotation_rate_rad_s: float = OMEGA_MARS_RAD_S, epoch_offset_s: float = 0.0) -> PublishedEntryState:
    """Phoenix OD77 entry state at t0 (Karlgaard & Tynis), as a published-state object in edlpipe's frames."""
    r, v = od77_inertial()
    pub = inertial_to_published(0.0, r, v, "inertial", rotation_rate_rad_s, 0.0)
    return PublishedEntryState(
        name="phoenix_od77", t_s=epoch_offset_s, r_m=pub["r_m"], lat_rad=pub["lat_rad"], lon_rad=pub["lon_rad"],
        speed_m_s=pub["speed_m_s"], fpa_down_rad=pub["fpa_down_rad"], azimuth_rad=pub["azimuth_rad"],
        velocity_frame="inertial", sigma={}, omega_rad_s=rotation_rate_rad_s,
        angle0_rad=-rotation_rate_rad_s * epoch_offset_s, utc="SCLK 896225523.896",
    )


@hookimpl
def edlpipe_register_entry_states():
    return [ModelSpec(
        kind="entry_state", name="phoenix_od77", factory=od77, version="1",
        doc="Phoenix OD77 state at t0 in EMEJ2000 (Karlgaard & Tynis), Mars-fixed frame from the MCMF quaternion",
        params=(
            Param("rotation_rate_rad_s", "float", OMEGA_MARS_RAD_S, unit="rad/s", min=0,
                  doc="Mars rotation rate (24.6229 h sidereal day)"),
            Param("epoch_offset_s", "float", 0.0, unit="s", doc="t0 relative to the pipeline's epoch"),
        ),
    )]
