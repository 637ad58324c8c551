"""The graph as data: which nodes a run needs, where each one's params file is, and what the launcher sets on top.

`NodeSpec` names a node's package, installed executable, Python class and
params file; `graph_nodes` picks the nodes a scenario flies with: a
controller kind's node comes from its registry entry (`controller_spec`:
the generic `controller_node` hosting the kind, or the kind's own node). Params files
are read and checked against the node's own declarations (its module's
`SETTINGS`) here, before anything is started, so that a bad one stops the
launch with the file, the parameter and its allowed range. `GraphPlan` is all
of that for one run, handed to either way of running it (`processes`,
`single_process`).
"""
from __future__ import annotations

import functools
import importlib
import importlib.resources
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acls_control.configuration import supervisor_config
from acls_graph import controllers
from acls_graph.loader import LoadError, load_yaml
from acls_graph.spec import SpecError
from acls_sim.scenario import Scenario

# every shipped node's params file lives in this package, the ros2/demos "bringup" way (`ros2 run <package>
# <executable> --ros-args --params-file $(this package's share)/config/<file>`)
PARAMS_PACKAGE = "acls_bringup"
PARAMS_DIR = "config"


class LaunchError(RuntimeError):
    """The graph could not fly the run (a bad params file, a node failed to start or died, or a timeout)."""


@dataclass(frozen=True)
class NodeSpec:
    name: str            # the node's name (and its section in the params file)
    package: str
    executable: str      # installed in lib/<package>/ (what `ros2 run` starts)
    module: str          # Python module of the node class; its SETTINGS declare the parameters
    class_name: str
    config: str | None   # its params file in PARAMS_DIR (None: the settings' defaults)
    reads_uav_state: bool = True     # the sim's lock-step start waits for every such subscriber
    kind: str | None = None          # the controller kind it hosts, if a controller node

    def node_class(self):
        cls = getattr(importlib.import_module(self.module), self.class_name)
        return functools.partial(cls, kind=self.kind) if self.hosted else cls

    @property
    def hosted(self) -> bool:
        """Whether it is the generic controller node (given its kind), not a kind's own node."""
        return self.kind is not None and self.executable == "controller_node"

    def settings(self) -> dict:
        own = importlib.import_module(self.module).SETTINGS
        kind = () if self.kind is None else controllers.kind(self.kind).load_settings()
        return {s.name: s for s in (*own, *kind)}


SIM = NodeSpec("sim_node", "acls_sim", "sim_node", "acls_sim.nodes.sim_node", "SimNode", "sim.yaml",
               reads_uav_state=False)
DECK_PREDICTOR = NodeSpec("deck_predictor_node", "acls_control", "deck_predictor_node",
                          "acls_control.nodes.deck_predictor_node", "DeckPredictorNode", "deck_predictor.yaml",
                          reads_uav_state=False)
GUIDANCE = NodeSpec("guidance_node", "acls_control", "guidance_node", "acls_control.nodes.guidance_node",
                    "GuidanceNode", "guidance.yaml")
SUPERVISOR = NodeSpec("supervisor_node", "acls_control", "supervisor_node", "acls_control.nodes.supervisor_node",
                      "SupervisorNode", "supervisor.yaml")
RECORDER = NodeSpec("recorder", "acls_graph", "recorder", "acls_graph.recording.recorder_node", "RecorderNode",
                    "recorder.yaml")
LIVE_VIEW = NodeSpec("live_view", "acls_graph", "live_view", "acls_graph.live.live_view_node", "LiveViewNode",
                     "live_view.yaml", reads_uav_state=False)    # subscribes only while a viewer watches


def controller_spec(name: str) -> NodeSpec:
    """The node of a registered controller kind: its own node, or the generic one hosting it."""
    kind = controllers.kind(name)
    module, _, class_name = kind.node.partition(":")
    return NodeSpec(f"{name}_node", "acls_control", module.rsplit(".", 1)[-1], module, class_name, kind.config,
                    kind=name)


LQTI, MPC = controller_spec("lqti"), controller_spec("mpc")
# the nodes acls ships (each with its params file); an outside kind's node is `controller_spec(name)`
NODES = (SIM, DECK_PREDICTOR, GUIDANCE, *(controller_spec(k.name) for k in controllers.BUILT_IN), SUPERVISOR,
         RECORDER, LIVE_VIEW)


def graph_nodes(scenario: Scenario, record: bool, live: bool = False) -> list[NodeSpec]:
    """The nodes that fly the scenario: the deck predictor for a predicted deck, the node of each of its
    controller's kinds, the recorder if recording, the live view if asked for."""
    nodes = [SIM, *((DECK_PREDICTOR,) if scenario.controller.deck == "predicted" else ()), GUIDANCE]
    nodes += [controller_spec(name) for name in supervisor_config(scenario).phases.kinds]
    nodes.append(SUPERVISOR)
    if record:
        nodes.append(RECORDER)
    if live:
        nodes.append(LIVE_VIEW)
    return nodes


