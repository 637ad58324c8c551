"""The mathematics stays free of ROS: no core module imports rclpy or a message package."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"
# Command-line entry points that start ROS on purpose (the graph's launcher and the bag replay); everything
# else at the packages' top level is core (the nodes live in the nodes/ subpackages).
ROS_ENTRY_POINTS = ("launcher", "replay")
CORE_MODULES = [p for pkg in ("acls_sim", "acls_control") for p in sorted((SRC / pkg / pkg).glob("*.py"))
                if p.stem not in ROS_ENTRY_POINTS]
ROS = ("rclpy", "rosgraph_msgs", "std_msgs", "builtin_interfaces", "acls_msgs", "rosidl", "mcap_ros2")


def imported_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_core_sources_import_no_ros_package():
    assert len(CORE_MODULES) >= 8
    for path in CORE_MODULES:
        assert not imported_names(path) & set(ROS), path


def test_importing_the_core_and_flying_loads_no_ros_module():
    modules = [f"{p.parent.name}.{p.stem}" for p in CORE_MODULES if p.stem != "__init__"]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + "from acls_control.runner import fly\nfrom acls_sim.scenario import shipped_scenario\n"
            + "fly(shipped_scenario('paper'))\n"
            + f"bad = [m for m in sys.modules if m.split('.')[0] in {ROS!r}]\nprint(bad)\nassert not bad\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr + result.stdout
