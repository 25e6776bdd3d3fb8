"""scripts/fleet.sh with a rogue participant on its ROS domain gives the same per-episode results (#13).

The rogue (test/rogue_participant.py) runs as its own process without the fleet's keys: it republishes
altered, re-checksummed parameter packets with higher versions, injects moves, observations, experiences
and version claims. Two seeded runs, without and with it, must agree episode by episode.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FLEET = ROOT / "scripts" / "fleet.sh"
ROGUE = Path(__file__).resolve().parent / "rogue_participant.py"
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros"

pytestmark = [pytest.mark.processes,
              pytest.mark.skipif(not (EXE / "sim").exists(), reason="not set up: run scripts/setup.sh")]


def fleet_run(out: Path, domain: int, *extra: str, timeout_s: float = 400) -> dict:
    """fleet.sh's summary of a seeded run (``extra``: more options; test_fleet_oversized_script's too)."""
    # 4 x 45 = 180 transitions: the learner trains after episode 3, the inference episode flies v2
    proc = subprocess.run(["bash", str(FLEET), "--out", str(out), "--domain-id", str(domain),
                           "--training", "4", "--inference", "1", "--max-steps", "45", "--seed", "3",
                           "--move-timeout", "5", "--no-analyze", *extra],
                          capture_output=True, text=True, timeout=timeout_s)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


def clean_and_attacked(tmp_path: Path, domain: int, participant: Path, up: str, *extra: str,
                       timeout_s: float = 400) -> tuple[dict, dict, dict]:
    """The summaries of a clean fleet_run and of one beside ``participant`` (a script run as
    ``participant 4 OUT.json`` that prints ``up`` once ready), and what the participant sent."""
    clean = fleet_run(tmp_path / "clean", domain, *extra, timeout_s=timeout_s)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    sent_file = tmp_path / "participant.json"
    proc = subprocess.Popen([sys.executable, str(participant), "4", str(sent_file)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == up
        attacked = fleet_run(tmp_path / "attacked", domain, *extra, timeout_s=timeout_s)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    return clean, attacked, json.loads(sent_file.read_text())


def test_rogue_beside_fleet_sh_changes_nothing(tmp_path):
    clean, attacked, sent = clean_and_attacked(tmp_path, 201 + os.getpid() % 30, ROGUE, "rogue up")
    assert sent["moves"] > 0 and sent["parameters"] > 0 and sent["experiences"] > 0, sent
    assert attacked["per_episode"] == clean["per_episode"]
    assert [e["policy_version"] for e in clean["per_episode"]] == [1, 1, 1, 1, 2]
    assert clean["auth_rejections"] == {}
    rejected = attacked["auth_rejections"]
    # the rogue's moves that reached the sim were all rejected (the results above are unchanged); moves it
    # sent before its publisher matched the sim's subscription, or after the run, never arrive, so the
    # count is not compared with everything it sent (a fresh clone here counted 1736 of 1800)
    assert rejected.get("auth_missing_signature", 0) + rejected.get("auth_bad_signature", 0) > 0
    assert attacked["move_timeouts"] == clean["move_timeouts"] == 0
