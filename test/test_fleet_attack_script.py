"""scripts/fleet.sh with the keyless attacker (qmacn_ros/nodes/attacker.py) on its domain (#26 item 4).

One clean seeded run, then the same run (a) with forged unsigned ``EpisodeMetrics`` published live,
(b) under a flood of junk moves on UAV 0's move topic, (c) with every genuine signed control message
replayed unchanged (0.5 s later and at the next episode boundary) and (d) as (c) plus the clean run's
signed messages from its bag, on the clean run's key folder reused (a new run id). The fleet exits 0 every
time; the analysis (``qmacn-analyze --keys``, run by fleet.sh) leaves the forged metrics out and counts
them, the sim, agents and learner count the junk and the replays (``stale_step``, ``stale_status``,
``param_old_version``; the earlier run's ``auth_other_run``) in the summary and in ``/diagnostics``
(recorded in the bag), no wait hits its bound, and the per-episode results equal the clean run's (under
the flood: wherever no genuine move timed out).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import unique_domain_id

ROOT = Path(__file__).resolve().parents[1]
FLEET = ROOT / "scripts" / "fleet.sh"
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros"
# 3 short episodes (2 training, 1 inference); a long move timeout: a loaded machine's slow answer is no
# genuine timeout
RUN = ["--training", "2", "--inference", "1", "--max-steps", "20", "--seed", "3", "--move-timeout", "5",
       "--timeout", "900"]

# junk moves/s: what the sim rejects on this 2-core machine even while other jobs load it (a loaded sim
# takes ~0.3 ms a junk move; a faster flood stalls the run: bench/fleet_attack.py measures 5 000/s and up)
FLOOD_RATE = "200"

pytestmark = [pytest.mark.processes, pytest.mark.slow,
              pytest.mark.skipif(not (EXE / "sim").exists(), reason="not set up: run scripts/setup.sh")]


def _fleet(out: Path, domain: int, *extra: str) -> dict:
    proc = subprocess.run(["bash", str(FLEET), "--out", str(out), "--domain-id", str(domain), *RUN, *extra],
                          capture_output=True, text=True, timeout=1000)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("clean") / "run"
    return out, _fleet(out, unique_domain_id())


def _attacked(tmp_path: Path, reaper: list, *attack: str, fleet_args: tuple[str, ...] = ()
              ) -> tuple[Path, dict, dict]:
    """fleet.sh (with ``fleet_args``) and ``python -m qmacn_ros.nodes.attacker ATTACK...`` beside it
    (niced): its run folder, summary and what the attacker sent."""
    domain, sent_file = unique_domain_id(), tmp_path / "attacker.json"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    attacker = subprocess.Popen(["nice", "-n", "19", sys.executable, "-m", "qmacn_ros.nodes.attacker",
                                 "--out", str(sent_file), *attack], env=env, cwd=ROOT, start_new_session=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    reaper.append(attacker)
    try:
        summary = _fleet(tmp_path / "run", domain, *fleet_args)
    finally:
        attacker.send_signal(signal.SIGINT)
        log, _ = attacker.communicate(timeout=30)
    assert attacker.returncode == 0 and log.startswith("attacker up"), log
    return tmp_path / "run", summary, json.loads(sent_file.read_text())


def _sim_rejected_in_diagnostics(bag: Path) -> list[int]:
    """Every recorded ``sim: lockstep`` status's "rejected messages" value, in order."""
    from qmacn_ros.bag.reader import read_bag

    contents = read_bag(bag, topics=["/diagnostics"])
    values = []
    for message in contents.messages:
        for status in contents.decode(message).status:
            if status.name == "sim: lockstep":
                values += [int(kv.value) for kv in status.values if kv.key == "rejected messages"]
    return values


def _rejections_in_diagnostics(bag: Path) -> dict[str, dict[str, int]]:
    """Per recorded status name (``sim: lockstep``, ``uav_<m>/agent: policy``, ``learner: training``), the
    largest value each of its ``rejected: <reason>`` keys reached."""
    from qmacn_ros.bag.reader import read_bag

    contents = read_bag(bag, topics=["/diagnostics"])
    seen: dict[str, dict[str, int]] = {}
    for message in contents.messages:
        for status in contents.decode(message).status:
            for kv in status.values:
                if kv.key.startswith("rejected: "):
                    reasons = seen.setdefault(status.name, {})
                    reason = kv.key.removeprefix("rejected: ")
                    reasons[reason] = max(reasons.get(reason, 0), int(kv.value))
    return seen


