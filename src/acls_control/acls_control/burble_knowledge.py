"""The steady burble a controller may know ahead: MIL-F-8785C 3.7.4.2's mean carrier wake, from the measured WOD.

The burble (Fig. 12) is the one airwake component with no random draw: a fraction
of the wind over deck read at the range X to the ship's centre of pitch. The ship's
anemometer gives the wind over deck, so a controller can know the burble along its
predicted path without ever seeing a gust; this is what a burble feed-forward is
(the MPC's `controller.mpc_burble_feed_forward`). The curves are the sim's own
(`acls_sim.airwake_data`), read for a whole horizon at once (`Curve.over`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from acls_sim import airwake_data as spec


@dataclass(frozen=True)
class BurbleKnowledge:
    """What the controller knows of the burble: the measured wind over deck, where it blows from, and where the
    touchdown point lies on the ship (SI units, radians)."""

    wind_over_deck: float        # m/s, the air's speed relative to the ship
    direction: float             # rad off the bow: the burble's u is projected on the approach by cos(direction)
    lever_arm: float             # m, the touchdown point forward of the ship's centre of pitch (negative aft)

    def gust(self, horizontal_range: np.ndarray, trim_speed: float) -> np.ndarray:
        """(n, 2) gust inputs [u_g m/s, alpha_g rad] of the plant's B_g at UAV ranges r (m, UAV x minus touchdown
        point x): X = lever_arm - r, u_g = cos(direction) WOD u/WOD(X), alpha_g = WOD w/WOD(X) / V0."""
        x = self.lever_arm - np.asarray(horizontal_range, dtype=float)
        wod = self.wind_over_deck
        gust = np.empty((x.size, 2))
        gust[:, 0] = math.cos(self.direction) * wod * spec.BURBLE_U.over(x)
        gust[:, 1] = wod * spec.BURBLE_W.over(x) / trim_speed
        return gust

    def at(self, horizontal_range: float, trim_speed: float) -> np.ndarray:
        """(2,) the gust input [u_g, alpha_g] at one range (`gust`'s, for a controller that reads it each step)."""
        return self.gust(np.array((horizontal_range,)), trim_speed)[0]
