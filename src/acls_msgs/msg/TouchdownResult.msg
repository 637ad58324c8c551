# How a run ended, declared once by the supervisor.

uint8 OUTCOME_TOUCHDOWN = 0            # UAV reached the touchdown point
uint8 OUTCOME_WAVE_OFF = 1             # supervisor commanded a wave-off
uint8 OUTCOME_ABORTED = 2              # run ended without touchdown (time limit, fault, shutdown)

std_msgs/Header header                 # stamp: sim time of the touchdown instant (interpolated inside the step)
uint8 outcome                          # one of OUTCOME_*
string outcome_name                    # "touchdown", "wave_off" or "aborted"
string reason                          # human-readable cause

string controller                      # "lqti" or "lqti+mpc"
float64 time                           # s, touchdown instant since the start of the run
uint64 step                            # step in which touchdown happened (between step and step + 1)
float64 x                              # m, world x of the touchdown
float64 vertical_error                 # m, UAV altitude minus deck height at touchdown (positive above)
float64 horizontal_error               # m, UAV x minus touchdown point x at touchdown (0 by construction)
float64 sink_rate_relative             # m/s, descent rate relative to the deck at touchdown (positive down)
float64 mode_switch_time               # s, time of the switch to the final phase (NaN if none)
uint64 mode_switch_step                # step of that switch (0 if none)

string verdict                         # the field's verdict (acls_sim.verdict): trap, landed, bolter, ramp_strike, ...
uint8 wire                             # the wire caught (trap), else 0
float64 ramp_clearance                 # m, hook above the ramp as the UAV passed it (NaN if it never did)
float64 x_on_deck                      # m forward of the aim point where the hook met the deck (NaN if never)
