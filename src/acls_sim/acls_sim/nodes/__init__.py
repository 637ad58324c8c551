"""ROS 2 nodes of acls_sim: thin wrappers over the plant core."""
