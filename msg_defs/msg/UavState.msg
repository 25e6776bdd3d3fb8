# State of one UAV at one simulation step, as the simulator (ground truth) knows it.
# Published by the sim on /fleet/uav_states (one message per UAV per step).
# Frame "map": metres, origin at the south-west corner of the service map, x east, y north, z up.

std_msgs/Header header            # stamp: sim wall time at publication; frame_id: "map"
uint32 episode                    # episode counter, from 0
uint32 step                       # step within the episode, from 0 (the state before move `step`)
uint8 uav_id                      # 0-based UAV index m

geometry_msgs/Point true_position # metres; z is the altitude
geometry_msgs/Point gps_position  # metres; what the UAV's GPS reports (true + state noise n_s on x and y)
float64 altitude_m                # metres above ground
float64 residual_energy_j         # joules left in the battery, e_m
float64 battery_fraction          # residual / capacity, in [0, 1]
bool alive                        # false once the battery is empty: the UAV no longer serves, 1(e_m) = 0
