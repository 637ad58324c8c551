"""acls_tools: what researchers run over many landings, around the graph and the runner.

`campaign` (Monte Carlo campaigns through the ROS-free runner or the node graph, on a process pool or Dask; rerun
of one case), `reproduce` (the paper's Table 2 and the sweep) and `validate` (scenario files and campaign specs
checked, every error at once, nothing flown). The run report of one landing is its own package, acls_report,
because the launcher writes it after each run and campaigns launch graphs: tools -> bringup -> report keeps the
package graph acyclic.
"""
