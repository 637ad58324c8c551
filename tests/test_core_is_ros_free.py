"""The mathematics and the tools on recordings stay free of ROS: no core module imports rclpy, a message package
or the ROS layer (the nodes, the shared node framework, the launcher), so they run, and are tested, without ROS."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"
PACKAGES = ("acls_sim", "acls_control", "acls_graph", "acls_report", "acls_tools")
# The ROS layer, by path inside src/<package>/: the node wrappers, the rclpy node framework, the launcher; and the
# command-line entry points that start ROS: the replay node, a campaign case rerun through the node graph
# (`campaign rerun --graph`) and a campaign's landings flown through it (`campaign run --graph`: its worker entry
# point starts graphs, lazily; a campaign otherwise flies the ROS-free runner).
ROS_LAYER = ("acls_sim/nodes/", "acls_control/nodes/", "acls_graph/node/", "acls_bringup/launcher/",
             "acls_graph/recording/recorder_node.py", "acls_graph/recording/replay_node.py",
             "acls_graph/live/live_view_node.py")
ROS_ENTRY_POINTS = ("acls_graph/replay.py", "acls_tools/campaign/rerun.py", "acls_tools/campaign/graph_cases.py")
ROS = ("rclpy", "rosgraph_msgs", "std_msgs", "builtin_interfaces", "rcl_interfaces", "acls_msgs", "rosidl",
       "mcap_ros2")
ROS_LAYER_MODULES = tuple(p.rstrip("/").removesuffix(".py").replace("/", ".") for p in ROS_LAYER)


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts[1:]          # src/<package>/<package>/...
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def in_ros_layer(path: Path) -> bool:
    inside = path.relative_to(SRC).as_posix().split("/", 1)[1]       # "<package>/..."
    return inside.startswith(ROS_LAYER) or inside in ROS_ENTRY_POINTS


CORE_MODULES = [p for pkg in PACKAGES for p in sorted((SRC / pkg / pkg).rglob("*.py")) if not in_ros_layer(p)]


def imported_modules(path: Path) -> set[str]:
    """Every module the source imports (also inside functions), relative imports resolved."""
    name = module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    modules = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            modules.add(module)
            modules.update(f"{module}.{alias.name}" for alias in node.names)    # `from pkg import submodule`
    return modules


def is_ros(module: str) -> bool:
    return (module.split(".")[0] in ROS
            or any(module == layer or module.startswith(layer + ".") for layer in ROS_LAYER_MODULES))


def test_the_core_covers_the_cores_and_the_ros_free_parts_of_acls_graph():
    names = {module_name(p) for p in CORE_MODULES}
    assert {"acls_sim.uav", "acls_sim.outcome", "acls_control.mpc", "acls_control.runner",
            "acls_control.step_answers", "acls_graph.topics", "acls_graph.spec", "acls_graph.recording",
            "acls_graph.recording.replay", "acls_report", "acls_tools.campaign.engine"} <= names, sorted(names)
    assert not any(n.startswith(("acls_graph.node", "acls_sim.nodes", "acls_control.nodes")) for n in names)


def test_core_sources_import_no_ros_package_and_no_part_of_the_ros_layer():
    found = {str(p.relative_to(SRC)): sorted(m for m in imported_modules(p) if is_ros(m)) for p in CORE_MODULES}
    assert not {path: ros for path, ros in found.items() if ros}


def test_importing_the_core_and_flying_loads_no_ros_module():
    modules = [module_name(p) for p in CORE_MODULES if p.name != "__main__.py"]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + "from acls_control.runner import fly\nfrom acls_sim.scenario import shipped_scenario\n"
            + "fly(shipped_scenario('paper'))\n"
            + f"layer = {ROS_LAYER_MODULES!r}\n"
            + f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {ROS!r} or m in layer\n"
            + "             or m.startswith(tuple(name + '.' for name in layer)))\n"
            + "assert not bad, bad\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr + result.stdout
