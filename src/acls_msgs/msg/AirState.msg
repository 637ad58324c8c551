# The air the UAV meets at one simulation step (MIL-F-8785C 3.7.4 carrier landing disturbance, 3.7.3 Dryden
# turbulence), published by the sim with each state when the scenario has an `air:` section: the truth, for
# recording and review; no controller reads it (they know the measured wind over deck alone). SI units.
# Signs are the specification's: u positive is a tailwind increment along the flight path (less airspeed),
# w positive is down. u = u_free_air + cos(direction) (u_burble + u_periodic + u_random_wake) + u_dryden;
# w is the plain sum of its parts.

std_msgs/Header header         # stamp: sim time of this step; frame_id "world"
uint64 step                    # simulation step index k

float64 wind_over_deck         # m/s, the air's speed relative to the ship
float64 mean_wind              # m/s, the mean wind over the sea along +x (a headwind on the approach toward -x)
float64 range                  # m, X: the UAV from the ship's centre of pitch, positive forward (negative aft)

float64 u                      # m/s, the gust along the flight path at the UAV
float64 w                      # m/s, the vertical gust at the UAV, positive down
float64 u_free_air             # m/s, 3.7.4.1
float64 w_free_air
float64 u_burble               # m/s, 3.7.4.2 (Fig. 12), before its projection on the approach
float64 w_burble
float64 u_periodic             # m/s, 3.7.4.3, driven by the ship's pitch
float64 w_periodic
float64 u_random_wake          # m/s, 3.7.4.4 (Fig. 13)
float64 w_random_wake
float64 u_dryden               # m/s, 3.7.3 low-altitude turbulence
float64 w_dryden
