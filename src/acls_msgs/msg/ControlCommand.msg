# Throttle and elevator command (absolute values, after the controller's own limits).

std_msgs/Header header                 # stamp: sim time of the state it answers
uint64 step                            # simulation step index of the state it answers
builtin_interfaces/Time state_stamp    # stamp of the UAV state it answers (lock-step handshake)

float64 throttle                       # fraction of full throttle, [0, 1]
float64 elevator                       # rad, elevator deflection, [-20 deg, +20 deg]
string controller                      # who produced it: "lqti", "mpc", "hold" or "wave_off"
