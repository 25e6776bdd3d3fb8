# All ground users at one simulation step. Arrays are indexed by user n (same length N).
# Published by the sim on /fleet/users.

uint8 TRAFFIC_VIDEO = 0           # QoS: sigmoid of the rate, Eq. (quality)
uint8 TRAFFIC_GAMING = 1          # QoS: log(w_c * rate + w_d)
uint8 TRAFFIC_WEB = 2             # QoS: log(w_c * rate + w_d)
int16 NO_UAV = -1                 # serving_uav value of a user nobody serves

std_msgs/Header header            # frame_id: "map"
uint32 episode
uint32 step
float64 reward                    # team reward r of the move that led here, Eq. (reward); 0 at step 0 (reset)
float64 overlap                   # overlap rate tau of this state: share of users with >= 2 closing links

geometry_msgs/Point[] positions   # metres, z = 0 (ground)
uint8[] traffic_class             # TRAFFIC_* constants
float64[] requested_rate_mbps     # rate the user asks for, Mbit/s
int16[] serving_uav               # UAV index m with c_mn = 1, or NO_UAV
float64[] achieved_rate_mbps      # IEEE 802.11ad MCS rate by SINR, Mbit/s (0 if not served)
float64[] shannon_rate_mbps       # Shannon capacity of the same link, Mbit/s (reported, not used for QoS)
float64[] sinr_db                 # SINR of the serving link, dB (-inf encoded as -1000 if not served)
float64[] qos                     # q_mn of Eq. (quality) for the serving UAV (0 if not served)
