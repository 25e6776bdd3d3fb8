# Source this file (bash): `source scripts/env.sh`.
# Gives a shell where `import rclpy, qmacn_ros, qmacn_msgs` work and the project's commands
# (qmacn-train, qmacn-experiment, qmacn-analyze, qmacn-play, qmacn-env-info, qmacn-qasm and the
# ROS executables sim, agent, learner, recorder) are on PATH.
# Pip-only path: uses .venv and install/ made by scripts/setup.sh (run it first, or use the README commands).
# With a system ROS 2 Jazzy (/opt/ros/jazzy) you do not need this file: source /opt/ros/jazzy/setup.bash,
# colcon build, then source install/setup.bash and use ros2 run (see README).

_qmacn_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
if [[ ! -x "$_qmacn_root/.venv/bin/python" || ! -f "$_qmacn_root/install/setup.bash" ]]; then
    echo "qmacn_ros is not set up yet: run $_qmacn_root/scripts/setup.sh first" >&2
    unset _qmacn_root
    return 1 2>/dev/null || exit 1
fi
# colcon's and venv's scripts read unset variables: allow that while sourcing them
case $- in *u*) _qmacn_nounset=1; set +u;; *) _qmacn_nounset=0;; esac
# shellcheck disable=SC1091
source "$_qmacn_root/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}";; esac
# shellcheck disable=SC1091
source "$_qmacn_root/install/setup.bash"
case ":$PATH:" in *":$_qmacn_root/install/qmacn_ros/lib/qmacn_ros:"*) ;; *) export PATH="$_qmacn_root/install/qmacn_ros/lib/qmacn_ros:$PATH";; esac
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export QMACN_ROOT="$_qmacn_root"
[[ $_qmacn_nounset == 1 ]] && set -u
unset _qmacn_root _qmacn_nounset
