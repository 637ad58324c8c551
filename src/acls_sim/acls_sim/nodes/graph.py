"""The node graph's wiring: every topic's name, message type and QoS, in one place.

Lock-step topics carry one message per simulation step and must never lose
one (the sim waits for the command answering each step, and the recorder must
see every step), so they are RELIABLE with a deep history: a RELIABLE writer
with KEEP_LAST drops samples a slow reader has not acknowledged once its
history is full, and the recorder (writing MCAP in Python) lags the
controllers by hundreds of steps at full lock-step speed; HISTORY_DEPTH covers
a whole landing while keeping memory bounded in long real-time runs. They are
also TRANSIENT_LOCAL, so that a subscriber matched a moment after the first
step still receives it instead of stalling the graph. One-shot data (the scenario, each node's parameters,
the run's result) are RELIABLE + TRANSIENT_LOCAL, depth 1 per writer: late
joiners such as a recorder or `ros2 topic echo` get them. `/clock` is
published RELIABLE so that a recorder sees every tick; the nodes' own
sim-time subscriptions are best effort and stay compatible.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

HISTORY_DEPTH = 5000     # steps (100 s at 50 Hz)
LOCK_STEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_MANY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class Topic:
    name: str
    type_name: str          # "pkg/msg/Type"
    qos: QoSProfile         # publisher QoS (subscribers use the same)

    @property
    def msg_type(self):
        package, _, name = self.type_name.split("/")
        return getattr(importlib.import_module(f"{package}.msg"), name)


CLOCK_TOPIC = Topic("/clock", "rosgraph_msgs/msg/Clock", CLOCK)
SCENARIO = Topic("/acls/scenario", "std_msgs/msg/String", LATCHED)             # YAML of the scenario's file form
PARAMETERS = Topic("/acls/parameters", "std_msgs/msg/String", LATCHED_MANY)    # YAML {node: ..., parameters: {...}}
UAV_STATE = Topic("/acls/uav_state", "acls_msgs/msg/UavState", LOCK_STEP)
DECK_STATE = Topic("/acls/deck_state", "acls_msgs/msg/DeckState", LOCK_STEP)
GUIDANCE = Topic("/acls/guidance", "acls_msgs/msg/GlideSlopeGuidance", LOCK_STEP)
LQTI_COMMAND = Topic("/acls/lqti/command", "acls_msgs/msg/ControlCommand", LOCK_STEP)
MPC_COMMAND = Topic("/acls/mpc/command", "acls_msgs/msg/ControlCommand", LOCK_STEP)
MPC_DIAGNOSTICS = Topic("/acls/mpc/diagnostics", "acls_msgs/msg/MpcDiagnostics", LOCK_STEP)
COMMAND = Topic("/acls/command", "acls_msgs/msg/ControlCommand", LOCK_STEP)    # the supervisor's choice, flown by the sim
SUPERVISOR_STATUS = Topic("/acls/supervisor/status", "acls_msgs/msg/SupervisorStatus", LOCK_STEP)
TOUCHDOWN = Topic("/acls/touchdown", "acls_msgs/msg/TouchdownResult", LATCHED)

RUN_TOPICS = (CLOCK_TOPIC, SCENARIO, PARAMETERS, UAV_STATE, DECK_STATE, GUIDANCE, LQTI_COMMAND, MPC_COMMAND,
              MPC_DIAGNOSTICS, COMMAND, SUPERVISOR_STATUS, TOUCHDOWN)
