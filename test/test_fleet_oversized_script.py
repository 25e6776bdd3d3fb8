"""scripts/fleet.sh beside a participant sending oversized messages gives a clean run's results (#26 item 3).

The participant (test/oversized_participant.py, no keys) sends 1.6 MB status arrays on every status topic
three times a second and parameter packets with 100 000 names every second. The sim, the learner and the
agents reject them from their raw bytes, by length, before rclpy converts them (docs/fleet.md "Bounded cost
per message"): the run exits 0 with the clean run's per-episode results, the sim's summary counts the
arrays (``admission_rejections``), and every agent and the learner log what reached them (their counts
are in their ``/diagnostics``, test_fleet_diagnostics). Both runs record: the recorder checks every
message of the table's topics against the same limits before it writes it, so the oversized ones are
counted (its ``/diagnostics``, in the bag) and not written, the bag is complete and analyses green, and
every genuine message of the clean run's bag passes the limits.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from test_fleet_auth_script import EXE, clean_and_attacked

ATTACKER = Path(__file__).resolve().parent / "oversized_participant.py"
N_UAVS = 4  # the default profile's
STATUS_TOPICS = [f"/fleet/uav_{m}/policy_status" for m in range(N_UAVS)] + ["/fleet/learner_status"]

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


def _recorded(out: Path) -> tuple[object, dict[str, str]]:
    """The run's bag, after ``qmacn-analyze`` passed on it (every step recorded, every episode matching the
    live metrics), and the recorder's last ``recorder: bag`` diagnostics values in it."""
    from qmacn_ros.bag.analyze import main as analyze_main
    from qmacn_ros.bag.reader import read_bag

    assert analyze_main([str(out / "bag"), "--out", str(out / "analysis"), "--keys", str(out / "keys")]) == 0
    contents = read_bag(out / "bag")
    assert contents.complete, contents.problems
    values: dict[str, str] = {}
    for message in contents.messages:
        if message.topic == "/diagnostics":
            for status in contents.decode(message).status:
                if status.name == "recorder: bag":
                    values = {kv.key: kv.value for kv in status.values}
    return contents, values


def test_oversized_messages_beside_fleet_sh_change_nothing(tmp_path):
    from bag_limits import check_bag

    from qmacn_ros.interface.profile import resolve_profile

    clean, attacked, sent = clean_and_attacked(tmp_path, 171 + os.getpid() % 28, ATTACKER, "oversized up",
                                               timeout_s=800)
    assert sent["status_arrays"] > 0 and sent["parameter_packets"] > 0, sent
    assert attacked["per_episode"] == clean["per_episode"]
    assert attacked["move_timeouts"] == clean["move_timeouts"] == 0
    assert clean.get("admission_rejections") == {}
    # every array that reached the sim was rejected unread (those sent before discovery matched never arrive,
    # so the count is not compared with what was sent)
    assert attacked["admission_rejections"].get("size_limit", 0) > 0, attacked["admission_rejections"]
    assert set(attacked["admission_rejections"]) == {"size_limit"}
    logged = _logged_rejections(tmp_path / "attacked")
    assert {f"fleet.uav_{m}.agent" for m in range(N_UAVS)} | {"learner", "sim", "recorder"} <= logged, logged
    assert _logged_rejections(tmp_path / "clean") == set()

    # the recorder: a genuine message is never refused, an oversized one never written
    profile = resolve_profile("")
    clean_bag, clean_values = _recorded(tmp_path / "clean")
    checked, refused = check_bag(clean_bag, profile)
    assert refused == {} and sum(checked.values()) > 1000, (refused, checked)
    assert set(STATUS_TOPICS) <= set(checked)  # the discovered status topics too
    assert clean_values["rejected messages"] == "0", clean_values
    bag, values = _recorded(tmp_path / "attacked")
    checked, refused = check_bag(bag, profile)
    assert refused == {}, refused
    assert set(STATUS_TOPICS) <= set(checked)  # the genuine statuses are there, none of the 1.6 MB arrays
    assert max(len(m.data) for m in bag.messages if m.topic in STATUS_TOPICS) < 200
    assert int(values["rejected: size_limit"]) > 0 and values["rejected messages"] == values[
        "rejected: size_limit"], values
