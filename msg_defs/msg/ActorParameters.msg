# Parameters of one actor network pi_theta_m, published by the learner on /fleet/actor_parameters
# (TRANSIENT_LOCAL, depth = number of UAVs, so a late agent gets the latest at once).

std_msgs/Header header
uint64 version                    # increases with every publication, from 1
uint8 uav_id                      # which actor m these belong to
string architecture               # network description the receiver must match, e.g. "quantum-actor:qubits=4,layers=3,in=7,out=5"
float32[] values                  # all parameters, flattened in the network's parameter order
string[] names                    # parameter tensor names, in order
uint8[] ranks                     # rank of each tensor
uint32[] shape_dims               # the dimensions of all tensors concatenated (sum(ranks) values)
uint32 checksum                   # CRC-32 (zlib) of values as little-endian float32 bytes
string env_digest                 # the digest of the learner's env section (qmacn_ros.interface.profile.env_digest); an agent with another drops the packet; bags recorded before hold `profile_digest` in this place (the same digest: read as env_digest)
uint8[] signature                 # Ed25519 (64 bytes) by the learner's key over every field above but the header (qmacn_ros/fleet/auth.py); empty when authentication is off
