"""acls_control: guidance, the LQTI and MPC landing controllers, the supervisor and the closed-loop runner,
free of ROS."""
