# pd_node parameters (ROS 2 params file), shipped inside the package: the kind's `config`
# ("acls_pd_controller:pd.yaml") names it, so the launcher reads it and `--config-dir DIR` may replace it
# with DIR/pd.yaml. Values equal the settings' defaults (acls_pd_controller.core.SETTINGS), as the runner
# flies them.
pd_node:
  ros__parameters:
    use_sim_time: true
    kp: 0.01          # rad/m, pitch command per metre below the glide slope
    kd: 0.03          # rad s/m, pitch command per m/s of deviation rate
    k_theta: 5.0      # elevator per rad of pitch-attitude error
    k_q: 1.5          # s, elevator per rad/s of pitch rate
    k_speed: 0.05     # s/m, throttle fraction per m/s of speed error
