"""Operations tools: the command lines that set a fleet up around the nodes (no rclpy).

* :mod:`.hosts`         ``python -m qmacn_ros.tools.hosts``: the fleet's hosts as network namespaces (root)
* :mod:`.keys`          ``qmacn-keys``: a fleet's keys
* :mod:`.policy_check`  ``python -m qmacn_ros.tools.policy_check check``: fleet.sh's ``--policy`` checked

They use fleet/, the contract layer and the core; nothing below them imports them.
"""
