"""Many UAVs per process (#27 item 2), the pure part: the groups fleet.sh --agents-per-process K makes,
their hosts with --hosts, and fleet_layout (the run's profile under --uavs/--users and its processes)."""

from __future__ import annotations

import pytest

from qmacn_ros.fleet.groups import (
    agent_groups,
    default_agents_per_process,
    format_uav_ids,
    parse_uav_ids,
    process_name,
    uav_of_host,
)
from qmacn_ros.interface.profile import SOURCE_PROFILE, env_digest, load_config
from qmacn_ros.interface.scale import load_scaled
from qmacn_ros.schema import ConfigError
from qmacn_ros.tools import fleet_layout, hosts


def test_groups_cover_every_uav_once_in_order():
    assert agent_groups(4, 1) == [(0,), (1,), (2,), (3,)]
    assert agent_groups(5, 2) == [(0, 1), (2, 3), (4,)]
    assert agent_groups(16, 4)[-1] == (12, 13, 14, 15)
    for m, k in ((1, 1), (7, 3), (64, 5), (16, 16)):
        groups = agent_groups(m, k)
        assert [u for g in groups for u in g] == list(range(m)) and max(map(len, groups)) == k
        assert len(groups) == -(-m // k)
    with pytest.raises(ConfigError, match="--agents-per-process"):
        agent_groups(4, 0)
    # about one agent process per core
    assert [default_agents_per_process(m, 2) for m in (1, 4, 5, 16, 32)] == [1, 2, 3, 8, 16]
    assert default_agents_per_process(4, 8) == 1 and default_agents_per_process(4, 0) == 4


def test_names_and_uav_id_lists_round_trip():
    assert process_name((3,)) == "agent_3" and process_name((4, 5, 6, 7)) == "agents_4-7"
    assert uav_of_host("agent_3") == 3 and uav_of_host("agents_4-7") == 4
    for group in ((0, 1), (4, 5, 6, 7), (2,), (1, 3)):
        assert parse_uav_ids(format_uav_ids(group)) == group
    assert format_uav_ids((1, 3)) == "1,3" and parse_uav_ids("0,2,5-7") == (0, 2, 5, 6, 7)
    for bad in ("", "a", "3-1", "1,1", "0-", "-1", "1.5"):
        with pytest.raises(ConfigError, match="--uav-ids"):
            parse_uav_ids(bad)


def test_hosts_per_group(tmp_path):
    net = hosts.plan("abc", 6, profile_dir=tmp_path, group_size=4)
    assert [h.name for h in net.hosts] == ["ground", "uavs0-3", "uavs4-5"]
    assert [h.address for h in net.hosts] == ["198.18.0.1", "198.18.0.11", "198.18.0.12"]
    assert all(len(h.port) <= 15 for h in net.hosts)  # Linux interface names
    assert net.host_of("agents_0-3") == net.uav(2) == net.hosts[1]
    assert net.host_of("agents_4-5") == net.uav(5) == net.hosts[2] and net.host_of("sim") == net.ground
    assert hosts.Network.from_json(net.to_json()) == net
    per_uav = hosts.plan("abc", 3, profile_dir=tmp_path)  # K = 1: a host per UAV, as before
    assert [h.name for h in per_uav.hosts] == ["ground", "uav0", "uav1", "uav2"]
    assert per_uav.host_of("agent_2") == per_uav.uav(2) == per_uav.hosts[3]


def test_fleet_layout_prints_processes_and_writes_the_scaled_profile(tmp_path, capsys):
    assert fleet_layout.main(["--cores", "2"]) == 0
    assert capsys.readouterr().out.splitlines() == ["4 2", "agents_0-1 0-1", "agents_2-3 2-3"]
    assert fleet_layout.main(["--agents-per-process", "1"]) == 0
    assert capsys.readouterr().out.splitlines()[1:] == [f"agent_{m} {m}" for m in range(4)]
    written = tmp_path / "profile.yaml"
    assert fleet_layout.main(["--uavs", "6", "--users", "40", "--write", str(written),
                              "--agents-per-process", "4"]) == 0
    assert capsys.readouterr().out.splitlines() == ["6 4", "agents_0-3 0-3", "agents_4-5 4-5"]
    assert load_config(written) == load_scaled(SOURCE_PROFILE, 6, 40)
    assert env_digest(load_config(written).env) == env_digest(load_scaled(SOURCE_PROFILE, 6, 40).env)
    assert fleet_layout.main(["--uavs", "65", "--write", str(tmp_path / "x.yaml")]) == 2
    assert "env.world.n_uavs: must be <= 64, got 65 (--uavs)" in capsys.readouterr().err
    assert not (tmp_path / "x.yaml").exists()
