"""The fleet's health for ``/diagnostics``, without ROS: counters in, levels, messages and values out.

Every node gathers its counters into a snapshot (:class:`SimHealth`, :class:`AgentHealth`,
:class:`LearnerHealth`, :class:`RecorderHealth`) on a steady (wall-clock) timer; a judge (:func:`judge_sim`,
...) turns the snapshot, the one before it (the window of rates and "new since") and the node's thresholds
(the ``diagnostics_*`` parameters below, ``config/fleet.yaml``) into :class:`Status` records, which
``nodes/diagnostics.py`` converts into a ``diagnostic_msgs/DiagnosticArray``. The conventions are
``diagnostic_updater``'s: the name ``"<node>: <what>"``, ``hardware_id`` the thing the status is about
(``uav_<m>``, or the node), values as strings, the level the worst of the checks and the message their
texts joined (the OK text when every check passes). The thresholds are documented in docs/fleet.md
"Diagnostics".

A stalled agent cannot report itself: the sim, which sees every UAV's moves and timeouts, judges each
UAV's agent (``"sim: uav_<m> agent"``) from its consecutive move timeouts and how long the open step
has waited for its move.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from qmacn_ros.schema import ConfigError, bounded

OK, WARN, ERROR, STALE = 0, 1, 2, 3  # diagnostic_msgs/DiagnosticStatus levels
LEVELS = ("OK", "WARN", "ERROR", "STALE")


@dataclass(frozen=True)
class Status:
    """One ``DiagnosticStatus``: level, name ``"<node>: <what>"``, message, hardware id, key/values."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: tuple[tuple[str, str], ...]


def status(name: str, hardware_id: str, checks: Iterable[tuple[int, str]], ok_message: str,
           values: Mapping[str, Any]) -> Status:
    """The status of ``checks`` (level, text): the worst level, the texts of the failed ones (worst
    first), or ``ok_message`` when all pass; values become strings (floats with 4 significant digits)."""
    failed = sorted((c for c in checks if c[0] > OK), key=lambda c: -c[0])
    level = failed[0][0] if failed else OK
    message = "; ".join(text for _, text in failed) if failed else ok_message
    return Status(level, name, message, hardware_id, tuple((k, text_of(v)) for k, v in values.items()))


def text_of(value: Any) -> str:
    """A value as a ``KeyValue`` string: floats with 4 significant digits, booleans lower case."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


# ---------------------------------------------------------------------------------------- thresholds
@dataclass(frozen=True)
class DiagnosticsSettings:
    """What every node's diagnostics share (ROS parameters beside the node's own settings)."""

    diagnostics_period_s: float = bounded(1.0, gt=0.0, doc="publish /diagnostics every this many seconds of "
                                                           "wall (steady) time, also on simulated time")


def _at_least(settings: object, high: str, low: str) -> None:
    """An ERROR threshold below its WARN one is a ConfigError naming it."""
    hi, lo = getattr(settings, high), getattr(settings, low)
    if hi < lo:
        raise ConfigError(high, f"must be >= {low} ({lo:g}), got {hi:g}")


@dataclass(frozen=True)
class SimDiagnostics(DiagnosticsSettings):
    """The sim's thresholds: the lockstep, the sync points, backpressure, each UAV's agent."""

    diagnostics_timeouts_warn: int = bounded(1, ge=1, doc="a UAV's agent is WARN after this many consecutive "
                                                          "move timeouts")
    diagnostics_timeouts_error: int = bounded(3, ge=1, doc="... and ERROR after this many")
    diagnostics_move_wait_error_s: float = bounded(
        10.0, gt=0.0, doc="a UAV's agent is ERROR while the open step has waited this long for its move, s")
    diagnostics_sync_warn_s: float = bounded(
        10.0, gt=0.0, doc="the sync is WARN while an episode boundary has waited this long, s")
    diagnostics_held_warn_s: float = bounded(
        5.0, gt=0.0, doc="backpressure is WARN while it has held the next step this long, s")

    def __post_init__(self) -> None:
        _at_least(self, "diagnostics_timeouts_error", "diagnostics_timeouts_warn")


@dataclass(frozen=True)
class AgentDiagnostics(DiagnosticsSettings):
    """An agent's thresholds: its inference latency (observation in, move out)."""

    diagnostics_latency_warn_ms: float = bounded(
        250.0, gt=0.0, doc="WARN when an answer since the last report took this long, ms")
    diagnostics_latency_error_ms: float = bounded(
        1000.0, gt=0.0, doc="ERROR when one took this long, ms (the default move timeout: later ones hover)")

    def __post_init__(self) -> None:
        _at_least(self, "diagnostics_latency_error_ms", "diagnostics_latency_warn_ms")


