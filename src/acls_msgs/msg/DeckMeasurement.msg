# What the landing system measures of the deck (ship motion unit + data link), published every step.
# The deck samples that arrived during the step (none, one or more: the measurement rate is not the
# control rate), each with its noise and the time it was taken (latency: it arrives later). The deck's
# position along x comes from the ship's navigation data and is taken as exact.

std_msgs/Header header                 # stamp: sim time of this step; frame_id "world"
uint64 step                            # simulation step index k

float64 x                              # m, touchdown point's horizontal position at this step
float64 ship_speed                     # m/s, carrier speed toward -x (positive number)

float64[] sample_time                  # s, sim time each sample was taken (older than the stamp by the latency)
float64[] height                       # m, touchdown point height, positive up (with noise)
float64[] vertical_rate                # m/s, its rate, positive up (with noise)
float64[] pitch                        # rad, ship pitch, bow up positive (with noise)
