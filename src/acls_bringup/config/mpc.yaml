# mpc_node parameters (ROS 2 params file). Horizon, prediction step, terminal weight p_d and the
# throttle floor are scenario options (controller section); these are the remaining weights and
# the OSQP settings.
mpc_node:
  ros__parameters:
    use_sim_time: true
    deviation_weight: 1.0            # q_d on stage glide-slope deviations, 1/m^2
    throttle_increment_weight: 1.0   # per (throttle fraction)^2
    elevator_increment_weight: 10.0  # per rad^2
    eps_abs: 1.0e-6                  # OSQP absolute tolerance
    eps_rel: 1.0e-6                  # OSQP relative tolerance
    max_iter: 4000                   # OSQP iteration limit (an unsolved step is never flown)
