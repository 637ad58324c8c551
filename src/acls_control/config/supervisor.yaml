# supervisor_node parameters (ROS 2 params file). The switch time to go, the controller and the
# wave-off limits come from the scenario (controller and wave_off sections).
supervisor_node:
  ros__parameters:
    use_sim_time: true
    answer_timeout: 0.5      # s of WALL time to wait for a step's answers before taking them as missing
                             # (in lock-step, sim time stands still while the graph waits)
    startup_timeout: 3.0     # s of WALL time, the same for a sender not heard from yet (still connecting)
