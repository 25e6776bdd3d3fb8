"""ROS 2 nodes of the fleet (the only modules that import rclpy): sim, agent, learner, recorder, play.

They convert messages (:mod:`qmacn_ros.nodes.convert`) and call the pure core; the lockstep, parameter
and metrics logic lives in :mod:`qmacn_ros.fleet`. See docs/fleet.md.
"""