@dataclass(frozen=True)
class LearnerDiagnostics(DiagnosticsSettings):
    """The learner's: a non-finite loss is ERROR, rejected messages WARN (no thresholds to set)."""


@dataclass(frozen=True)
class RecorderDiagnostics(DiagnosticsSettings):
    """The recorder's thresholds."""

    diagnostics_flush_warn_s: float = bounded(5.0, gt=0.0, doc="WARN when the bag was last flushed this long "
                                                               "ago, s")


# ------------------------------------------------------------------------------------------ snapshots
@dataclass(frozen=True)
class UavHealth:
    """What the sim sees of one UAV's agent."""

    alive: bool
    consecutive_timeouts: int  # move timeouts since its last move was taken
    timeouts: int
    waiting_s: float  # how long the open step has waited for its move (0: not waiting for it)
    version: int | None  # the version its policy status names (None: no status seen)


@dataclass(frozen=True)
class SimHealth:
    at: float  # the steady clock, s
    phase: str
    episode: int
    step: int
    steps: int
    latency_count: int  # steps closed (the latencies below are of those since the snapshot before)
    latency_mean_ms: float | None
    latency_max_ms: float | None
    move_timeouts: int
    rejected: int  # messages dropped (malformed, unauthenticated, stale moves...)
    sync_waits: int
    sync_timeouts: int
    sync_waited_s: float  # the open sync point's wait so far (0: none open)
    sync_missing: tuple[str, ...]
    held_s: float  # backpressure has held the next step this long (0: not held)
    backpressure_waits: int
    backpressure_timeouts: int
    steps_ahead: int | None  # of the recorder's last written state (None: no recorder report)
    recorder_silent: bool
    uavs: tuple[UavHealth, ...]
    rejected_by_reason: Mapping[str, int] = field(default_factory=dict)  # the drop counter's, since start


@dataclass(frozen=True)
class AgentHealth:
    at: float
    uav_id: int
    version: int
    newest_version: int
    answered: int
    latency_mean_ms: float | None  # of the answers since the snapshot before
    latency_max_ms: float | None
    rejected: Mapping[str, int]  # by reason, since start


@dataclass(frozen=True)
class LearnerHealth:
    at: float
    version: int
    updates: int
    experiences: int
    episodes: int
    buffer: int
    capacity: int
    learning_starts: int
    losses: Mapping[str, float]  # of the last update round
    rejected: Mapping[str, int]


@dataclass(frozen=True)
class RecorderHealth:
    at: float
    bag: str
    written: int  # messages
    flushed: int  # messages on disk as of the last flush
    pending_bytes: int
    flush_age_s: float
    written_step: tuple[int, int] | None  # (episode, step) of the last UserStates written
    flushed_step: tuple[int, int] | None  # ... reported to the sim (flushed before each report)
    topics: int
    not_recorded: tuple[str, ...]
    write_errors: int
    rejected: Mapping[str, int] = field(default_factory=dict)  # not written (over the limits), by reason


# ------------------------------------------------------------------------------------------ judges
def _window(now: Any, before: Any) -> float:
    return now.at - before.at if before is not None and now.at > before.at else 0.0


def _new(now: Any, before: Any, name: str) -> int:
    value = getattr(now, name)
    return value - getattr(before, name) if before is not None else value


def _rejections(now: Any, before: Any) -> tuple[int, list[tuple[int, str]]]:
    total = sum(now.rejected.values())
    new = total - (sum(before.rejected.values()) if before is not None else 0)
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(now.rejected.items()))
    return total, [(WARN, f"{new} messages rejected since the last report ({reasons})")] if new > 0 else []


def _ms(value: float | None) -> str:
    return "none" if value is None else f"{value:.2f}"


