# Supervisor state: which phase the landing is in and why.

uint8 MODE_APPROACH = 0                # LQTI flies the glide slope
uint8 MODE_FINAL = 1                   # MPC flies to the deck (time to go below the switch value)
uint8 MODE_WAVE_OFF = 2                # landing abandoned: full throttle, climb away
uint8 MODE_TOUCHDOWN = 3               # the UAV reached the touchdown point

std_msgs/Header header                 # stamp: sim time of the state this status answers
uint64 step                            # simulation step index of that state

uint8 mode                             # one of MODE_*
string mode_name                       # "approach", "final", "wave_off" or "touchdown"
float64 time_to_go                     # s, from guidance
string active_controller               # controller whose command was forwarded this step
string reason                          # why the last transition happened
uint64 transition_step                 # step of the last transition
uint32 fallback_count                  # steps in which the MPC command was not solved and LQTI flew instead
