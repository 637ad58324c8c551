# The paper's landing dispersed: heave phase and amplitude, ship speed, start point and speed, on two glide
# slopes (the paper's 3 deg and field practice's 3.5 deg), flown by both controllers with the vertical window on.
# Starts 1.1-1.3 km out near the 3 deg slope (the paper starts 28 m above it at 1 km), so that the LQTI has
# converged before the vertical window opens.
# Runs on the paper's heave model (no sea section needed): the campaign to try the tools on.
#   python -m acls_tools.campaign run campaigns/paper_dispersion.yaml --out runs/campaign-paper
name: paper_dispersion
description: "Paper landing: heave state, ship speed, start height, range and speed dispersed; glide slope 3 and 3.5 deg"
base: paper
seed: 20261214
cases: 50                     # per cell: 2 cells x 50 cases x 2 controllers = 200 landings
set:
  wave_off.window_enabled: true          # field practice: wave off outside the vertical window
cells:
  controller.glide_slope_deg: [3.0, 3.5]
dispersions:
  uav.altitude: {dist: normal, mean: 63.0, std: 5.0, low: 48.0, high: 78.0}      # m (3 deg slope at 1.2 km)
  uav.x: {dist: uniform, low: 1100.0, high: 1300.0}                           # m
  uav.delta_speed: {dist: normal, mean: 0.0, std: 1.0, low: -3.0, high: 3.0}    # m/s
  carrier.heave: {dist: normal, mean: 0.0, std: 1.5, low: -4.5, high: 4.5}      # m, initial heave
  carrier.heave_rate: {dist: normal, mean: 0.0, std: 0.9, low: -2.7, high: 2.7} # m/s (omega 0.6 rad/s: same amplitude)
  carrier.ship_speed: {dist: uniform, low: 10.0, high: 20.0}                   # m/s
controllers:
  lqti: {controller.kind: lqti}
  lqti+mpc: {controller.kind: lqti+mpc}
