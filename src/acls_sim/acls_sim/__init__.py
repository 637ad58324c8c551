"""acls_sim: the plant of the landing problem (UAV and carrier deck) and its scenarios, free of ROS."""
