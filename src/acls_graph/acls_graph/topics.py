"""The graph's topic table: every topic's name, message type, stamping, QoS and role, as plain data.

This is the one place a topic is named. Nodes (through `acls_graph.node.qos`),
the recorder, replay, the report and the tests all read it; nothing else types
a topic string or a type name.

Lock-step topics carry one message per simulation step and must never lose
one (the sim waits for the command answering each step, and the recorder must
see every step), so they are RELIABLE with a deep history: a RELIABLE writer
with KEEP_LAST drops samples a slow reader has not acknowledged once its
history is full, and the recorder (writing MCAP in Python) lags the
controllers by hundreds of steps at full lock-step speed; HISTORY_DEPTH covers
a whole landing while keeping memory bounded in long real-time runs. They are
also TRANSIENT_LOCAL, so that a subscriber matched a moment after the first
step still receives it instead of stalling the graph. One-shot data (the
scenario, each node's parameters, the run's result) are RELIABLE +
TRANSIENT_LOCAL, depth 1 per writer: late joiners such as a recorder or
`ros2 topic echo` get them. `/clock` is published RELIABLE so that a recorder
sees every tick; the nodes' own sim-time subscriptions are best effort and
stay compatible.

A node is judged to be still there by DDS liveliness. Each answer a node is
judged by (JUDGED: guidance, LQTI command, MPC diagnostics, deck prediction,
the supervisor's command) has a companion topic (`liveliness_topic`) on which
its publisher's process keeps an idle writer offering AUTOMATIC liveliness
with a short lease (PUBLISHER_LEASE): DDS asserts it several times a second
while the process runs, and the judges request a longer lease there (the
`liveliness_lease` parameter). The answers themselves carry no lease: a
reader requesting one does DDS work on every message.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

HISTORY_DEPTH = 5000     # steps (100 s at 50 Hz)
PUBLISHER_LEASE = 1.0    # s, liveliness lease lock-step publishers offer (DDS asserts them every 2/3 of it)


class Role(enum.Enum):
    CLOCK = "clock"            # sim time, one tick per step
    LOCK_STEP = "lock_step"    # one message per step, stamped with the step's sim time
    ONE_SHOT = "one_shot"      # latched, once per run (or once per node)
    LIVELINESS = "liveliness"  # no messages: its writer's DDS liveliness stands for a judged topic's publisher


@dataclass(frozen=True)
class Qos:
    """A QoS profile as values (rosbag2's words), mapped to rclpy only inside nodes."""

    depth: int
    reliability: str = "reliable"        # "reliable" | "best_effort"
    durability: str = "volatile"         # "volatile" | "transient_local"
    history: str = "keep_last"           # "keep_last" | "keep_all"
    liveliness_lease: float | None = None    # s, AUTOMATIC liveliness lease; None: none (infinite)


LOCK_STEP_QOS = Qos(HISTORY_DEPTH, durability="transient_local")
LIVELINESS_QOS = Qos(1, liveliness_lease=PUBLISHER_LEASE)
LATCHED_QOS = Qos(1, durability="transient_local")
LATCHED_MANY_QOS = Qos(50, durability="transient_local")    # one latched message per node
CLOCK_QOS = Qos(HISTORY_DEPTH)


def split_type(type_name: str) -> tuple[str, str, str]:
    """("pkg", "msg", "Type") of "pkg/msg/Type" (or "pkg/Type"): the one parser of a type name."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise ValueError(f"message type {type_name!r}: expected 'pkg/msg/Type' or 'pkg/Type'")


@dataclass(frozen=True)
class Topic:
    name: str
    type_name: str          # "pkg/msg/Type"
    qos: Qos                # publisher QoS (subscribers use the same)
    role: Role
    stamped: bool = True    # the message begins with a std_msgs/Header (or, for /clock, a Time)
    judged: bool = False    # its sender is judged by liveliness on it, besides JUDGED (a controller kind's answer)

    @property
    def lock_step(self) -> bool:
        return self.role is Role.LOCK_STEP


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", CLOCK_QOS, Role.CLOCK)
SCENARIO = Topic("/acls/scenario", "std_msgs/msg/String", LATCHED_QOS, Role.ONE_SHOT, stamped=False)  # YAML
PARAMETERS = Topic("/acls/parameters", "std_msgs/msg/String", LATCHED_MANY_QOS, Role.ONE_SHOT,
                   stamped=False)    # YAML {node: ..., parameters: {...}}
UAV_STATE = Topic("/acls/uav_state", "acls_msgs/msg/UavState", LOCK_STEP_QOS, Role.LOCK_STEP)
DECK_STATE = Topic("/acls/deck_state", "acls_msgs/msg/DeckState", LOCK_STEP_QOS, Role.LOCK_STEP)
AIR = Topic("/acls/air", "acls_msgs/msg/AirState", LOCK_STEP_QOS, Role.LOCK_STEP)    # with an air section only
GUIDANCE = Topic("/acls/guidance", "acls_msgs/msg/GlideSlopeGuidance", LOCK_STEP_QOS, Role.LOCK_STEP)


def controller_command(kind: str, judged: bool = False) -> Topic:
    """The command topic of a controller kind (`acls_graph.controllers`): /acls/<kind>/command."""
    return Topic(f"/acls/{kind}/command", "acls_msgs/msg/ControlCommand", LOCK_STEP_QOS, Role.LOCK_STEP,
                 judged=judged)


def controller_status(kind: str) -> Topic:
    """The status topic of a controller kind hosted by the generic node that may have no command for a step
    (its `ControllerKind.status_topic`): /acls/<kind>/status, before its command; its sender is judged on it."""
    return Topic(f"/acls/{kind}/status", "acls_msgs/msg/ControllerStatus", LOCK_STEP_QOS, Role.LOCK_STEP,
                 judged=True)


LQTI_COMMAND = controller_command("lqti")
MPC_COMMAND = controller_command("mpc")
MPC_DIAGNOSTICS = Topic("/acls/mpc/diagnostics", "acls_msgs/msg/MpcDiagnostics", LOCK_STEP_QOS, Role.LOCK_STEP)
COMMAND = Topic("/acls/command", "acls_msgs/msg/ControlCommand", LOCK_STEP_QOS,
                Role.LOCK_STEP)       # the supervisor's choice, flown by the sim
SUPERVISOR_STATUS = Topic("/acls/supervisor/status", "acls_msgs/msg/SupervisorStatus", LOCK_STEP_QOS,
                          Role.LOCK_STEP)
DECK_MEASUREMENT = Topic("/acls/deck/measurement", "acls_msgs/msg/DeckMeasurement", LOCK_STEP_QOS, Role.LOCK_STEP)
DECK_PREDICTION = Topic("/acls/deck/prediction", "acls_msgs/msg/DeckPrediction", LOCK_STEP_QOS, Role.LOCK_STEP)
TOUCHDOWN = Topic("/acls/touchdown", "acls_msgs/msg/TouchdownResult", LATCHED_QOS, Role.ONE_SHOT)

RUN_TOPICS = (CLOCK, SCENARIO, PARAMETERS, UAV_STATE, DECK_STATE, AIR, DECK_MEASUREMENT, DECK_PREDICTION, GUIDANCE,
              LQTI_COMMAND, MPC_COMMAND, MPC_DIAGNOSTICS, COMMAND, SUPERVISOR_STATUS, TOUCHDOWN)
BY_NAME = {t.name: t for t in RUN_TOPICS}
# the controllers' answers to the states: a run's recording ends them at the result's step
CONTROLLER_TOPICS = (DECK_PREDICTION, GUIDANCE, LQTI_COMMAND, MPC_COMMAND, MPC_DIAGNOSTICS, COMMAND)
# the answers whose senders are judged by liveliness (see the module docstring)
JUDGED = frozenset(t.name for t in (GUIDANCE, LQTI_COMMAND, MPC_DIAGNOSTICS, DECK_PREDICTION, COMMAND))


def liveliness_topic(topic: Topic) -> Topic | None:
    """The companion of a judged topic, whose idle writer's liveliness stands for the topic's publisher; None
    for a topic nobody is judged by."""
    if topic.name not in JUDGED and not topic.judged:
        return None
    return Topic(f"{topic.name}/alive", "std_msgs/msg/Empty", LIVELINESS_QOS, Role.LIVELINESS, stamped=False)
