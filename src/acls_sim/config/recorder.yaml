# recorder parameters (ROS 2 params file).
recorder:
  ros__parameters:
    use_sim_time: true
    output: run.mcap         # path of the MCAP file written (the launcher gives each run its own directory)
