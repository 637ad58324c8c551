"""The 'pd' core: PD on the glide-slope deviation commanding pitch attitude, and a speed-holding throttle.

theta_c = theta_trim + kp d + kd d'  (d > 0 below the glide slope: pitch up), d' by the difference of two steps;
elevator = elevator_trim + k_theta (theta_c - theta) - k_q q  (positive elevator: nose up);
throttle = throttle_trim - k_speed delta_V. Both inside the UAV's limits. ROS-free: acls calls `answer` once a
step it flies, in the runner and in its generic controller node alike.

The 'pd_gated' core is the same law as a final-phase kind that may have no command: beyond its `gate` (the
deviation it is trusted for) it answers none and says why, and the approach kind flies that step.
"""
from __future__ import annotations

import numpy as np

from acls_control.controllers import Answer, ControlView
from acls_graph.spec import Setting

SETTINGS = (
    Setting("kp", float, 0.01, 0.0, 1.0, unit="rad/m", doc="pitch command per metre below the glide slope"),
    Setting("kd", float, 0.03, 0.0, 10.0, unit="rad s/m", doc="pitch command per m/s of deviation rate"),
    Setting("k_theta", float, 5.0, 0.0, 100.0, doc="elevator per rad of pitch-attitude error"),
    Setting("k_q", float, 1.5, 0.0, 100.0, unit="s", doc="elevator per rad/s of pitch rate"),
    Setting("k_speed", float, 0.05, 0.0, 10.0, unit="s/m", doc="throttle fraction per m/s of speed error"),
)


class PdCore:
    def __init__(self, model, time_step: float, gains: dict):
        self.trim, self.limits, self.dt, self.gains = model.trim, model.limits, time_step, gains
        self.previous: float | None = None       # the deviation at the step before

    def answer(self, view: ControlView) -> Answer:
        g, (delta_speed, _, delta_theta, q) = self.gains, view.uav.perturbation.tolist()
        d = view.guidance.deviation
        rate = 0.0 if self.previous is None else (d - self.previous) / self.dt
        self.previous = d
        theta_error = g["kp"] * d + g["kd"] * rate - delta_theta
        elevator = self.trim.elevator + g["k_theta"] * theta_error - g["k_q"] * q
        throttle = self.trim.throttle - g["k_speed"] * delta_speed
        lim = self.limits
        return Answer(np.array((min(max(throttle, lim.throttle_min), lim.throttle_max),
                                min(max(elevator, lim.elevator_min), lim.elevator_max))))


def make(scenario, model, params: dict) -> PdCore:
    return PdCore(model, scenario.simulation.time_step, dict(params))


GATED_SETTINGS = (*SETTINGS, Setting("gate", float, 10.0, 0.0, 100.0, unit="m",
                                     doc="no command beyond this glide-slope deviation (either side)"))


class GatedPdCore(PdCore):
    def answer(self, view: ControlView) -> Answer:
        answer = super().answer(view)          # keeps its deviation rate's memory on every step it is asked
        d, gate = view.guidance.deviation, self.gains["gate"]
        if abs(d) > gate:
            return Answer(None, f"deviation {d:+.3f} m beyond its {gate:g} m gate")
        return answer


def make_gated(scenario, model, params: dict) -> GatedPdCore:
    return GatedPdCore(model, scenario.simulation.time_step, dict(params))
