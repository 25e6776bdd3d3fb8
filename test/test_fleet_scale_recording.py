"""#27 item 3: a fleet of more than a few UAVs records every state (docs/recording.md "Lossless recording").

Before this, the recorder's executor took one message per subscription per wait, so the ``UavState``
topic (M messages a step, one reader) fell behind the others, and the backpressure, which followed the
``UserStates`` alone, let the sim run on: at 16 UAVs the bag lost ``UavState`` messages (history
overwritten, and what was still queued when fleet.sh stopped the recorder), the analysis failed and
fleet.sh exited 1. Here 8 UAVs in 2 agent processes of 4 (the scale8 profile): every message of every
step is in the bag and the analysis matches the live metrics."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_fleet_script import EXE, ROOT, children, launch

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")

EPISODES, STEPS, M = 3, 20, 8


@pytest.mark.processes
def test_an_8_uav_fleet_in_groups_of_4_records_every_state(tmp_path, reaper):
    out = tmp_path / "run"
    proc = launch(out, "--profile", str(ROOT / "config" / "scale8.yaml"), "--agents-per-process", "4",
                  "--training", str(EPISODES - 1), "--inference", "1", "--max-steps", str(STEPS),
                  "--move-timeout", "5", timeout_s=600)
    reaper.append(proc)
    log, _ = proc.communicate(timeout=620)
    assert proc.returncode == 0, log
    assert "agents: 2 processes of up to 4 UAVs" in log
    assert sorted(children(out)) == ["agents_0-3", "agents_4-7", "learner", "recorder", "sim"]
    assert "every step recorded, every episode matches the live metrics" in log
    report = (out / "analysis" / "report.txt").read_text()
    states = EPISODES * (STEPS + 1)  # the state before every move and the last one of each episode
    for kind, n in (("Observation", EPISODES * STEPS * M), ("Move", EPISODES * STEPS * M),
                    ("UavState", states * M), ("UserStates", states), ("Experience", (EPISODES - 1) * STEPS)):
        assert f"  {kind}: {n} of {n} expected\n" in report, report
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == EPISODES and summary["steps"] == EPISODES * STEPS
    assert summary["backpressure_timeouts"] == 0 and summary["final_drain_s"] >= 0.0
    # the mechanism, whatever the speed: in the order the recorder wrote them, every UavState of a state
    # comes before the UserStates of the state max_steps_ahead (20) + 2 later (the sim opens no state
    # further ahead of the last state written with all its UavState); before #27 item 3 the UavState
    # reader fell ever further behind (at 16 UAVs, step 6's were written after 25 steps of UserStates)
    users_at, last_uav_at = written_order(out / "bag")
    assert len(users_at) == states and len(last_uav_at) == states
    order = sorted(users_at)  # the states in play order
    late = [s for i, s in enumerate(order[:-22]) if last_uav_at[s] > users_at[order[i + 22]]]
    assert late == [], late  # the bags of 16-UAV runs before the change: 92 of 122 states late


def written_order(bag: Path) -> tuple[dict, dict]:
    """Per state (episode, step): the write position of its UserStates and of its last UavState."""
    from mcap.reader import make_reader

    from qmacn_ros.interface.cdr import header_episode_step

    users_at, last_uav_at = {}, {}
    position = 0
    for path in sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1])):
        with path.open("rb") as f:
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
                position += 1
                if channel.topic == "/fleet/users":
                    users_at[header_episode_step(message.data)] = position
                elif channel.topic == "/fleet/uav_states":
                    last_uav_at[header_episode_step(message.data)] = position
    return users_at, last_uav_at