def judge_sim(now: SimHealth, before: SimHealth | None, s: SimDiagnostics) -> list[Status]:
    """The sim's statuses: ``sim: lockstep``, ``sim: sync``, ``sim: backpressure``, ``sim: uav_<m> agent``."""
    window = _window(now, before)
    rate = (now.steps - before.steps) / window if before is not None and window > 0 else 0.0
    timeouts, dropped = _new(now, before, "move_timeouts"), _new(now, before, "rejected")
    lockstep = status("sim: lockstep", "sim", [
        (WARN, f"{timeouts} move timeouts since the last report") if timeouts > 0 else (OK, ""),
        (WARN, f"{dropped} messages rejected since the last report") if dropped > 0 else (OK, "")],
        f"{now.phase}: episode {now.episode} step {now.step}, {rate:.1f} steps/s", {
            "phase": now.phase, "episode": now.episode, "step": now.step, "steps": now.steps,
            "steps/s": rate, "step latency mean (ms)": _ms(now.latency_mean_ms),
            "step latency max (ms)": _ms(now.latency_max_ms), "move timeouts": now.move_timeouts,
            "move timeouts since last report": timeouts, "rejected messages": now.rejected,
            **{f"rejected: {k}": v for k, v in sorted(now.rejected_by_reason.items())}})
    waiting = ", ".join(now.sync_missing) or "nothing"
    sync = status("sim: sync", "sim", [
        (WARN, f"episode {now.episode} has waited {now.sync_waited_s:.1f} s for {waiting}")
        if now.sync_waited_s >= s.diagnostics_sync_warn_s else (OK, ""),
        (WARN, f"{now.sync_timeouts} episodes started after a sync timeout (not reproducible)")
        if now.sync_timeouts else (OK, "")],
        f"waiting {now.sync_waited_s:.1f} s for {waiting}" if now.sync_waited_s else "not waiting", {
            "sync waits": now.sync_waits, "sync timeouts": now.sync_timeouts,
            "waiting (s)": now.sync_waited_s, "waiting for": waiting})
    ahead = "unknown" if now.steps_ahead is None else now.steps_ahead
    backpressure = status("sim: backpressure", "sim", [
        (ERROR, "the recorder fell silent while behind: running without backpressure")
        if now.recorder_silent else (OK, ""),
        (WARN, f"held {now.held_s:.1f} s: the recorder is {ahead} states behind")
        if now.held_s >= s.diagnostics_held_warn_s else (OK, "")],
        "no recorder reports" if now.steps_ahead is None else f"{ahead} states ahead of the recorder", {
            "held (s)": now.held_s, "states ahead of the recorder": ahead,
            "backpressure waits": now.backpressure_waits, "backpressure timeouts": now.backpressure_timeouts})
    return [lockstep, sync, backpressure, *(judge_uav(m, u, s) for m, u in enumerate(now.uavs))]


def judge_uav(m: int, u: UavHealth, s: SimDiagnostics) -> Status:
    """``sim: uav_<m> agent``: WARN/ERROR after consecutive move timeouts or a long wait for its move."""
    values = {"alive": u.alive, "consecutive move timeouts": u.consecutive_timeouts,
              "move timeouts": u.timeouts, "waiting for its move (s)": u.waiting_s,
              "policy version": "unknown" if u.version is None else u.version}
    name, hwid = f"sim: uav_{m} agent", f"uav_{m}"
    if not u.alive:
        return status(name, hwid, [], "UAV down (battery empty): no moves expected", values)
    n = u.consecutive_timeouts
    level = ERROR if n >= s.diagnostics_timeouts_error else WARN if n >= s.diagnostics_timeouts_warn else OK
    checks = [(level, f"no move in the last {n} steps (move timeouts)"),
              (ERROR if u.waiting_s >= s.diagnostics_move_wait_error_s else OK,
               f"no move for {u.waiting_s:.1f} s")]
    return status(name, hwid, checks, "answering", values)


def judge_agent(now: AgentHealth, before: AgentHealth | None, s: AgentDiagnostics) -> list[Status]:
    """``uav_<m>/agent: policy``: its version, answers, inference latency, rejected messages."""
    total, checks = _rejections(now, before)
    worst = now.latency_max_ms or 0.0
    level = (ERROR if worst >= s.diagnostics_latency_error_ms else
             WARN if worst >= s.diagnostics_latency_warn_ms else OK)
    checks.append((level, f"an answer took {worst:.0f} ms"))
    answered = _new(now, before, "answered")
    return [status(f"uav_{now.uav_id}/agent: policy", f"uav_{now.uav_id}", checks,
                   f"flying v{now.version}: {answered} answers since the last report"
                   + ("" if now.latency_mean_ms is None else f", inference {now.latency_mean_ms:.2f} ms"), {
                       "policy version": now.version, "newest version": now.newest_version,
                       "answers": now.answered, "answers since last report": answered,
                       "inference latency mean (ms)": _ms(now.latency_mean_ms),
                       "inference latency max (ms)": _ms(now.latency_max_ms), "rejected messages": total,
                       **{f"rejected: {k}": v for k, v in sorted(now.rejected.items())}})]


def judge_learner(now: LearnerHealth, before: LearnerHealth | None, s: LearnerDiagnostics) -> list[Status]:
    """``learner: training``: version, updates, losses, buffer; ERROR on a non-finite loss."""
    total, checks = _rejections(now, before)
    bad = [k for k, v in now.losses.items() if not math.isfinite(v)]
    if bad:
        checks.append((ERROR, f"non-finite loss: {', '.join(bad)}"))
    ok = (f"filling the replay buffer ({now.buffer} of {now.learning_starts} transitions)"
          if now.buffer < now.learning_starts else
          f"v{now.version}: {now.updates} updates, buffer {now.buffer}/{now.capacity}")
    return [status("learner: training", "learner", checks, ok, {
        "policy version": now.version, "updates": now.updates, "experiences": now.experiences,
        "episodes": now.episodes, "buffer size": now.buffer, "buffer capacity": now.capacity,
        "learning starts": now.learning_starts, **{f"loss {k}": v for k, v in now.losses.items()},
        "rejected messages": total, **{f"rejected: {k}": v for k, v in sorted(now.rejected.items())}})]


