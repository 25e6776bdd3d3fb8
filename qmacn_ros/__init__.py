"""qmacn_ros: UAV fleet 60 GHz mobile access trained with quantum multi-agent actor-critic networks.

The sub-packages env, quantum, learning, experiments and bag are the pure core (no rclpy);
nodes holds the thin ROS 2 nodes.
"""

__version__ = "0.1.0"
