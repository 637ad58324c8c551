"""The numbers of the MIL-F-8785C carrier landing disturbance model (section 3.7.4) and its Dryden turbulence.

Owns the constants and digitised curves the air model (`acls_sim.air`) reads,
each stated as the specification prints it (ft, ft/s, kt: the spec's units)
and converted to SI once, here, at the edge. Ranges X are measured from the
carrier's centre of pitch, positive forward, so the approach (aft) is negative.

- 3.7.4.1 free-air turbulence: one-sided spectra 200 / (1 + (100 Omega)^2) and
  71.6 / (1 + (100 Omega)^2) (ft/s)^2 per rad/ft, i.e. first-order processes of
  sigma sqrt(pi) = 1.772 ft/s and sqrt(71.6 / 200 pi) = 1.061 ft/s with a
  100 ft scale.
- 3.7.4.2 steady burble, Fig. 12: u2 / WOD and w2 / WOD against X. Linear
  interpolation between the vertices below reproduces the figure to about
  +-0.003 in the ratio and +-10 ft in X (digitised from the figure's page
  image); the figure's spike over the bow, forward of +430 ft, is never flown
  through on an approach and is left out.
- 3.7.4.3 periodic component: u3 = theta WOD (2.22 + 0.0009 X), w3 = theta WOD
  (4.98 + 0.0018 X) (X in ft), zero aft of -2236 ft and -2536 ft; the ship's
  motion is carried aft at 0.85 WOD.
- 3.7.4.4 random wake, Fig. 13: sigma_u4 / WOD and tau_u4 against X (digitised
  as Fig. 12); w4 has sigma 0.035 WOD and tau 3.33 s everywhere.
- 3.7.3 low-altitude (Dryden) turbulence below 1000 ft: L_w = h, L_u = h /
  (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 u20, sigma_u / sigma_w = 1 /
  (0.177 + 0.000823 h)^0.4 (h in ft, held inside 10-1000 ft), and the u20
  presets of light, moderate and severe turbulence (15, 30, 45 kt). This is
  MIL-F-8785C's convention (L_w = h); MIL-STD-1797A writes the same turbulence
  with L_w = h / 2 and 2 L_w in the spectrum, which is not mixed in here.
"""
from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

FOOT = 0.3048                    # m
KNOT = 1852.0 / 3600.0           # m/s

# 3.7.4.1: free-air turbulence.
FREE_AIR_SIGMA_U = math.sqrt(math.pi) * FOOT             # m/s (1.772 ft/s)
FREE_AIR_SIGMA_W = math.sqrt(71.6 / 200.0 * math.pi) * FOOT   # m/s (1.061 ft/s)
FREE_AIR_SCALE = 100.0 * FOOT                             # m: tau = scale / V


class Curve:
    """A digitised curve (X in ft as printed, held in m), linear between its vertices and held at its end values
    outside them (np.interp's rule), read one range at a time in pure Python: a numpy call per step costs more
    than the whole air model's step."""

    def __init__(self, vertices_ft: tuple[tuple[float, float], ...]):
        self.x = tuple(v[0] * FOOT for v in vertices_ft)
        self.y = tuple(float(v[1]) for v in vertices_ft)
        pairs = zip(self.x, self.x[1:], self.y, self.y[1:], strict=False)
        self._slope = tuple((y1 - y0) / (x1 - x0) for x0, x1, y0, y1 in pairs)
        self._arrays = (np.array(self.x), np.array(self.y))

    def __call__(self, x: float) -> float:
        i = bisect_right(self.x, x)
        if i == 0:
            return self.y[0]
        if i == len(self.x):
            return self.y[-1]
        return self.y[i - 1] + self._slope[i - 1] * (x - self.x[i - 1])

    def over(self, x: np.ndarray) -> np.ndarray:
        """The curve at many ranges at once (a controller's horizon), by the same rule (np.interp's)."""
        return np.interp(x, *self._arrays)


# 3.7.4.2, Fig. 12: the steady burble as a fraction of the wind over deck (u positive: less headwind;
# w positive: down). Zero outside the vertices' span.
BURBLE_U = Curve(((-3040, 0.0), (-1785, 0.0), (-1740, 0.045), (-1649, 0.061), (-1550, 0.0575), (-1347, 0.030),
                  (-1151, 0.040), (-419, 0.146), (-228, 0.0), (600, 0.0)))
BURBLE_W = Curve(((-3040, 0.0), (-2624, 0.0), (-2419, -0.074), (-2195, -0.086), (-1920, -0.080), (-1062, -0.006),
                  (-740, 0.017), (-222, -0.0046), (430, -0.005)))

# 3.7.4.3: the periodic component per radian of ship pitch and per unit of wind over deck (X in m).
PERIODIC_U = (2.22, 0.0009 / FOOT)         # u3 / (theta WOD) = a + b X
PERIODIC_W = (4.98, 0.0018 / FOOT)
PERIODIC_U_AFT_LIMIT = -2236.0 * FOOT      # m: u3 = 0 aft of this
PERIODIC_W_AFT_LIMIT = -2536.0 * FOOT      # m: w3 = 0 aft of this
TRANSPORT_FRACTION = 0.85                  # the ship's motion is carried aft at 0.85 WOD

# 3.7.4.4, Fig. 13: the random wake's u-component, sigma as a fraction of the wind over deck, and its time constant.
WAKE_SIGMA_U = Curve(((-3040, 0.0), (-2550, 0.0), (-1583, 0.0307), (-1211, 0.0368), (-1035, 0.0374),
                      (-829, 0.0355), (-665, 0.0275), (-430, 0.0), (600, 0.0)))
WAKE_TAU_U = Curve(((-3040, 1.031), (-1607, 1.034), (-1457, 1.175), (-1186, 1.058), (-1036, 0.844),
                    (-831, 0.509), (-601, 0.305), (-13, 0.083), (406, 0.082)))
WAKE_SIGMA_W = 0.035                       # sigma_w4 / WOD
WAKE_TAU_W = 3.33                          # s

# 3.7.3: low-altitude Dryden turbulence.
DRYDEN_MIN_HEIGHT = 10.0 * FOOT            # m: the scales' formulas hold for 10 ft < h < 1000 ft
DRYDEN_MAX_HEIGHT = 1000.0 * FOOT
DRYDEN_PRESETS = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}   # u20, m/s


def dryden_scales(height: float, wind_at_20ft: float) -> tuple[float, float, float, float]:
    """(sigma_u m/s, sigma_w m/s, L_u m, L_w m) at a height (m, held inside 10-1000 ft) for u20 (m/s).

    The scale formulas are empirical in feet: h goes to ft and the lengths come back in m.
    """
    h = min(max(height, DRYDEN_MIN_HEIGHT), DRYDEN_MAX_HEIGHT) / FOOT
    base = 0.177 + 0.000823 * h
    sigma_w = 0.1 * wind_at_20ft
    return sigma_w / base ** 0.4, sigma_w, h / base ** 1.2 * FOOT, h * FOOT
