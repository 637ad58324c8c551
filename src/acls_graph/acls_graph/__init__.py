"""acls_graph: what every node and tool of the landing graph shares.

`topics` (the topic table, plain data), `spec` (declared, range-checked
settings), `recording` (the run bag: MCAP + rosbag2 metadata, written and
read without ROS) and, for rclpy nodes only, `node` (QoS mapping, parameters,
the node runtime).
"""
