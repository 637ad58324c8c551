# A controller kind's status, each step it flies, for a kind that may have no command (its registry entry's
# status topic, /acls/<kind>/status, published by the generic controller node): whether its command follows.

std_msgs/Header header                 # stamp: sim time of the state it answers
uint64 step                            # simulation step index of that state
bool solved                            # true: its command for this step follows on its command topic
string status_text                     # the core's words: why there is no command, or what it did
