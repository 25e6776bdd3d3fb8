"""Pure (rclpy-free) logic of the ROS 2 fleet: lockstep bookkeeping, parameter packets, episode metrics.

The nodes in :mod:`qmacn_ros.nodes` only convert messages and call into this package and the core.
"""
