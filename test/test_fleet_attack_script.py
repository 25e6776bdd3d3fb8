"""scripts/fleet.sh with the keyless attacker (qmacn_ros/nodes/attacker.py) on its domain (#26 item 4).

One clean seeded run, then the same run (a) with forged unsigned ``EpisodeMetrics`` published live and
(b) under a flood of junk moves on UAV 0's move topic. The fleet exits 0 both times; the analysis
(``qmacn-analyze --keys``, run by fleet.sh) leaves the forged metrics out and counts them, the sim counts
the junk in its summary and in ``/diagnostics`` (recorded in the bag), and the per-episode results equal
the clean run's (under the flood: wherever no genuine move timed out).
"""

from __future__ import annotations

import json
import os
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


def _fleet(out: Path, domain: int) -> dict:
    proc = subprocess.run(["bash", str(FLEET), "--out", str(out), "--domain-id", str(domain), *RUN],
                          capture_output=True, text=True, timeout=1000)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("clean") / "run"
    return out, _fleet(out, unique_domain_id())


def _attacked(tmp_path: Path, reaper: list, *attack: str) -> tuple[Path, dict, dict]:
    """fleet.sh with ``python -m qmacn_ros.nodes.attacker ATTACK...`` beside it (niced): its run folder,
    summary and what the attacker sent."""
    domain, sent_file = unique_domain_id(), tmp_path / "attacker.json"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    attacker = subprocess.Popen(["nice", "-n", "19", sys.executable, "-m", "qmacn_ros.nodes.attacker",
                                 "--out", str(sent_file), *attack], env=env, cwd=ROOT, start_new_session=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    reaper.append(attacker)
    try:
        summary = _fleet(tmp_path / "run", domain)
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
