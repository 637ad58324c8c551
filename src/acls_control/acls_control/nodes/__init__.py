"""ROS 2 nodes of acls_control: thin wrappers over the controller cores."""
