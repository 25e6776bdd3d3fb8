# Per-episode metrics (paper section 6), published by the sim at the end of each episode on /fleet/episode_metrics.

std_msgs/Header header
uint32 episode
string mode                       # "training" or "inference"
uint32 steps                      # steps played
float64 total_reward              # sum of r over the episode
float64 mean_support_rate         # mean over steps of the share of users served, in [0, 1]
float64 mean_total_qos            # mean over steps of sum_mn c_mn * q_mn
float64 mean_overlap              # mean over steps of the overlap rate tau, in [0, 1]
float64[] energy_consumed_j       # per UAV: joules used this episode
float64[] final_residual_j        # per UAV: joules left at the end
float64 mean_residual_j           # mean over UAVs and steps of the residual energy
uint32 move_timeouts              # moves that did not arrive in time and were played as hover
float32 epsilon                   # exploration rate at the end of the episode (0 in inference)
uint64 policy_version             # newest actor parameter version the agents used
uint8[] signature                 # run id and the sim's boot id (16 bytes), then HMAC-SHA256 (32 bytes) with the experience key over both and every field above but the header (qmacn_ros/interface/metrics_auth.py); the stamp only when authentication is off; bags recorded before hold no such field
