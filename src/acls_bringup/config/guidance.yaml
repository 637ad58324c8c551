# guidance_node parameters (ROS 2 params file). The glide-slope angle comes from the scenario.
guidance_node:
  ros__parameters:
    use_sim_time: true
