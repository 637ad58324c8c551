# How often does the carrier landing survive an MPC outage of 0.2-1 s in the final phase? The MPC takes over
# at about 21.5 s (6 s to go; touchdown near 27.3 s) from the fixed start below; each case's outage starts at
# a drawn time from 21.6 s to 26.3 s and lasts a drawn 0.2-1.0 s. The cells are what the outage is (the MPC
# silent: nothing sent, the LQTI flies those steps; its solver failing: reported, no command; its command
# frozen at the last one sent) times how long the supervisor lets the LQTI fly for a failed MPC before it
# waves off: the shipped 10 steps (0.2 s), or 60 (1.2 s, longer than any outage drawn). `lqti+mpc-no-fault`
# flies each case's sea without the outage: the pair shows what the outage costs. Rows carry the drawn fault (faults[0].start, faults[0].duration); `rerun --case K`
# flies one again.
#   python -m acls_tools.campaign run campaigns/mpc_outage.yaml --out runs/campaign-mpc-outage --report
name: mpc_outage
description: "An MPC outage of 0.2-1 s in the final phase (silent, solver failing, command frozen): SS5 carrier, LQTI+MPC on the predicted deck, with and without the outage"
base: ss5_carrier             # the carrier in SS5 head seas, predicted deck, 3.5 deg slope
seed: 20261224
cases: 60                     # per cell: 6 cells x 60 cases x 2 controllers = 720 landings
set:
  wave_off.window_enabled: true          # field practice: wave off outside the vertical window
  uav.x: 1200.0                          # m: the sea-state campaigns' mean start, near the 3.5 deg slope
  uav.altitude: 73.0                     # m
  faults: [{target: mpc, kind: silent, start: 22.0, duration: 0.5}]   # the entry the draws below address
cells:
  faults[0].kind: [silent, solver_fail, frozen]
  wave_off.max_mpc_failures: [10, 60]    # steps (50 Hz): the shipped 0.2 s, and 1.2 s
dispersions:
  faults[0].start: {dist: uniform, low: 21.6, high: 26.3}      # s, sim time: inside the final phase
  faults[0].duration: {dist: uniform, low: 0.2, high: 1.0}     # s
  sea.seed: {dist: seed}                 # the wave phases of the case's sea
  deck_measurement.seed: {dist: seed}    # the case's measurement noise
controllers:
  lqti+mpc: {controller.kind: lqti+mpc}
  lqti+mpc-no-fault: {controller.kind: lqti+mpc, faults: []}   # the same case without the outage
