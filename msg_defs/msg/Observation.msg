# One UAV's partial observation o_m (paper section 5-A), sent by the sim to that UAV's actor.
# Published by the sim on /fleet/uav_<m>/observation.

std_msgs/Header header
uint32 episode
uint32 step                       # the actor must answer with a Move for this same (episode, step)
uint8 uav_id

# o_m = [x_m, y_m, d_m0, ..., d_m(M-1), e_m], raw physical units (not normalised):
#   x_m, y_m  metres, GPS-reported when state noise is on
#   d_mm'     metres, -1 when beyond the observation range D_th (d_mm = 0)
#   e_m       residual energy, joules
float32[] values

bool alive                        # a dead UAV's actor need not answer
bool explore                      # true in training mode: the actor acts epsilon-greedily
float32 epsilon                   # exploration rate to use when explore is true, in [0, 1]
string env_digest                 # the digest of the sim's env section (qmacn_ros.interface.profile.env_digest); an agent with another drops the observation; bags recorded before hold `profile_digest` in this place (the same digest: read as env_digest)
uint8[] signature                 # HMAC-SHA256 (32 bytes) with UAV m's key, shared by agent m and the sim only, over every field above but the header (qmacn_ros/fleet/auth.py); empty when authentication is off
