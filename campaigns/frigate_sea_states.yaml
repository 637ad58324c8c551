# The frigate (175 m, a landing spot, no wires; scored on its own stern) in sea states SS3-SS6, head and bow seas:
# the controllers on the predicted deck (what a real system has: the deck predicted from noisy, late
# measurements, never its true future), on the field's 3.5 deg basic angle (the base scenario's).
#   python -m acls_tools.campaign run campaigns/frigate_sea_states.yaml --out runs/campaign-frigate-sea-states
name: frigate_sea_states
description: "The frigate: sea states SS3-SS6, head (180 deg) and bow (135 deg) seas, LQTI, LQTI+MPC (with and without its ramp guard) and the ACLS baseline on the predicted deck"
base: ss5_frigate             # the frigate in a spectral sea, predicted deck, heave-stabilised glide slope
seed: 20261215
cases: 125                    # per cell: 8 cells x 125 cases = 1000 cases, x 4 controllers = 4000 landings
set:
  wave_off.window_enabled: true          # field practice: wave off outside the vertical window
  controller.deck: predicted             # the deck predicted from its measurement, not the oracle
cells:
  sea.sea_state: [SS3, SS4, SS5, SS6]
  sea.heading_deg: [180.0, 135.0]        # head seas, bow seas
dispersions:
  uav.altitude: {dist: normal, mean: 73.0, std: 5.0, low: 58.0, high: 88.0}      # m (the 3.5 deg slope at 1.2 km)
  uav.x: {dist: uniform, low: 1100.0, high: 1300.0}                           # m
  uav.delta_speed: {dist: normal, mean: 0.0, std: 1.0, low: -3.0, high: 3.0}    # m/s
  carrier.ship_speed: {dist: uniform, low: 10.0, high: 20.0}                   # m/s
  sea.seed: {dist: seed}                 # the wave phases of the case's sea
  deck_measurement.seed: {dist: seed}    # the case's measurement noise
controllers:
  lqti: {controller.kind: lqti}
  lqti+mpc: {controller.kind: lqti+mpc}  # the ramp guard on (the default): the hook kept above the ramp
  lqti+mpc-unguarded: {controller.kind: lqti+mpc, controller.ramp_guard: false}   # what the ramp costs
  acls: {controller.kind: acls}          # the field's baseline: glide-path PI, APC, deck motion compensation
