# recorder parameters (ROS 2 params file).
recorder:
  ros__parameters:
    use_sim_time: true
    output: run.mcap             # path of the MCAP file written (the launcher gives each run its own directory)
    exit_when_complete: false    # finish the file and exit once the run's end is recorded (the launcher sets true)
