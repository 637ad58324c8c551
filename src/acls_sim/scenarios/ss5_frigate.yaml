# The paper's approach onto a ship in a random sea: SS5, head seas, 15 kn, the frigate preset.
# SI units; angles in degrees in this file (radians inside the code).
name: ss5_frigate
uav:
  x: 1000.0            # m, initial horizontal position (flies toward -x)
  altitude: 80.0       # m, initial height (as the paper scenario)
carrier:
  x: 0.0               # m, touchdown point at the start
  ship_speed: 7.72     # m/s (15 kn) toward -x; its heave fields stay 0: the sea moves the deck
simulation:
  time_step: 0.02      # s (50 Hz)
  max_time: 120.0      # s
  seed: 0
controller:
  kind: lqti+mpc
  glide_slope_deg: 3.5             # manned carrier practice's basic angle (3.75-4 deg with more wind over deck); the paper flies 3
  final_phase_time_to_go: 6.0
  mpc_horizon: 2.0
  mpc_prediction_step: 0.2
  deck: predicted                  # guidance and MPC know the deck from its measurement alone
  glide_slope_reference: stabilised   # the approach does not chase each wave; the MPC meets it
wave_off:
  window_enabled: false
sea:
  kind: spectrum
  spectrum: jonswap    # gamma by the DNV rule from Hs and Tp
  sea_state: SS5       # Hs and Tp from the preset table
  heading_deg: 180.0   # head seas
  ship: frigate
  lever_arm: -70.0     # m, touchdown point aft of the centre of gravity
  seed: 5              # wave frequencies and phases
  components: 400
deck_measurement:
  rate_hz: 20.0        # ship motion unit over the data link
  height_noise: 0.05   # m
  rate_noise: 0.05     # m/s
  pitch_noise_deg: 0.1 # deg
  latency: 0.05        # s
  prior_history: 120.0 # s measured before the approach starts (the predictor trusts itself after 90 s)
  seed: 105
