# acls_node parameters (ROS 2 params file): the field's ACLS baseline (acls_control.acls_baseline),
# hosted by the generic controller node. Gains tuned on the linear model (acls_control.acls_baseline_tuning).
acls_node:
  ros__parameters:
    use_sim_time: true
    glide_path_gain: 0.45                   # 1/s, K_h: altitude rate per m of height error
    glide_path_integral_gain: 0.03          # 1/s^2, K_hi, on the height error's integral
    sink_rate_limit: 3.0                    # m/s, largest altitude-rate correction about the glide path's sink rate
    glide_path_capture_band: 2.0            # m, the height error's integral runs only within this of the glide path (no wind-up in the capture)
    vertical_acceleration_limit: 2.5        # m/s^2, largest change rate of the altitude-rate command (which starts from the UAV's own climb rate)
    command_period: 0.1                     # s, ship-side update, held in between (10 Hz)
    link_delay: 0.2                         # s, radar, computer and data link delay from the measurement to the aircraft
    path_gain: 4.0                          # rad/rad, K_g: pitch command per rad of path error
    path_integral_gain: 1.0                 # 1/s, K_gi, on the path error's integral
    pitch_command_limit_deg: 10.0           # deg, largest pitch command away from the trim pitch
    pitch_gain: 4.0                         # rad/rad, K_theta: elevator per rad of pitch error
    pitch_rate_gain: 1.5                    # s, K_q: elevator per rad/s of pitch rate
    apc_alpha_gain: 4.44                    # 1/rad, throttle per rad of angle of attack above the trim
    apc_alpha_integral_gain: 0.317          # 1/(rad s), on its integral
    apc_cross_feed_gain: -0.644             # 1/rad, throttle per rad of washed-out elevator (negative: this airframe's elevator adds speed)
    apc_washout_time: 10.0                  # s, T_w of the cross-feed's washout
    throttle_rate_limit: 0.2                # 1/s, throttle fraction per s
    dmc_enabled: true                       # add deck motion compensation near the deck
    dmc_start_time_to_go: 12.5              # s, DMC fades in from this time to go
    dmc_fade_time: 2.5                      # s, ramp of the DMC's weight from 0 to 1
    dmc_natural_frequency: 0.647            # rad/s, w_n of the DMC filter
    dmc_damping: 0.421                      # z of the DMC filter
    dmc_roll_off: 0.3                       # s, tau_f of the DMC filter's double roll-off
    freeze_enabled: false                   # freeze the altitude-rate command near the deck
    freeze_time_to_go: 1.5                  # s, the command is frozen from this time to go
    burble_feed_forward: false              # fly about the trim that holds the path in the steady burble
