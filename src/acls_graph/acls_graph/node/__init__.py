"""The rclpy side of the shared framework: QoS profiles of the topic table, parameters, the node runtime."""
