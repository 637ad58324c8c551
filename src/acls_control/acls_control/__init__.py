"""acls_control: the control cores (guidance, the deck predictor, LQTI, MPC, the ACLS baseline, the supervisor,
the controller registry's cores), the ROS-free closed-loop runner built from them, and their thin rclpy nodes
(`nodes/`). The cores import no ROS (tests/test_core_is_ros_free.py)."""
