# One joint transition xi = {s, o, a, r, s', o'} (Algorithm 1, lines 8-10), from the sim to the learner
# on /fleet/experience. Observation blocks are flattened row-major: M rows of obs_dim values.

std_msgs/Header header
uint32 episode
uint32 step

uint32 num_uavs                   # M
uint32 obs_dim                    # length of one o_m
float32[] state                   # global state s = {c_mn, q_mn} (length 2*M*N), raw
float32[] observations            # joint observation o, M * obs_dim values, raw
uint8[] actions                   # joint action a (M values, Move constants) actually applied
float32 reward                    # r(s, a, s'), Eq. (reward)
float32[] next_state              # s'
float32[] next_observations       # o'
bool truncated                    # the episode was cut off here by a time limit, the env's or the sim's max_steps_per_episode (Gymnasium's truncated; bootstrapping from s' is training.bootstrap_on_truncation's choice); bags recorded before #24 hold `done` in this place (the episode ended here, for any reason), read as truncated
bool terminated                   # no UAV is alive after this transition (Gymnasium's terminated: absorbing, no bootstrapping from s'); the episode ends at the transition with terminated or truncated
string env_digest                 # the digest of the sim's env section (qmacn_ros.interface.profile.env_digest); a learner with another drops the experience; bags recorded before hold `profile_digest` in this place (the same digest: read as env_digest)
uint8[] signature                 # HMAC-SHA256 (32 bytes) with the experience key, shared by the sim and the learner only, over every field above but the header (qmacn_ros/fleet/auth.py); empty when authentication is off
