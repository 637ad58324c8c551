# The paper's scenario in the air behind a carrier: 30 kt of wind over deck (all of it the ship's 30 kt),
# the MIL-F-8785C 3.7.4 components the paper's deck can drive (free air, burble, random wake: the paper's
# heave model has no pitch, so the periodic component is refused).
# SI units; angles in degrees in this file (radians inside the code).
name: paper_airwake
uav:
  x: 1000.0            # m, initial horizontal position (flies toward -x)
  altitude: 80.0       # m, initial height; the paper prints 800 m but its Figs. 5 and 7 fit 80 m (reading)
carrier:
  x: 0.0               # m, touchdown point at the start
  heave: 5.0           # m, initial heave z_C
  heave_rate: 2.0      # m/s, initial heave rate
  ship_speed: 15.43    # m/s (30 kt) toward -x
  heave_input: 0.0     # u_s, held constant
  heave_gain: 0.6      # g of G_s(s) = g s / (s^2 + a s + d)
  heave_damping: 0.06  # a, 1/s
  heave_stiffness: 0.36  # d, 1/s^2 (omega_0 = 0.6 rad/s)
simulation:
  time_step: 0.02      # s (50 Hz, forward Euler)
  max_time: 120.0      # s, the run is aborted without touchdown after this
  seed: 0
controller:
  kind: lqti+mpc       # lqti | lqti+mpc
  glide_slope_deg: 3.0 # deg, gamma_R
  final_phase_time_to_go: 6.0  # s, MPC takes over at t_go <= this
  mpc_horizon: 2.0     # s, Te
  mpc_prediction_step: 0.2  # s, Ts_p (N = Te / Ts_p + 1 = 11)
  mpc_terminal_weight: 10.0  # p_d
  mpc_shrinking_horizon: true  # horizon ends at the predicted touchdown once it is inside Te
  mpc_throttle_min: 0.7  # throttle floor in the final phase (bolter margin)
wave_off:
  window_enabled: false          # off for the paper runs, so that Table 2 stays comparable
  window_start_time_to_go: 12.5  # s
  window_end_time_to_go: 1.5     # s (inside it the landing is committed)
  vertical_window: 5.0           # m, allowed |glide-slope deviation| inside the window
  stale_wave_off_time: 2.0       # s of sim time without a valid command before waving off
  max_mpc_failures: 10           # consecutive unsolved MPC steps before waving off
  wave_off_duration: 5.0         # s of climb-out flown before the run ends
  wave_off_pitch_deg: 10.0       # deg, pitch attitude held in the climb-out
air:
  wind_over_deck: 15.43  # m/s (30 kt) relative to the ship, over the bow
  direction_deg: 0.0
  free_air: true       # 3.7.4.1
  burble: true         # 3.7.4.2, Fig. 12 (from a centre of pitch the carrier preset's lever arm forward)
  periodic: false      # 3.7.4.3 needs the ship's pitch, which the paper's heave model does not have
  random_wake: true    # 3.7.4.4, Fig. 13
  dryden: "off"        # 3.7.3 is the land approach's turbulence: 3.7.4.1's free air is the carrier model's own,
                       # and both on would count it twice (`light` on top makes a stress case)
  seed: 30
