"""scripts/fleet.sh beside a participant sending oversized messages gives a clean run's results (#26 item 3).

The participant (test/oversized_participant.py, no keys) sends 1.6 MB status arrays on every status topic
three times a second and parameter packets with 100 000 names every second. The sim, the learner and the
agents reject them from their raw bytes, by length, before rclpy converts them (docs/fleet.md "Bounded cost
per message"): the run exits 0 with the clean run's per-episode results, the sim's summary counts the
arrays (``admission_rejections``), and every agent and the learner log what reached them (their counts
are in their ``/diagnostics``, test_fleet_diagnostics). The runs record no bag: the recorder would write
every such array of the status topics it discovers (docs/fleet.md "Bounded cost per message").
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from test_fleet_auth_script import EXE, clean_and_attacked

ATTACKER = Path(__file__).resolve().parent / "oversized_participant.py"
N_UAVS = 4  # the default profile's

pytestmark = [pytest.mark.processes,
              pytest.mark.skipif(not (EXE / "sim").exists(), reason="not set up: run scripts/setup.sh")]


def _logged_rejections(out: Path) -> set[str]:
    """The nodes that logged an oversized message rejected unread (``[fleet.uav_1.agent]``, ``[learner]``)."""
    logged = set()
    for log in (out / "logs").glob("*.log"):
        for line in log.read_text(errors="replace").splitlines():
            if "]: rejected unread " in line and "size_limit" in line:
                logged.add(line.split("]: rejected unread")[0].rsplit("[", 1)[1])
    return logged


def test_oversized_messages_beside_fleet_sh_change_nothing(tmp_path):
    clean, attacked, sent = clean_and_attacked(tmp_path, 171 + os.getpid() % 28, ATTACKER, "oversized up",
                                               "--no-record", timeout_s=800)
    assert sent["status_arrays"] > 0 and sent["parameter_packets"] > 0, sent
    assert attacked["per_episode"] == clean["per_episode"]
    assert attacked["move_timeouts"] == clean["move_timeouts"] == 0
    assert clean.get("admission_rejections") == {}
    # every array that reached the sim was rejected unread (those sent before discovery matched never arrive,
    # so the count is not compared with what was sent)
    assert attacked["admission_rejections"].get("size_limit", 0) > 0, attacked["admission_rejections"]
    assert set(attacked["admission_rejections"]) == {"size_limit"}
    logged = _logged_rejections(tmp_path / "attacked")
    assert {f"fleet.uav_{m}.agent" for m in range(N_UAVS)} | {"learner", "sim"} <= logged, logged
    assert _logged_rejections(tmp_path / "clean") == set()
