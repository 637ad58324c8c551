# sim_node parameters (ROS 2 params file). Units: SI.
sim_node:
  ros__parameters:
    use_sim_time: true
    scenario: paper          # shipped scenario name, or path of a scenario YAML file
    controller: scenario     # scenario | lqti | lqti+mpc ('scenario' keeps the scenario's choice)
    lock_step: true          # step only when the command answering the last state has arrived
    real_time_factor: 1.0    # real-time mode only: sim seconds per wall second, [0.01, 100]
    min_subscribers: 1       # lock-step start waits for this many UAV-state subscribers (the launcher sets it)
    liveliness_lease: 5.0    # s of WALL time the supervisor may go without asserting its DDS liveliness before it is
                             # lost and the run aborted (a pause shorter than that changes nothing); 0: unlimited
