"""qmacn-analyze: metrics rebuilt from a bag equal the sim's live EpisodeMetrics; CSV, PNG, reports."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest
from bag_synthetic import TYPES, as_legacy, legacy_store, synthetic_run, write_run

from qmacn_ros.bag.analyze import main
from qmacn_ros.bag.metrics import REWARD_FROM_EXPERIENCE, REWARD_FROM_USERS, collect, compare, rebuild
from qmacn_ros.bag.typestore import fleet_typestore

PNG = b"\x89PNG\r\n\x1a\n"


def _tiny_episode(legacy: bool = False) -> list[tuple[str, int, object]]:
    """2 UAVs, 3 users, 2 steps, numbers chosen by hand; ``legacy``: UserStates without reward, overlap."""
    t = (legacy_store() if legacy else fleet_typestore()).types
    hdr = t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](0, 0), "map")
    pt = t["geometry_msgs/msg/Point"]
    uav = t["qmacn_msgs/msg/UavState"]
    users = t["qmacn_msgs/msg/UserStates"]
    exp_type = t["qmacn_msgs/msg/Experience"]
    fields = {f.name for f in dataclasses.fields(exp_type)}  # newer definitions: env_digest, signature

    def exp(*values):
        return exp_type(*values, *([""] if "env_digest" in fields else []),
                        *([np.zeros(0, np.uint8)] if "signature" in fields else []))

    residual = {0: (1000.0, 900.0), 1: (990.0, 880.0), 2: (970.0, 870.0)}
    serving = {0: [0, -1, -1], 1: [0, 1, -1], 2: [-1, -1, 1]}
    qos = {0: [0.5, 0.0, 0.0], 1: [0.5, 0.25, 0.0], 2: [0.0, 0.0, 0.75]}
    reward = {0: 0.0, 1: 0.5, 2: -0.25}  # r of the move that led to step k
    overlap = {0: 1.0, 1: 1 / 3, 2: 2 / 3}  # tau after reset does not count
    out = []
    for k in range(3):
        for m in range(2):
            out.append(
                (
                    "qmacn_msgs/msg/UavState",
                    k,
                    uav(hdr, 7, k, m, pt(k, m, 50), pt(k, m, 50), 50.0, residual[k][m], 0.5, True),
                )
            )
        out.append(
            (
                "qmacn_msgs/msg/UserStates",
                k,
                users(
                    hdr,
                    7,
                    k,
                    *(() if legacy else (reward[k], overlap[k])),
                    [pt(0, 0, 0)] * 3,
                    np.zeros(3, np.uint8),
                    np.zeros(3),
                    np.array(serving[k], np.int16),
                    np.zeros(3),
                    np.zeros(3),
                    np.zeros(3),
                    np.array(qos[k]),
                ),
            )
        )
        if k < 2:
            out.append(
                (
                    "qmacn_msgs/msg/Experience",
                    k,
                    exp(
                        hdr,
                        7,
                        k,
                        2,
                        1,
                        np.zeros(0, np.float32),
                        np.zeros(2, np.float32),
                        np.zeros(2, np.uint8),
                        np.float32(reward[k + 1]),
                        np.zeros(0, np.float32),
                        np.zeros(2, np.float32),
                        k == 1,
                        False,
                    ),
                )
            )
    return out


def test_rebuild_by_hand():
    (row,) = [rebuild(t) for t in collect(_tiny_episode())]
    assert row.episode == 7 and row.steps == 2 and row.mode == "training"
    assert row.total_reward == 0.25 and row.reward_source == REWARD_FROM_USERS
    assert row.mean_overlap == 0.5  # steps 1 and 2
    assert row.mean_support_rate == pytest.approx((2 / 3 + 1 / 3) / 2)  # steps 1 and 2, not the reset state
    assert row.mean_total_qos == pytest.approx((0.75 + 0.75) / 2)
    assert row.energy_consumed_j_per_uav == (30.0, 30.0)
    assert row.columns["energy_consumed_j"] == 60.0
    assert row.final_residual_j_per_uav == (970.0, 870.0)
    assert row.mean_residual_j == pytest.approx(((990 + 880) / 2 + (970 + 870) / 2) / 2)
    assert any("no EpisodeMetrics" in p for p in row.problems)


def test_rebuilt_metrics_equal_the_live_ones(tmp_path):
    run = synthetic_run(n_episodes=5, steps=7, n_uavs=3, n_users=8, seed=3, inference_from=3)
    write_run(tmp_path / "bag", run)
    assert main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert [int(r["episode"]) for r in rows] == [0, 1, 2, 3, 4]
    assert all(r["matches_live"] == "yes" and r["problems"] == r["notes"] == "" for r in rows)
    assert [r["mode"] for r in rows] == ["training"] * 3 + ["inference"] * 2
    live = [r.msg for r in run if r.topic == "/fleet/episode_metrics"]
    for row, msg in zip(rows, live, strict=True):
        assert float(row["mean_support_rate"]) == pytest.approx(msg.mean_support_rate, rel=1e-12)
        assert float(row["mean_total_qos"]) == pytest.approx(msg.mean_total_qos, rel=1e-12)
        assert float(row["energy_consumed_j_uav2"]) == pytest.approx(msg.energy_consumed_j[2], rel=1e-12)
        # UserStates carry r and tau in float64, summed in the accumulator's order: equal, in both modes
        assert row["reward_source"] == REWARD_FROM_USERS
        assert float(row["total_reward"]) == msg.total_reward
        assert float(row["mean_overlap"]) == msg.mean_overlap
    assert len({r["mean_overlap"] for r in rows}) > 1  # tau varies: a constant would not test much
    for name in ("metrics.png", "map_episode_2.png", "map_episode_4.png"):
        assert (tmp_path / "out" / name).read_bytes().startswith(PNG)
    assert "matches live" in (tmp_path / "out" / "report.txt").read_text()


def test_a_bag_from_before_userstates_reward_is_read_with_notes(tmp_path):
    run = synthetic_run(n_episodes=3, steps=5, seed=4, inference_from=2)
    write_run(tmp_path / "bag", as_legacy(run))
    assert main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert [r["matches_live"] for r in rows] == ["yes"] * 3
    live = [r.msg for r in run if r.topic == "/fleet/episode_metrics"]
    for row, msg in zip(rows[:2], live[:2], strict=True):  # training: the float32 Experience rewards
        assert row["reward_source"] == REWARD_FROM_EXPERIENCE
        assert float(row["total_reward"]) == pytest.approx(msg.total_reward, rel=1e-6, abs=1e-6)
        assert "reward from Experience (float32), overlap not rebuilt" in row["notes"]
    assert rows[2]["total_reward"] == rows[2]["reward_source"] == ""  # inference: no experiences
    assert "reward and overlap not rebuilt" in rows[2]["notes"]
    assert all(r["mean_overlap"] == "" and r["problems"] == "" for r in rows)
    assert "note: UserStates without reward and overlap" in (tmp_path / "out" / "report.txt").read_text()


@pytest.mark.parametrize("name", ["mean_total_qos", "mean_overlap", "total_reward"])
def test_a_tampered_metric_is_caught(name):
    run = synthetic_run(n_episodes=1, steps=4, inference_from=0)  # inference: the reward too
    store = fleet_typestore()
    decoded = [(TYPES[r.topic], r.timestamp_ns, store.deserialize_cdr(r.cdr(), TYPES[r.topic])) for r in run]
    (row,) = [rebuild(t) for t in collect(decoded)]
    assert compare(row) == []
    setattr(decoded[-1][2], name, getattr(decoded[-1][2], name) + 1e-6)
    (row,) = [rebuild(t) for t in collect(decoded)]
    assert [d.split(":")[0] for d in compare(row)] == [name]


def test_missing_steps_are_reported_with_exit_status_3(tmp_path):
    run = synthetic_run(n_episodes=2, steps=5)
    users = [i for i, r in enumerate(run) if r.topic == "/fleet/users"]
    lost = run.pop(users[3])  # episode 0, state after move 3
    assert lost.msg.step == 3
    write_run(tmp_path / "bag", run)
    assert main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 3
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert "UserStates missing for 1 of 5 steps (3)" in rows[0]["problems"]
    assert rows[1]["problems"] == "" and rows[1]["matches_live"] == "yes"


def test_truncated_bag_reports_and_analyzes_what_is_readable(tmp_path, capsys):
    from qmacn_ros.bag.writer import BagWriterConfig

    run = synthetic_run(n_episodes=3, steps=5)
    write_run(tmp_path / "bag", run, BagWriterConfig(flush_bytes=1000, compression="none"))  # cut in the data
    mcap = tmp_path / "bag" / "bag_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 2 // 3])
    assert (
        main([str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--episode", "0", "--episode", "9"]) == 3
    )
    report = (tmp_path / "out" / "report.txt").read_text()
    assert "complete: NO" in report and "file truncated" in report
    assert "--episode 9: no such episode" in report
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert rows[0]["matches_live"] == "yes"  # episode 0 was fully flushed before the cut
    assert len(rows) < 3 or rows[-1]["matches_live"] != "yes"
    assert (tmp_path / "out" / "map_episode_0.png").read_bytes().startswith(PNG)
    assert "complete: NO" in capsys.readouterr().out


def _with_live(row, total_reward: float):
    live = dataclasses.replace(row.rebuilt, total_reward=total_reward, mean_overlap=0.5)
    return dataclasses.replace(row, live=live)


def test_reward_tolerance_is_tight_from_userstates_and_float32_scale_from_experience():
    (row,) = [rebuild(t) for t in collect(_tiny_episode())]
    assert compare(_with_live(row, 0.25)) == []
    assert compare(_with_live(row, 0.25 + 1e-8))[0].startswith("total_reward")
    (old,) = [rebuild(t) for t in collect(_tiny_episode(legacy=True))]
    assert old.reward_source == REWARD_FROM_EXPERIENCE and old.total_reward == 0.25
    assert math.isnan(old.mean_overlap) and "overlap not rebuilt" in old.notes[0]
    assert compare(_with_live(old, 0.25 + 1e-8)) == []  # float32 rounding: within 1e-6 * sum |r_k|
    assert compare(_with_live(old, 0.25 + 1e-5))[0].startswith("total_reward")


def test_an_experience_reward_that_disagrees_with_userstates_is_reported():
    (row,) = [rebuild(t) for t in collect(_tiny_episode())]
    assert not any("Experience reward" in p for p in row.problems)
    messages = []
    for topic, k, msg in _tiny_episode():
        if "Experience" in topic and k == 1:
            msg = dataclasses.replace(msg, reward=np.float32(-0.5))  # UserStates of step 2 say -0.25
        messages.append((topic, k, msg))
    (row,) = [rebuild(t) for t in collect(messages)]
    assert "Experience reward differs from UserStates reward at 1 step(s), first step 1" in row.problems
    assert row.total_reward == 0.25  # the float64 UserStates rewards still give the total


def test_a_replayed_experience_is_left_out_and_noted_not_a_restart():
    """#26: a replay of a step's Experience (recorded because it was on the topic) is no new episode."""
    episode = _tiny_episode()
    replays = [m for m in episode if "Experience" in m[0]]
    (clean,) = [rebuild(t) for t in collect(episode)]
    (row,) = [rebuild(t) for t in collect([*episode, *replays, *replays])]  # before the fix: 3 traces
    assert row.problems == clean.problems and row.columns == clean.columns and row.total_reward == 0.25
    assert row.notes == ("4 Experience messages of steps already recorded left out (replays)",)


