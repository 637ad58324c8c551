# lqti_node parameters (ROS 2 params file): LQR weights of the augmented plant (paper eqs. 23-25).
# State weights on [V_e (m/s), alpha (rad), theta (rad), q (rad/s), d (m), int V_e (m), int d (m s)],
# input weights on [throttle (fraction), elevator (rad)]; each weight is per unit squared.
lqti_node:
  ros__parameters:
    use_sim_time: true
    q_speed: 1.0
    q_alpha: 0.0
    q_theta: 0.0
    q_pitch_rate: 0.0
    q_deviation: 0.1
    q_speed_integral: 0.01
    q_deviation_integral: 0.002
    r_throttle: 10.0
    r_elevator: 1000.0
    anti_windup_time: 1.0    # s, back-calculation time constant of the integrators
    burble_feed_forward: false    # the steady burble at the UAV's range fed forward (with air.burble)