def _episodes_without_notes(run: Path) -> list[dict]:
    """analysis/episodes.csv without its ``notes`` (they say when replayed experiences were left out)."""
    with (run / "analysis" / "episodes.csv").open() as fh:
        return [{k: v for k, v in row.items() if k != "notes"} for row in csv.DictReader(fh)]


AGENTS = [f"uav_{m}/agent: policy" for m in range(4)]
REPLAYED = ["/fleet/experience", "/fleet/actor_parameters", "/fleet/learner_status", "/fleet/recorder_status",
            *[f"/fleet/uav_{m}/{t}" for m in range(4) for t in ("observation", "move", "policy_status")]]


def _same_results_no_bound_hit(out: Path, summary: dict, clean: tuple[Path, dict]) -> None:
    clean_out, clean_summary = clean
    assert summary["episodes"] == clean_summary["episodes"] == 3
    assert summary["steps"] == clean_summary["steps"] == 60
    assert summary["per_episode"] == clean_summary["per_episode"]
    assert _episodes_without_notes(out) == _episodes_without_notes(clean_out)
    # replayed old statuses (version 0) held no episode boundary and no step to its bound
    assert (summary["sync_timeouts"], summary["backpressure_timeouts"], summary["move_timeouts"]) == (0, 0, 0)
    notes = [row["notes"] for row in csv.DictReader((out / "analysis" / "episodes.csv").open())]
    assert "Experience messages of steps already recorded left out (replays)" in notes[0], notes


def test_replayed_genuine_messages_of_this_run_are_counted_and_change_no_result(clean, tmp_path, reaper):
    out, summary, sent = _attacked(tmp_path, reaper, "replay")
    # every signed control topic captured, each message sent again after 0.5 s and (but for the last
    # episode's) at the next episode boundary: (0, 0) comes back in episode 1
    assert sent["mode"] == "replay" and sent["boundaries"] == 3 and sent["from_bag_total"] == 0, sent
    assert set(sent["captured"]) == set(REPLAYED), sent
    assert all(sent["resent"][t] >= sent["captured"][t] for t in REPLAYED), sent
    assert sent["resent"]["/fleet/uav_0/observation"] == 60 + 40, sent  # 60 delayed, 2 episodes again
    _same_results_no_bound_hit(out, summary, clean)
    # genuine and of this run: no authentication failure, every replay caught by freshness
    assert summary["auth_rejections"] == {}, summary["auth_rejections"]
    sim = summary["dropped_moves"]
    moves = sum(sent["resent"][f"/fleet/uav_{m}/move"] for m in range(4))
    statuses = sum(sent["resent"][t] for t in REPLAYED if t.endswith("status"))
    assert 0 < sim["stale_step"] <= moves and 0 < sim["stale_status"] <= statuses, (sim, sent)
    reported = _rejections_in_diagnostics(out / "bag")
    assert 0 < reported["sim: lockstep"]["stale_step"] <= sim["stale_step"], reported
    for m, agent in enumerate(AGENTS):  # replayed observations answered never, parameters never taken
        assert 0 < reported[agent]["stale_step"] <= sent["resent"][f"/fleet/uav_{m}/observation"], reported
        assert 0 < reported[agent]["param_old_version"] <= sent["resent"]["/fleet/actor_parameters"]
    assert 0 < reported["learner: training"]["stale_step"] <= sent["resent"]["/fleet/experience"], reported
    assert not any("auth_" in reason for reasons in reported.values() for reason in reasons), reported


