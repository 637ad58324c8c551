"""acls_bringup: bringing up the landing graph, the ros2/demos way.

`launcher` (the whole graph: one process per node or one process, to touchdown, recorded and reported) and, as
package data, every shipped node's params file (`config/`, installed to `share/acls_bringup/config/`) and
`compose.yaml` (each node a Docker Compose service with its params file). The nodes themselves live with their
cores (acls_sim, acls_control, acls_graph).
"""
