"""Gaps: messages per topic against the steps played, per episode (``qmacn-analyze``'s gap report).

For an episode of ``T`` steps (its recorded ``EpisodeMetrics.steps``) the sim publishes, by the
recording contract (docs/architecture.md "Recording"): per UAV m an ``Observation`` for ``k = 0..T-1``
and ``UavState`` for ``k = 0..T``; ``UserStates`` for ``k = 0..T``; in training an ``Experience`` for
``k = 0..T-1``; and agent m answers with a ``Move`` for every ``k`` at which UAV m is alive (the
``UavState`` of step ``k`` says so). Every missing message is a gap; a missing move is explained when
the episode had at least as many move timeouts (a move that never came is hovered, and not recorded).
``(episode, step)`` and the UAV are read from the raw CDR (:mod:`qmacn_ros.interface.cdr`), nothing is
decoded.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

from qmacn_ros.bag.metrics import EpisodeTrace
from qmacn_ros.bag.reader import RawMessage
from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import header_episode_step

OBSERVATION = topics.OBSERVATION.msgtype  # the message types of the fleet's topic table
MOVE = topics.MOVE.msgtype
EXPERIENCE = topics.EXPERIENCE.msgtype


@dataclass
class StepIndex:
    """Which ``(episode, step)`` each per-step topic holds: kind -> uav (-1: none) -> episode -> steps."""

    steps: dict[str, dict[int, dict[int, set[int]]]] = field(
        default_factory=lambda: defaultdict(lambda: defaultdict(lambda: defaultdict(set))))
    recorded: set[str] = field(default_factory=set)  # kinds with at least one message in the bag
    unreadable: int = 0


def index_steps(messages: list[RawMessage]) -> StepIndex:
    """Index ``messages``. A kind never seen in the bag (a bag of the state topics only) is not checked;
    one seen for any UAV is checked for every UAV."""
    index = StepIndex()
    for message in messages:
        if message.msgtype == EXPERIENCE:
            kind, uav = "Experience", -1
        elif message.msgtype in (OBSERVATION, MOVE):
            row = topics.OBSERVATION if message.msgtype == OBSERVATION else topics.MOVE
            uav = row.uav_of(message.topic)  # /<namespace>/uav_<m>/observation (or move)
            if uav is None:
                continue
            kind = "Observation" if row is topics.OBSERVATION else "Move"
        else:
            continue
        try:
            episode, step = header_episode_step(message.data)
        except ValueError:
            index.unreadable += 1
            continue
        index.steps[kind][uav][episode].add(step)
        index.recorded.add(kind)
    return index


def _absent(name: str, present: set[int], expected: list[int]) -> tuple[int, str]:
    absent = sorted(set(expected) - present)
    if not absent:
        return 0, ""
    shown = ", ".join(map(str, absent[:10])) + (" ..." if len(absent) > 10 else "")
    return len(absent), f"{name} missing for {len(absent)} of {len(expected)} steps ({shown})"


def episode_gaps(trace: EpisodeTrace, index: StepIndex, n_uavs: int) -> tuple[list[str], list[str]]:
    """(problems, notes) of one finished episode's per-step topics."""
    live = trace.live
    if live is None or trace.occurrence:
        return [], []  # unfinished or repeated episode numbers: metrics.rebuild reports those
    steps, e = int(live.steps), trace.episode
    problems, notes = [], []
    moves_missing = 0
    for m in range(n_uavs):
        if "Observation" in index.recorded:
            _, text = _absent(f"Observation of UAV {m}", index.steps["Observation"][m][e], list(range(steps)))
            problems += [text] if text else []
        if "Move" not in index.recorded:
            continue
        alive = [k for k in range(steps) if trace.uav.get(k, {}).get(m, (0, 0, 0, True))[3]]
        n, text = _absent(f"Move of UAV {m}", index.steps["Move"][m][e], alive)
        if text:
            moves_missing += n
            (notes if moves_missing <= int(live.move_timeouts) else problems).append(
                text + (" (move timeouts)" if moves_missing <= int(live.move_timeouts) else ""))
    if str(live.mode) == "training" and "Experience" in index.recorded and not trace.rewards:
        _, text = _absent("Experience", index.steps["Experience"][-1][e], list(range(steps)))  # all lost
        problems += [text] if text else []  # (a partial loss: metrics.rebuild reports it)
    return problems, notes


def gap_lines(traces: list[EpisodeTrace], index: StepIndex, n_uavs: int) -> list[str]:
    """One line per topic kind: messages recorded against messages expected over the finished episodes."""
    expected: dict[str, int] = defaultdict(int)
    got: dict[str, int] = defaultdict(int)
    for t in traces:
        if t.live is None or t.occurrence:
            continue
        steps, e = int(t.live.steps), t.episode
        for m in range(n_uavs):
            if "Observation" not in index.recorded or "Move" not in index.recorded:
                continue
            expected["Observation"] += steps
            got["Observation"] += len(index.steps["Observation"][m][e] & set(range(steps)))
            alive = {k for k in range(steps) if t.uav.get(k, {}).get(m, (0, 0, 0, True))[3]}
            expected["Move"] += len(alive)
            got["Move"] += len(index.steps["Move"][m][e] & alive)
        for m in range(n_uavs):
            expected["UavState"] += steps + 1
            got["UavState"] += sum(1 for k in range(steps + 1) if m in t.uav.get(k, {}))
        expected["UserStates"] += steps + 1
        got["UserStates"] += sum(1 for k in range(steps + 1) if k in t.users)
        if str(t.live.mode) == "training" and "Experience" in index.recorded:
            expected["Experience"] += steps
            got["Experience"] += len(index.steps["Experience"][-1][e] & set(range(steps)))
    lines = []
    for kind in ("Observation", "Move", "UavState", "UserStates", "Experience"):
        if expected[kind]:
            lack = expected[kind] - got[kind]
            tail = f" ({lack} missing)" if lack else ""
            lines.append(f"  {kind}: {got[kind]} of {expected[kind]} expected{tail}")
    return lines