def test_reward_without_experiences_comes_from_userstates():
    (row,) = [rebuild(t) for t in collect(m for m in _tiny_episode() if "Experience" not in m[0])]
    assert row.total_reward == 0.25 and row.reward_source == REWARD_FROM_USERS
    (old,) = [rebuild(t) for t in collect(m for m in _tiny_episode(legacy=True) if "Experience" not in m[0])]
    assert math.isnan(old.total_reward) and old.reward_source == ""
    assert old.notes == ("UserStates without reward and overlap (recorded before they were added): "
                         "reward and overlap not rebuilt",)


def test_a_restarted_sim_counting_episodes_again_gives_separate_rows(tmp_path):
    first = synthetic_run(n_episodes=2, steps=3, seed=1)
    second = synthetic_run(n_episodes=2, steps=3, seed=2, t0_ns=first[-1].timestamp_ns + 10**9)
    write_run(tmp_path / "bag", first + second)
    assert main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 3
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert [int(r["episode"]) for r in rows] == [0, 1, 0, 1]
    assert all(r["matches_live"] == "yes" for r in rows)
    assert [r["problems"] for r in rows[:2]] == ["", ""]
    assert all("recorded 2 times" in r["problems"] for r in rows[2:])


def test_inconsistent_messages_are_ignored_and_reported_not_fatal(tmp_path):
    run = synthetic_run(n_episodes=1, steps=4)
    users = [r for r in run if r.topic == "/fleet/users"]
    users[2].msg.qos = users[2].msg.qos[:-1]  # one value short
    users[3].msg.qos = np.full_like(users[3].msg.qos, np.nan)
    users[4].msg.overlap = math.inf
    exp = [r for r in run if r.topic == "/fleet/experience"]
    exp[0].msg.reward = np.float32(np.inf)
    write_run(tmp_path / "bag", run)
    assert main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 3
    report = (tmp_path / "out" / "report.txt").read_text()
    assert "UserStates of episode 0 step 2 ignored: 5 positions but qos has 4 values" in report
    assert "UserStates of episode 0 step 3 ignored: qos contains NaN" in report
    assert "Experience of episode 0 step 0 ignored: reward is NaN or infinite" in report
    assert "UserStates of episode 0 step 4 ignored: reward or overlap is NaN or infinite" in report
    assert "UserStates missing for 3 of 4 steps (2, 3, 4)" in report
