# The deck predicted from its measurement alone (deck_predictor_node), published every step.

std_msgs/Header header                 # stamp: sim time of the step it answers
uint64 step                            # simulation step index k

float64 x                              # m, touchdown point's horizontal position at this step
float64 ship_speed                     # m/s, carrier speed toward -x (positive number)
bool converged                         # false until the predictor has enough history to be trusted
string status                          # why not converged, or a short description of the model
uint32 rejected_samples                # measurement samples refused so far (not finite)
float64 mean_height                    # m, the deck's slowly varying mean height: the heave-stabilised reference

# Forecast on a time grid (first entry: this step's time)
float64[] time                         # s, sim time of each point
float64[] height                       # m, predicted touchdown point height
float64[] vertical_rate                # m/s, predicted rate
float64[] height_std                   # m, standard deviation of the predicted height
