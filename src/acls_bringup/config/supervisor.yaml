# supervisor_node parameters (ROS 2 params file). The switch time to go, the controller and the
# wave-off limits come from the scenario (controller and wave_off sections).
supervisor_node:
  ros__parameters:
    use_sim_time: true
    lock_step: true          # wait for every live node's answer (the launcher sets it with the sim's)
    liveliness_lease: 5.0    # s of WALL time a controller may go without asserting its DDS liveliness before it is
                             # lost (a pause shorter than that changes nothing); 0: unlimited (debugging)
    real_time_answer_timeout: 0.1   # s of WALL time, real time only: a later answer is missing
