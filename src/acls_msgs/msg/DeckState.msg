# Carrier deck (touchdown point) state at one simulation step: the truth, for recording and scoring.
# SI units. The carrier moves at constant speed toward -x. With the paper's heave, the
# second-order model G_s(s) = g s / (s^2 + a s + d) (paper eqs. 10-15) in observer-canonical
# form with state [heave, heave_state_w]; on a sea, heave is the touchdown point's height
# (heave and pitch of the ship) and heave_state_w its rate.

std_msgs/Header header         # stamp: sim time of this step; frame_id "world"
uint64 step                    # simulation step index k

float64 x                      # m, horizontal position of the touchdown point
float64 heave                  # m, z_C: height of the touchdown point, positive up
float64 heave_state_w          # m/s, second state w of the heave model (equals heave rate when heave_input is 0)
float64 heave_rate             # m/s, dz_C/dt = w + g * u_s, positive up
float64 ship_speed             # m/s, carrier speed toward -x (positive number)
float64 heave_input            # 1, the heave model's input u_s (held constant over a run)
float64 pitch                  # rad, ship pitch, bow up positive (0 with the paper's heave)
