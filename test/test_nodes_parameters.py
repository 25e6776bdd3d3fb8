"""ROS parameters as ROS users expect (#10 item 5): typed descriptors with ranges from the schema bounds,
read-only, true descriptions -- read through the nodes' parameter services in-process (what
``ros2 param describe /sim seed`` shows)."""

from __future__ import annotations

import dataclasses

import pytest
from fleet_helpers import make_agent, make_sim
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from qmacn_ros.fleet.settings import AgentSettings, LearnerSettings, SimSettings
from qmacn_ros.learning.algorithms import ALGORITHMS
from qmacn_ros.nodes.recorder_node import RecorderSettings
from qmacn_ros.schema import ConfigError


def call(ros, future):
    assert ros.spin_until(future.done, timeout_s=10.0)
    return future.result()


def describe(ros, node_name: str, names: list[str]) -> dict:
    client = AsyncParameterClient(ros.make_node("param_client"), node_name)
    assert ros.spin_until(lambda: client.services_are_ready(), timeout_s=10.0)
    result = call(ros, client.describe_parameters(names))
    return {d.name: d for d in result.descriptors}, client


def test_sim_parameters_are_typed_ranged_read_only_and_described(ros, profile):
    make_sim(ros, profile, startup_timeout_s=1000.0, move_timeout_s=1)  # an int for a float: accepted
    names = ["seed", "move_timeout_s", "max_steps_ahead", "sync", "wait_for_learner", "profile", "executor"]
    d, client = describe(ros, "sim", names)
    assert d["seed"].type == ParameterType.PARAMETER_INTEGER and d["seed"].read_only
    (seed_range,) = d["seed"].integer_range
    assert seed_range.from_value == 0 and seed_range.to_value == 2**63 - 1 and seed_range.step == 1
    assert "its episodes are the offline run's of this seed" in d["seed"].description  # seeding.py
    assert d["move_timeout_s"].type == ParameterType.PARAMETER_DOUBLE
    assert d["move_timeout_s"].floating_point_range[0].from_value == 0.0
    assert "[> 0.0]" in d["move_timeout_s"].description  # the strict bound, enforced at start
    (ahead,) = d["max_steps_ahead"].integer_range
    assert (ahead.from_value, ahead.to_value) == (1, 50)
    assert d["sync"].type == ParameterType.PARAMETER_STRING and d["sync"].additional_constraints == (
        "one of: episode, async")
    assert d["wait_for_learner"].type == ParameterType.PARAMETER_BOOL
    assert d["profile"].type == ParameterType.PARAMETER_STRING and d["profile"].description
    assert all(d[n].read_only for n in names)
    values = call(ros, client.get_parameters(["move_timeout_s"])).values
    assert values[0].type == ParameterType.PARAMETER_DOUBLE and values[0].double_value == 1.0
    result = call(ros, client.set_parameters([Parameter("seed", value=4)]))
    assert not result.results[0].successful and "read-only" in result.results[0].reason


def test_agent_uav_id_range_and_every_field_has_a_description(ros, profile):
    make_agent(ros, profile, 2)
    d, _ = describe(ros, "/fleet/uav_2/agent", ["uav_id", "seed", "torch_threads", "algo"])
    (uav,) = d["uav_id"].integer_range
    assert (uav.from_value, uav.to_value) == (0, 255) and "which UAV" in d["uav_id"].description
    # the algorithm's choices are the registry's (not a retyped Literal)
    assert d["algo"].type == ParameterType.PARAMETER_STRING and d["algo"].read_only
    assert d["algo"].additional_constraints == "one of: " + ", ".join(ALGORITHMS)
    for cls in (SimSettings, AgentSettings, LearnerSettings, RecorderSettings):
        undocumented = [f.name for f in dataclasses.fields(cls) if not f.metadata.get("doc")]
        assert set(undocumented) <= {"authenticate", "key_dir"}, (cls.__name__, undocumented)  # #13's


def test_a_value_out_of_range_names_the_parameter(ros, profile):
    with pytest.raises(ConfigError, match=r"sim\.max_steps_ahead: must be <= 50, got 51"):
        make_sim(ros, profile, max_steps_ahead=51)
    with pytest.raises(ConfigError, match=r"sim\.sync: must be one of \['episode', 'async'\], got 'sometim"):
        make_sim(ros, profile, sync="sometimes")
    with pytest.raises(ConfigError, match=r"sim\.seed: expected an integer, got 1\.5"):
        make_sim(ros, profile, seed=1.5)
    with pytest.raises(ConfigError, match=r"agent\.algo: must be one of \['qmacn', 'cmarl', .*got 'dqn'"):
        make_agent(ros, profile, 0, algo="dqn")
