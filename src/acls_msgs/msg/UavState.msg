# Longitudinal UAV state at one simulation step.
# SI units and radians. World frame: x horizontal (both the UAV and the
# carrier move toward -x), altitude h positive up.

std_msgs/Header header         # stamp: sim time of this step (t = step * Ts); frame_id "world"
uint64 step                    # simulation step index k

# Perturbations from trim: the state x_U of the linear model (paper eqs. 1-3)
float64 delta_speed            # m/s, V - V_trim
float64 delta_alpha            # rad, alpha - alpha_trim (angle of attack)
float64 delta_theta            # rad, theta - theta_trim (pitch, nose up positive)
float64 pitch_rate             # rad/s, q (trim pitch rate is zero), nose up positive

# Absolute values (trim + perturbation)
float64 speed                  # m/s, true airspeed V
float64 alpha                  # rad, angle of attack
float64 theta                  # rad, pitch angle
float64 flight_path_angle      # rad, gamma = theta - alpha, climbing positive

# Point-mass position (paper eqs. 4-5)
float64 x                      # m, horizontal position
float64 altitude               # m, height h, positive up

# Inputs applied over the step that produced this state (absolute, after limits)
float64 throttle               # fraction of full throttle, [0, 1]
float64 elevator               # rad, elevator deflection, [-20 deg, +20 deg]
