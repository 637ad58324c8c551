# Glide-slope guidance: where the UAV is relative to the reference glide
# slope attached to the moving, heaving touchdown point (paper eqs. 16-18, 32).

std_msgs/Header header         # stamp: stamp of the UAV and deck states it was computed from
uint64 step                    # simulation step index of those states

float64 deviation              # m, d = R sin(gamma_R - gamma); positive when the UAV is BELOW the glide slope
float64 range                  # m, R: straight-line distance UAV to touchdown point
float64 line_of_sight_angle    # rad, gamma: elevation of the UAV seen from the touchdown point, above positive
float64 horizontal_range       # m, R cos(gamma): horizontal distance still to fly to the touchdown point
float64 height_above_deck      # m, UAV altitude minus deck heave
float64 time_to_go             # s, t_go = R cos(gamma) / (V_U - V_ship) (eq. 32)
float64 glide_slope_angle      # rad, gamma_R, the reference glide-slope angle
