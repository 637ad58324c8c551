# Model predictive controller: one solve, published every step it is active.

std_msgs/Header header                 # stamp: sim time of the state it answers
uint64 step                            # simulation step index of that state

int32 solver_status                    # OSQP status_val: 1 solved, 2 solved inaccurate, 3/4 infeasible, 7 max iterations, ...
string solver_status_text              # OSQP status string
bool solved                            # true only when the command may be flown (status 1)
int32 iterations                       # solver iterations
float64 solve_time                     # s, solver time as reported by OSQP (setup excluded)
float64 step_time                      # s, wall time of prediction build + solve
float64 cost                           # objective value of the QP (m^2)
float64 horizon                        # s, length of this prediction horizon (shrinks to the touchdown instant)
bool touchdown_in_horizon              # true when the terminal weight acts on the predicted touchdown

# Predicted trajectory at the prediction nodes (first entry: the current state)
float64[] prediction_time              # s, since this message's stamp
float64[] predicted_altitude           # m, UAV altitude
float64[] predicted_horizontal_range   # m, UAV to touchdown point
float64[] predicted_deck_heave         # m, deck heave
float64[] predicted_deviation          # m, glide-slope deviation (positive below)
float64[] planned_throttle             # fraction, input held from each node to the next
float64[] planned_elevator             # rad

# The ramp guard (on a ship with controller.ramp_guard on): the hook kept above the ramp at the predicted crossing
bool ramp_guard_active                 # the crossing was inside the horizon and the constraint was posed
float64 ramp_crossing_time             # s from this step to the predicted crossing (NaN: not posed)
float64 ramp_clearance_demanded        # m, the ship's minimum plus k standard deviations of the ramp forecast
float64 ramp_clearance_planned         # m, hook above the forecast ramp at the crossing, in the plan flown
float64 ramp_slack                     # m, how far the plan falls short of the demand (0: met)
