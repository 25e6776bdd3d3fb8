# One UAV's move for one step, sent by its actor to the sim on /fleet/uav_<m>/move.

uint8 HOVER = 0
uint8 EAST = 1                    # +x by v * dt
uint8 WEST = 2                    # -x by v * dt
uint8 NORTH = 3                   # +y by v * dt
uint8 SOUTH = 4                   # -y by v * dt

std_msgs/Header header
uint32 episode                    # must match the Observation answered
uint32 step                       # must match the Observation answered
uint8 uav_id
uint8 action                      # one of the constants above, index into the 5 actions
uint64 policy_version             # version of the ActorParameters used (0 = initial parameters)
float32[] action_probabilities    # the policy pi(a | o_m) the action came from (5 values), may be empty
bool explored                     # true if the action was drawn by epsilon exploration
uint8[] signature                 # HMAC-SHA256 (32 bytes) with UAV m's key, shared by agent m and the sim only, over every field above but the header (qmacn_ros/fleet/auth.py); empty when authentication is off
