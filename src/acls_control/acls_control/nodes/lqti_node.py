"""lqti_node: the LQ tracker with integral flying the glide slope, hosted by the generic controller node.

The node `controller_node` is for every registered kind (`acls_control.nodes.controller_node`); this module
only keeps the LQTI's own executable and class name (`ros2 run acls_control lqti_node`, its params file
`config/lqti.yaml`).
"""
from __future__ import annotations

from acls_control.controllers import LQTI_SETTINGS, lqti_config_from
from acls_graph.node.runtime import run_node

from .controller_node import ControllerNode

SETTINGS = LQTI_SETTINGS
__all__ = ["SETTINGS", "LqtiNode", "lqti_config_from", "main"]


class LqtiNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__("lqti", **kwargs)
        self.config = lqti_config_from(self.params)


def main(args=None) -> int:
    return run_node(LqtiNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