def test_an_earlier_runs_messages_on_reused_keys_are_rejected_as_another_runs(clean, tmp_path, reaper):
    clean_out, _ = clean
    keys = tmp_path / "keys"  # the clean run's key folder, reused: fleet.sh gives it a new run id
    shutil.copytree(clean_out / "keys", keys)
    earlier_run = (keys / "run.id").read_text()
    out, summary, sent = _attacked(tmp_path, reaper, "replay", "--from-bag", str(clean_out / "bag"),
                                   fleet_args=("--keys", str(keys)))
    assert (keys / "run.id").read_text() != earlier_run
    # the clean run's observations, moves, experiences (each after this run's of the same step),
    # parameters and statuses (at every episode boundary)
    assert sent["bag_messages"] > 0 and sent["from_bag_total"] > 0, sent
    assert set(sent["from_bag"]) >= {
        "/fleet/experience", "/fleet/actor_parameters", "/fleet/learner_status",
        *[f"/fleet/uav_{m}/{t}" for m in range(4) for t in ("observation", "move", "policy_status")]}, sent
    _same_results_no_bound_hit(out, summary, clean)
    other = "auth_other_run"
    bag_moves = sum(sent["from_bag"][f"/fleet/uav_{m}/move"] for m in range(4))
    bag_statuses = sum(n for t, n in sent["from_bag"].items() if t.endswith("status"))
    assert 0 < summary["auth_rejections"][other] <= bag_moves + bag_statuses, (summary, sent)
    assert set(summary["auth_rejections"]) == {other}, summary["auth_rejections"]
    reported = _rejections_in_diagnostics(out / "bag")
    assert 0 < reported["sim: lockstep"][other] <= summary["auth_rejections"][other], reported
    for m, agent in enumerate(AGENTS):
        mine = sent["from_bag"][f"/fleet/uav_{m}/observation"] + sent["from_bag"]["/fleet/actor_parameters"]
        assert 0 < reported[agent][other] <= mine, reported
    bag_learner = sent["from_bag"]["/fleet/experience"] + sum(
        n for t, n in sent["from_bag"].items() if t.endswith("policy_status"))
    assert 0 < reported["learner: training"][other] <= bag_learner, reported
    assert summary["dropped_moves"]["stale_step"] > 0  # this run's own replays, as above


def test_forged_episode_metrics_live_are_ignored_and_counted(clean, tmp_path, reaper):
    clean_out, clean_summary = clean
    out, summary, sent = _attacked(tmp_path, reaper, "forge-metrics", "--count", "3")
    # the attacker saw the sim's first (signed) metrics and answered with 3 forged copies of episode 0
    assert sent["forged"] == 3 and sent["episodes"] == [0] and sent["genuine_seen"] >= 1, sent
    report = (out / "analysis" / "report.txt").read_text()
    assert "untrusted EpisodeMetrics ignored: 3" in report, report
    assert report.count("EpisodeMetrics of episode 0 on /fleet/episode_metrics at") == 3
    assert report.count("ignored: unsigned") == 3
    assert "untrusted EpisodeMetrics ignored: 0" in (clean_out / "analysis" / "report.txt").read_text()
    # the results: the sim's and the analysis's, episode by episode
    assert len(clean_summary["per_episode"]) == 3
    assert summary["per_episode"] == clean_summary["per_episode"]
    assert ((out / "analysis" / "episodes.csv").read_text()
            == (clean_out / "analysis" / "episodes.csv").read_text())


def test_a_flood_of_junk_moves_is_counted_and_changes_no_result(clean, tmp_path, reaper):
    clean_out, clean_summary = clean
    out, summary, sent = _attacked(tmp_path, reaper, "flood", "--uav", "0", "--rate", FLOOD_RATE)
    assert sent["sent"] > 0 and sent["mode"] == "flood", sent
    # the fleet finished every episode and step (fleet.sh's analysis found every step in the bag: exit 0)
    assert summary["episodes"] == clean_summary["episodes"] == 3
    assert summary["steps"] == clean_summary["steps"] == 60
    # the junk that reached the sim is counted in its summary ...
    junk = sum(summary["dropped_moves"].values()) - sum(clean_summary["dropped_moves"].values())
    assert 0 < junk <= sent["sent"], (summary["dropped_moves"], clean_summary["dropped_moves"], sent)
    # ... and in /diagnostics (the recorded reports; the last ones may precede the last junk)
    reported = _sim_rejected_in_diagnostics(out / "bag")
    assert reported and 0 < max(reported) <= sum(summary["dropped_moves"].values()), reported
    clean_reported = _sim_rejected_in_diagnostics(clean_out / "bag")
    assert clean_reported and max(clean_reported) <= sum(clean_summary["dropped_moves"].values())
    if summary["move_timeouts"] == 0:  # no genuine move lost to the flood: the clean run's results
        assert summary["per_episode"] == clean_summary["per_episode"]
        assert ((out / "analysis" / "episodes.csv").read_text()
                == (clean_out / "analysis" / "episodes.csv").read_text())
