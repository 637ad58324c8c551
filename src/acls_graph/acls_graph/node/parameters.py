"""ROS parameters from `Setting` declarations: declared with defaults and ranges, checked, and announced.

Every node declares its parameters through `declare_settings`, so a value from
a `config/*.yaml` params file or the command line is checked against the same
declaration as a scenario field, and a bad one stops the node with the
parameter's name and its allowed range. Parameters are read once at start
(they shape the run), so later sets are refused with that reason. The values
are published as YAML on /acls/parameters so that the recorder stores them in
the run's file.

`LOCK_STEP` and `LIVELINESS_LEASE` are the graph-wide settings that more than
one node declares (the sim and the supervisor), declared here once. `RUN_ID`
is declared by every node, as use_sim_time is: the launcher gives all the
nodes of a run the same one, and a node with a run id takes only its own run's
lock-step messages (`acls_graph.node.domain`).
"""
from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import yaml
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from std_msgs.msg import String

from acls_graph.spec import REQUIRED, Setting, SpecError
from acls_graph.topics import PARAMETERS, PUBLISHER_LEASE

from .domain import run_frame
from .qos import topic_qos


class ParameterError(ValueError):
    """A node parameter outside its declaration; the message names the node, the parameter and the range."""


LOCK_STEP = Setting("lock_step", bool, True,
                    doc="lock-step: the sim advances only when the command answering the last state has arrived, "
                        "and the supervisor waits for every live node's answer; false: real time (late is missing)")
LIVELINESS_LEASE = Setting(
    "liveliness_lease", float, 5.0, 0.0, 3600.0, unit="s",
    doc=f"wall time a judged node may go without asserting its DDS liveliness (its publishers do every "
        f"{2 * PUBLISHER_LEASE / 3:.2g} s while it runs) before it is taken as lost: a pause or a slow step "
        f"shorter than that changes nothing; 0: unlimited, never lost (debugging); else at least "
        f"{PUBLISHER_LEASE:g} s, the publishers' own lease")


RUN_ID = Setting("run_id", str, "",
                 doc="the run this node belongs to: its lock-step messages' header.frame_id is 'world_<run_id>', "
                     "and messages of another frame (another graph on the same DDS domain) are ignored and counted; "
                     "empty: 'world', and every message is taken (a node started by hand)")


def liveliness_lease(node: Node, value: float) -> float | None:
    """The lease a judging subscription requests (None: unlimited), from a checked LIVELINESS_LEASE value."""
    if value == 0.0:
        return None
    if value < PUBLISHER_LEASE:      # DDS would refuse to match: a reader's lease must not be below the writer's
        raise ParameterError(f"{node.get_name()}: parameter {LIVELINESS_LEASE.name}: got {value!r}; allowed: 0 "
                             f"(unlimited) or at least {PUBLISHER_LEASE:g} s")
    return value


def _descriptor(setting: Setting) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=f"{setting.doc} ({setting.allowed()})".strip(),
                                     additional_constraints=setting.allowed())
    if setting.kind is float:
        # A float written as 10 in a params file arrives as an integer: accept both types and leave the
        # type and range check to Setting.check (rclpy's float range would refuse the integer).
        descriptor.dynamic_typing = True
    elif setting.kind is int and setting.minimum is not None and setting.maximum is not None:
        descriptor.integer_range = [IntegerRange(from_value=int(setting.minimum), to_value=int(setting.maximum),
                                                 step=1)]
    return descriptor


def declare_settings(node: Node, settings: Iterable[Setting]) -> dict[str, Any]:
    """Declare, read and check the node's parameters (and RUN_ID); ParameterError names the bad one."""
    settings = tuple(settings)
    values = {setting.name: declare_setting(node, setting) for setting in settings}
    names = {s.name for s in settings}
    if RUN_ID.name not in names and not node.has_parameter(RUN_ID.name):
        run_id = declare_setting(node, RUN_ID)
        node.__dict__["run_id"] = run_id
        node.__dict__["run_frame"] = run_frame(run_id) if run_id else None    # read by qos.subscription
        names.add(RUN_ID.name)
    # rclpy ignores overrides nobody declares; a misspelt parameter in a params file would silently
    # leave the default in force, so it is an error here (rclpy keeps them in _parameter_overrides).
    standard = {"use_sim_time", "start_type_description_service"}
    unknown = sorted(k for k in getattr(node, "_parameter_overrides", {})
                     if k not in names and k not in standard and not k.startswith("qos_overrides.")
                     and not node.has_parameter(k))
    if unknown:
        raise ParameterError(f"{node.get_name()}: unknown parameter {unknown[0]}; allowed: "
                             + ", ".join(sorted(names | {"use_sim_time"})))

    def refuse(params) -> SetParametersResult:
        for p in params:
            if p.name in names:
                return SetParametersResult(successful=False,
                                           reason=f"{p.name} is read at start; restart the node to change it")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(refuse)
    return values


def declare_setting(node: Node, setting: Setting) -> Any:
    """Declare one parameter and return its checked value (ParameterError names it)."""
    default = setting.default if setting.default is not REQUIRED else None
    if setting.kind is int and default is not None:
        default = int(default)
    try:
        param = node.declare_parameter(setting.name, default, _descriptor(setting))
    except Exception as error:   # rclpy's range and type exceptions carry no common base
        raise ParameterError(f"{node.get_name()}: parameter {setting.name}: {error}; "
                             f"allowed: {setting.allowed()}") from None
    value = param.value
    if setting.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    try:
        return setting.check(value)
    except SpecError as error:
        raise ParameterError(f"{node.get_name()}: parameter {error}") from None


def announce_parameters(node: Node, values: dict[str, Any]):
    """Publish the node's checked parameters (latched) for the run's recording; returns the publisher."""
    publisher = node.create_publisher(String, PARAMETERS.name, topic_qos(PARAMETERS))
    text = yaml.safe_dump({"node": node.get_fully_qualified_name(), "parameters": values}, sort_keys=True)
    publisher.publish(String(data=text))
    return publisher
