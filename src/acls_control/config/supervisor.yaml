# supervisor_node parameters (ROS 2 params file). The switch time to go and the controller come from
# the scenario.
supervisor_node:
  ros__parameters:
    use_sim_time: true
