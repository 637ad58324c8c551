# ss5_carrier in the air behind the carrier: 30 kt of wind over deck (the ship's 15 kn and 15 kn of wind),
# every MIL-F-8785C 3.7.4 component on (free air, burble, periodic locked to the ship's pitch, random wake;
# no Dryden on top, which would count the turbulence twice).
# SI units; angles in degrees in this file (radians inside the code).
name: ss5_carrier_airwake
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
  ship: carrier
  lever_arm: -100.0    # m, touchdown point aft of the centre of gravity
  seed: 15             # wave frequencies and phases
  components: 400
deck_measurement:
  rate_hz: 20.0        # ship motion unit over the data link
  height_noise: 0.05   # m
  rate_noise: 0.05     # m/s
  pitch_noise_deg: 0.1 # deg
  latency: 0.05        # s
  prior_history: 120.0 # s measured before the approach starts (the predictor trusts itself after 90 s)
  seed: 115
air:
  wind_over_deck: 15.43  # m/s (30 kt) relative to the ship, over the bow
  direction_deg: 0.0
  free_air: true       # 3.7.4.1
  burble: true         # 3.7.4.2, Fig. 12
  periodic: true       # 3.7.4.3, driven by the sea's pitch of this ship
  random_wake: true    # 3.7.4.4, Fig. 13
  dryden: "off"        # 3.7.3 is the land approach's turbulence: 3.7.4.1's free air is the carrier model's own,
                       # and both on would count it twice (`light` on top makes a stress case)
  seed: 30             # each component draws from its own child of this seed
