# Carrier deck (touchdown point) state at one simulation step.
# SI units. The carrier moves at constant speed toward -x; its heave is the
# second-order model G_s(s) = g s / (s^2 + a s + d) (paper eqs. 10-15) in
# observer-canonical form with state [heave, heave_state_w].

std_msgs/Header header         # stamp: sim time of this step; frame_id "world"
uint64 step                    # simulation step index k

float64 x                      # m, horizontal position of the touchdown point
float64 heave                  # m, z_C: height of the touchdown point, positive up
float64 heave_state_w          # m/s, second state w of the heave model (equals heave rate when heave_input is 0)
float64 heave_rate             # m/s, dz_C/dt = w + g * u_s, positive up
float64 ship_speed             # m/s, carrier speed toward -x (positive number)
float64 heave_input            # 1, the heave model's input u_s (held constant over a run)
