"""End to end: the real sim, agents and learner in one process, recorded; qmacn-analyze must rebuild
exactly the EpisodeMetrics the sim published live."""

from __future__ import annotations

import csv

import pytest
from bag_limits import check_bag
from fleet_helpers import (
    N_UAVS,
    STEPS,
    fleet_keys,
    make_agent,
    make_learner,
    make_sim,
    params,
    write_small_profile,
)

from qmacn_ros.bag.analyze import coverage_radius_from_markers
from qmacn_ros.bag.analyze import main as analyze_main
from qmacn_ros.bag.reader import read_bag
from qmacn_ros.bag.writer import BagWriter
from qmacn_ros.env import load_env_config
from qmacn_ros.nodes.markers import coverage_radius_m
from qmacn_ros.nodes.recorder_node import RecorderNode


@pytest.mark.slow  # a fleet and the recorder in one process
def test_recorded_fleet_run_analyzes_to_the_live_metrics(ros, tmp_path):
    profile = write_small_profile(tmp_path / "small.yaml")
    recorder = ros.add_node(
        RecorderNode(
            context=ros.context,
            parameter_overrides=params(bag_path=str(tmp_path / "bag"), n_uavs=N_UAVS, flush_interval_s=0.2,
                                       authenticate=True, key_dir=str(fleet_keys()),  # a signed status
                                       profile=str(profile)),  # what it may write: this profile's sizes
        )
    )
    make_learner(ros, profile, tmp_path / "learner.pt")
    for m in range(N_UAVS):
        make_agent(ros, profile, m)
    sim = make_sim(ros, profile, wait_for_recorder=True)
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0), sim.statistics()
    live = sim.loop.summaries
    assert len(live) == 3
    expected = {
        "/fleet/uav_states": 3 * (STEPS + 1) * N_UAVS,
        "/fleet/users": 3 * (STEPS + 1),
        "/fleet/experience": 2 * STEPS,
        "/fleet/episode_metrics": 3,
    }
    assert ros.spin_until(
        lambda: all(recorder.counts.get(t, 0) == n for t, n in expected.items()), timeout_s=10.0
    ), recorder.counts
    recorder.close()

    contents = read_bag(tmp_path / "bag")
    assert contents.complete
    assert {t: contents.topics[t].count for t in expected} == expected
    assert contents.topics["/fleet/markers"].count > 0
    assert contents.topics["/fleet/actor_parameters"].count >= N_UAVS
    assert all(contents.topics[f"/fleet/uav_{m}/move"].count == 3 * STEPS for m in range(N_UAVS))
    # every genuine message is within the limits the recorder checks (#26): none refused, all checked
    assert recorder.admission.counts() == {}
    checked, refused = check_bag(contents, profile)
    assert refused == {}
    assert checked == {t: i.count for t, i in contents.topics.items() if t != "/diagnostics"}

    radius = coverage_radius_from_markers(contents)  # the map's discs: the sim's own coverage radius
    assert radius == pytest.approx(coverage_radius_m(load_env_config(str(profile)))) and radius > 0

    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert [r["matches_live"] for r in rows] == ["yes"] * 3
    assert [r["mode"] for r in rows] == ["training", "training", "inference"]
    for row, summary in zip(rows, live, strict=True):
        assert row["mode"] == summary.mode
        assert float(row["mean_support_rate"]) == pytest.approx(summary.mean_support_rate, rel=1e-12)
        assert float(row["mean_total_qos"]) == pytest.approx(summary.mean_total_qos, rel=1e-12)
        for m in range(N_UAVS):
            per_uav = summary.energy_consumed_j_per_uav
            assert float(row[f"energy_consumed_j_uav{m}"]) == pytest.approx(per_uav[m])
        # r and tau travel in float64 on UserStates and are summed in the sim's order: equal, both modes
        assert row["reward_source"] == "UserStates" and row["notes"] == ""
        assert float(row["total_reward"]) == summary.total_reward
        assert float(row["mean_overlap"]) == summary.mean_overlap

    # the gap report: every per-step message against the steps played; then a copy with moves lost
    report = (tmp_path / "out" / "report.txt").read_text()
    for kind, n in (("Observation", 3 * STEPS * N_UAVS), ("Move", 3 * STEPS * N_UAVS),
                    ("UavState", 3 * (STEPS + 1) * N_UAVS), ("UserStates", 3 * (STEPS + 1)),
                    ("Experience", 2 * STEPS)):
        assert f"  {kind}: {n} of {n} expected\n" in report, report
    with BagWriter(tmp_path / "gapped", typestore=contents.typestore) as writer:
        for topic, info in sorted(contents.topics.items()):
            writer.add_topic(topic, info.msgtype, info.offered_qos)
        lost = 0
        for message in contents.messages:
            if message.topic == "/fleet/uav_1/move" and lost < 2:  # the first two moves of UAV 1
                lost += 1
                continue
            writer.write(message.topic, message.timestamp_ns, message.data)
    assert analyze_main([str(tmp_path / "gapped"), "--out", str(tmp_path / "out2")]) == 3
    report = (tmp_path / "out2" / "report.txt").read_text()
    assert f"  Move: {3 * STEPS * N_UAVS - 2} of {3 * STEPS * N_UAVS} expected (2 missing)" in report
    assert f"Move of UAV 1 missing for 2 of {STEPS} steps (0, 1)" in report