def config_path(spec: NodeSpec, config_dir: Path | None = None) -> Path | None:
    """The node's params file: in `config_dir` if given (the user's own), else the one shipped for it; None for a
    controller kind that ships none (its settings' defaults). In `config_dir` every file acls ships must be
    there; an outside kind's (`<kind>.yaml`, or its shipped file's name) is taken from there if it is, else from
    its package."""
    package, _, resource = (spec.config or "").rpartition(":")
    if config_dir is not None:
        path = Path(config_dir) / (resource or f"{spec.kind}.yaml")
        if path.is_file() or (spec.config is not None and not package):
            return path
    if spec.config is None:
        return None
    if package:                 # shipped in an outside kind's own Python package
        return Path(str(importlib.resources.files(package).joinpath(resource)))
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(PARAMS_PACKAGE)) / PARAMS_DIR / spec.config


def config_parameters(spec: NodeSpec, config_dir: Path | None = None) -> dict:
    """The node's parameters from its params file, checked against its declarations (LaunchError naming them)."""
    path = config_path(spec, config_dir)
    if path is None:
        return {}
    try:
        data = load_yaml(path, "params file") or {}
        params = dict((data.get(spec.name) or {}).get("ros__parameters") or {})
    except LoadError as error:
        raise LaunchError(str(error)) from None
    except (AttributeError, TypeError, ValueError):
        raise LaunchError(f"{path}: not a params file (expected {spec.name}: ros__parameters: a mapping of "
                          "parameter names to values)") from None
    settings = spec.settings()
    for key, value in params.items():
        if key == "use_sim_time":
            continue
        if key not in settings:
            raise LaunchError(f"{path}: {spec.name}.{key}: unknown parameter; allowed: "
                              + ", ".join(sorted([*settings, "use_sim_time"])))
        try:
            params[key] = settings[key].check(value, prefix=f"{spec.name}.")
        except SpecError as error:
            raise LaunchError(f"{path}: {error}") from None
    return params


def kind_parameters(spec: NodeSpec, kind_params: Mapping[str, Mapping[str, Any]]) -> dict:
    """What `kind_params` sets on a controller node on top of its params file, checked against its kind's
    settings (LaunchError naming `<kind>.<setting>` and what is allowed)."""
    given = dict(kind_params.get(spec.kind, {})) if spec.kind is not None else {}
    settings = {s.name: s for s in controllers.kind(spec.kind).load_settings()} if given else {}
    checked = {}
    for name, value in given.items():
        if name not in settings:
            raise LaunchError(f"{spec.kind}.{name}: unknown setting; allowed: " + ", ".join(sorted(settings)))
        try:
            checked[name] = settings[name].check(value, prefix=f"{spec.kind}.")
        except SpecError as error:
            raise LaunchError(str(error)) from None
    return checked


def node_overrides(spec: NodeSpec, scenario_ref: str, controller: str, lock_step: bool, real_time_factor: float,
                   uav_subscribers: int, mcap: Path | None, liveliness_lease: float | None = None,
                   live_port: int | None = None, live_hold: float = 0.0) -> dict:
    """Parameters the launcher sets on top of the node's params file (the lease, if given, on the nodes that
    judge others' liveliness: the sim and the supervisor; 0 is unlimited)."""
    lease = {} if liveliness_lease is None else {"liveliness_lease": float(liveliness_lease)}
    if spec is SIM:
        return {"scenario": scenario_ref, "controller": controller, "lock_step": lock_step,
                "real_time_factor": real_time_factor, "min_subscribers": uav_subscribers, **lease}
    if spec is SUPERVISOR:
        return {"lock_step": lock_step, **lease}
    if spec is RECORDER:
        return {"output": str(mcap), "exit_when_complete": True}
    if spec is LIVE_VIEW:
        return {"hold": live_hold, **({} if live_port is None else {"port": live_port})}
    return {}


@dataclass(frozen=True)
class GraphPlan:
    """One run's graph, checked and ready to start."""

    scenario: Scenario
    specs: tuple[NodeSpec, ...]
    parameters: dict[str, dict]       # node name -> the params file's parameters (checked)
    overrides: dict[str, dict]        # node name -> what the launcher sets on top
    run_dir: Path
    mcap: Path | None                 # the recording, if the recorder runs
    run_id: str = ""                  # every node's run_id: the run's frame on its messages (acls_graph.node.domain)

    def node_parameters(self, spec: NodeSpec) -> dict:
        """Everything the node gets in one process: its params file, the launcher's overrides, sim time."""
        return {**self.parameters[spec.name], **self.overrides[spec.name], "use_sim_time": True}
