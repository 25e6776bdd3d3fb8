"""Shared pieces of the fleet node tests: a small fast profile and node factories.

Importing this module skips the importing test module when rclpy or the built qmacn_msgs is missing, so
import it before anything of ROS (the ``profile`` fixture is test/conftest.py's).
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")

from fleet_profile import N_UAVS, ROOT, STEPS, write_small_profile  # the small profile (no rclpy there)
from rclpy.parameter import Parameter

from qmacn_ros.fleet.key_files import make_keys
from qmacn_ros.nodes.agent_node import AgentNode
from qmacn_ros.nodes.learner_node import LearnerNode
from qmacn_ros.nodes.sim_node import SimNode

__all__ = ["N_UAVS", "ROOT", "STEPS", "fleet_keys", "make_agent", "make_learner", "make_sim", "params",
           "stop", "write_small_profile"]


_KEYS: list[Path] = []


def fleet_keys() -> Path:
    """One fleet's keys (8 UAVs) for every node made here: the tests run with authentication on."""
    if not _KEYS:
        _KEYS.append(Path(tempfile.mkdtemp(prefix="qmacn-test-keys-")))
        make_keys(_KEYS[0], 8)
        atexit.register(shutil.rmtree, _KEYS[0], True)
    return _KEYS[0]


def params(**values) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def make_sim(ros, profile, **overrides) -> SimNode:
    settings = dict(profile=str(profile), seed=3, training_episodes=2, inference_episodes=1,
                    move_timeout_s=2.0, startup_timeout_s=20.0, shutdown_when_done=True, publish_markers=True,
                    key_dir=str(fleet_keys()))
    settings.update(overrides)
    return ros.add_node(SimNode(context=ros.context, parameter_overrides=params(**settings)))


def make_agent(ros, profile, m, seed=5, **overrides) -> AgentNode:
    settings = dict(profile=str(profile), uav_id=m, seed=seed, key_dir=str(fleet_keys()))
    settings.update(overrides)
    return ros.add_node(AgentNode(context=ros.context, namespace=f"/fleet/uav_{m}",
                                  parameter_overrides=params(**settings)))


def make_learner(ros, profile, checkpoint="", **overrides) -> LearnerNode:
    settings = dict(profile=str(profile), seed=5, checkpoint_path=str(checkpoint), publish_every_updates=1,
                    checkpoint_every_updates=1, key_dir=str(fleet_keys()))
    settings.update(overrides)
    return ros.add_node(LearnerNode(context=ros.context, parameter_overrides=params(**settings)))


def stop(ros, node) -> None:
    """Stop ``node`` as its process would on Ctrl-C: close (checkpoint...), leave the executor, destroy."""
    node.close()
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()