def judge_recorder(now: RecorderHealth, before: RecorderHealth | None, s: RecorderDiagnostics
                   ) -> list[Status]:
    """``recorder: bag``: written and flushed messages and steps, the backlog, rejected messages (WARN);
    ERROR on write errors."""
    errors = _new(now, before, "write_errors")
    rejected, rejections = _rejections(now, before)
    checks = [(ERROR, f"{errors} messages could not be written since the last report") if errors > 0 else
              (WARN, f"{now.write_errors} messages could not be written") if now.write_errors else (OK, ""),
              (WARN if now.flush_age_s >= s.diagnostics_flush_warn_s else OK,
               f"last flushed {now.flush_age_s:.1f} s ago"),
              (WARN if now.not_recorded else OK, f"not recording {', '.join(now.not_recorded)}"), *rejections]

    def step(key: tuple[int, int] | None) -> str:
        return "none" if key is None else f"episode {key[0]} step {key[1]}"

    return [status("recorder: bag", "recorder", checks,
                   f"{now.written} messages on {now.topics} topics, flushed to {step(now.flushed_step)}", {
                       "bag": now.bag, "messages written": now.written, "messages flushed": now.flushed,
                       "backlog (messages)": now.written - now.flushed, "backlog (bytes)": now.pending_bytes,
                       "last flush (s ago)": now.flush_age_s, "written step": step(now.written_step),
                       "flushed step": step(now.flushed_step), "topics": now.topics,
                       "write errors": now.write_errors, "rejected messages": rejected,
                       **{f"rejected: {k}": v for k, v in sorted(now.rejected.items())}})]


@dataclass
class Reporter:
    """Judges each snapshot against the one before (rates, "since the last report")."""

    judge: Callable[[Any, Any], list[Status]]
    before: Any = field(default=None)

    def __call__(self, health: Any) -> list[Status]:
        statuses = self.judge(health, self.before)
        self.before = health
        return statuses


# ------------------------------------------------------------------------------------------ gathering
def sim_waits(loop: Any, now: float) -> tuple[float, float, int | None, bool]:
    """What a :class:`~qmacn_ros.fleet.sim_loop.SimLoop` waits on: :meth:`SimLoop.waits`."""
    return loop.waits(now)


def sim_health(loop: Any, now: float, rejected: int, before: SimHealth | None,
               by_reason: Mapping[str, int] | None = None) -> SimHealth:
    """A :class:`SimHealth` of a :class:`qmacn_ros.fleet.sim_loop.SimLoop` at steady time ``now``
    (``rejected`` messages in all, ``by_reason`` the drop counter's per-reason counts)."""
    lock, st = loop.lockstep, loop.stats
    recent = [x * 1e3 for x in st.latencies[before.latency_count if before is not None else 0:]]
    sync_waited, held, ahead, silent = sim_waits(loop, now)
    alive = loop.current.info.alive[0] if loop.current is not None else [True] * loop.env.n_uavs
    missing, open_for = set(lock.missing()), lock.open_for(now)
    uavs = tuple(UavHealth(bool(alive[m]), int(lock.consecutive_timeouts[m]), int(lock.timeouts_per_uav[m]),
                           open_for if m in missing else 0.0,
                           None if loop.agents[m] is None else int(loop.agents[m].version))
                 for m in range(loop.env.n_uavs))
    return SimHealth(
        now, loop.phase, loop.episode, loop.step_index, st.steps_done, len(st.latencies),
        sum(recent) / len(recent) if recent else None, max(recent) if recent else None,
        int(lock.total_timeouts), rejected, st.sync_waits, st.sync_timeouts, sync_waited,
        tuple(loop.sync_missing()) if sync_waited else (), held, st.backpressure_waits,
        st.backpressure_timeouts, ahead, silent, uavs, dict(by_reason or {}))


class LatencyWindow:
    """Durations (s) added one by one; :meth:`take` gives their mean and max in ms and starts anew."""

    def __init__(self) -> None:
        self._sum, self._max, self._n = 0.0, 0.0, 0

    def add(self, seconds: float) -> None:
        self._sum, self._max, self._n = self._sum + seconds, max(self._max, seconds), self._n + 1

    def take(self) -> tuple[float | None, float | None]:
        out = (self._sum / self._n * 1e3, self._max * 1e3) if self._n else (None, None)
        self._sum, self._max, self._n = 0.0, 0.0, 0
        return out
