"""The deck forecast: what a deck-motion predictor hands the MPC and the guidance.

The touchdown point's predicted height and vertical rate on a time grid (sim
time, from the forecast's origin onwards), with the standard deviation of the
height at each point, and whether the predictor has converged. The MPC reads it
at its own prediction nodes (its horizon may shrink between steps), so points
between the grid's are linearly interpolated. An "oracle" forecast (the true
future deck, standard deviation zero) has the same form, so the MPC cannot
tell how it was made.
"""
from __future__ import annotations

import numpy as np

from acls_graph.record import record


@record
class DeckForecast:
    time: np.ndarray        # s, sim time of each point, increasing; time[0] is the forecast's origin
    height: np.ndarray      # m, touchdown point height, positive up
    rate: np.ndarray        # m/s, its vertical rate, positive up
    std: np.ndarray         # m, standard deviation of the predicted height
    converged: bool         # False until the predictor has enough history to be trusted

    def __post_init__(self) -> None:
        n = len(self.time)
        if n < 2 or any(len(a) != n for a in (self.height, self.rate, self.std)):
            raise ValueError("deck forecast: time, height, rate and std need the same length, at least 2")
        if (self.time[1:] <= self.time[:-1]).any():
            raise ValueError("deck forecast: time must increase")

    @property
    def span(self) -> float:
        """s from the origin to the last point."""
        return float(self.time[-1] - self.time[0])

    def height_at(self, t: np.ndarray | float) -> np.ndarray:
        """Predicted height at sim time(s) t (held at the last point beyond the grid)."""
        return np.interp(t, self.time, self.height)

    def rate_at(self, t: np.ndarray | float) -> np.ndarray:
        return np.interp(t, self.time, self.rate)

    def std_at(self, t: np.ndarray | float) -> np.ndarray:
        return np.interp(t, self.time, self.std)
