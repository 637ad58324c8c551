# The carrier in its airwake (MIL-F-8785C 3.7.4: free air, burble, periodic, random wake; no Dryden on top):
# wind over deck 25 / 30 / 35 kt x SS4 / SS5, head seas, the controllers on the predicted deck, window on.
# `lqti+mpc-steady-wind` flies the same cases in the same mean wind without the wake and the turbulence:
# the pair shows what the airwake's disturbances cost. `lqti+mpc-burble-ff` flies the MPC feeding the steady
# burble forward (controller.mpc_burble_feed_forward), on and off side by side with `lqti+mpc`; `lqti-burble-ff`
# the LQTI (`acls-burble-ff` the baseline) flying about the trim that holds the path in the burble (their
# setting burble_feed_forward). The
# `-still-air` arms fly the same cases without the air section, the airwake's whole cost beside them.
#   python -m acls_tools.campaign run campaigns/airwake.yaml --out runs/campaign-airwake
name: airwake
description: "The carrier in its airwake: wind over deck 25/30/35 kt x SS4/SS5, head seas, LQTI, LQTI+MPC (in steady wind alone, and feeding the burble forward) and the ACLS baseline on the predicted deck"
base: ss5_carrier_airwake     # the carrier in a spectral sea and its airwake, predicted deck, 3.5 deg slope
seed: 20261222
cases: 170                    # per cell: 6 cells x 170 = 1020 cases (510 in SS5), x 10 controllers = 10200 landings
set:
  wave_off.window_enabled: true          # field practice: wave off outside the vertical window
  controller.deck: predicted             # the deck predicted from its measurement, not the oracle
cells:
  air.wind_over_deck: [12.86, 15.43, 18.01]   # m/s: 25, 30, 35 kt over the bow
  sea.sea_state: [SS4, SS5]
dispersions:
  uav.altitude: {dist: normal, mean: 73.0, std: 5.0, low: 58.0, high: 88.0}      # m (the 3.5 deg slope at 1.2 km)
  uav.x: {dist: uniform, low: 1100.0, high: 1300.0}                           # m
  uav.delta_speed: {dist: normal, mean: 0.0, std: 1.0, low: -3.0, high: 3.0}    # m/s
  carrier.ship_speed: {dist: uniform, low: 6.0, high: 12.0}    # m/s: below every cell's wind over deck (no tailwind)
  sea.seed: {dist: seed}                 # the wave phases of the case's sea
  deck_measurement.seed: {dist: seed}    # the case's measurement noise
  air.seed: {dist: seed}                 # the case's turbulence and random wake
controllers:
  lqti: {controller.kind: lqti}
  lqti+mpc: {controller.kind: lqti+mpc}  # the ramp guard on (the default)
  lqti+mpc-steady-wind: {controller.kind: lqti+mpc, air.free_air: false, air.burble: false, air.periodic: false,
                         air.random_wake: false, air.dryden: "off"}   # the same mean wind, no wake, no turbulence
  lqti+mpc-burble-ff: {controller.kind: lqti+mpc, controller.mpc_burble_feed_forward: true}
  lqti-burble-ff: {controller.kind: lqti, params.lqti.burble_feed_forward: true}   # the LQTI's own option
  acls: {controller.kind: acls}          # the field's baseline
  acls-burble-ff: {controller.kind: acls, params.acls.burble_feed_forward: true}   # an option it has here only
  # still air (no air section: what every landing flew before the airwake), each controller on the same cases
  lqti-still-air: {controller.kind: lqti, air: null}
  lqti+mpc-still-air: {controller.kind: lqti+mpc, air: null}
  acls-still-air: {controller.kind: acls, air: null}
