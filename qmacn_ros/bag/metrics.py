"""Per-episode metrics rebuilt from recorded messages by the sim's own accumulator.

Recording contract (docs/architecture.md "Recording"): ``UavState`` and ``UserStates`` with
``step = k`` describe the world after ``k`` moves, ``k = 0`` (after reset) .. ``T`` (after the last
move); episode numbers are unique over a run.  :func:`rebuild` feeds the steps ``k = 1..T`` to
:class:`qmacn_ros.env.episode_metrics.EpisodeAccumulator`, the one that sums the sim's live
``EpisodeMetrics`` and the offline rollouts' metrics, each step as :func:`_step_metrics` reads it:

* reward        ``UserStates.reward`` of step k (r of the move that led to it, float64), in training and
  inference alike
* support rate  the share of users with ``serving_uav != NO_UAV``
* total QoS     sum_n ``qos[n]`` over served users (= sum_mn c_mn q_mn)
* overlap       ``UserStates.overlap`` (tau)
* energy        per UAV, the residual ``UavState.residual_energy_j`` after step k, and the energy used
  in step k as the residual's drop since step k - 1

Bags recorded before ``UserStates`` had ``reward`` and ``overlap`` are still read: the reward of step k is
then ``Experience.reward`` of move k - 1 (float32 on the wire, training only; a lost one adds nothing;
NaN without experiences), the overlap is NaN, and the row's ``notes`` say so.  Steps missing from the
recording (best-effort topics may drop messages) are reported per episode; the accumulator then gets the
steps whose ``UserStates`` is present, a UAV's residual is its last one recorded, and the energy used
since the previous step given counts in the next one given (so ``energy_consumed_j`` stays the drop
from the reset to the last step).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from qmacn_ros.env.episode_metrics import (
    EPISODE_COLUMNS,
    MSG_PER_UAV,
    EpisodeAccumulator,
    EpisodeRecord,
    StepMetrics,
)
from qmacn_ros.interface import topics

UAV_STATE = topics.UAV_STATES.msgtype  # the message types of the fleet's topic table
USER_STATES = topics.USERS.msgtype
EXPERIENCE = topics.EXPERIENCE.msgtype
EPISODE_METRICS = topics.EPISODE_METRICS.msgtype
REWARD_FROM_USERS = "UserStates"  # EpisodeRow.reward_source values
REWARD_FROM_EXPERIENCE = "Experience"


@dataclass
class UsersSample:
    xy: np.ndarray  # (N, 2)
    serving: np.ndarray  # (N,) int, -1 = none
    qos: np.ndarray  # (N,)
    reward: float | None = None  # r of the move that led here; None: a bag from before the field
    overlap: float | None = None  # tau; None as for reward


@dataclass
class EpisodeTrace:
    """What the bag holds about one episode."""

    episode: int
    uav: dict[int, dict[int, tuple[float, float, float, bool]]] = field(
        default_factory=dict
    )  # k -> m -> x,y,e,alive
    users: dict[int, UsersSample] = field(default_factory=dict)  # k -> users
    rewards: dict[int, float] = field(default_factory=dict)  # Experience.step -> reward
    live: object | None = None  # the recorded EpisodeMetrics
    first_stamp_ns: int = 0
    occurrence: int = 0  # > 0: this episode number was recorded before (the sim restarted)
    repeated_experiences: int = 0  # Experience messages of a step already held (replays), left out

    def n_uavs(self) -> int:
        return 1 + max((m for per in self.uav.values() for m in per), default=-1)

    def trajectory(self, uav_id: int) -> np.ndarray:
        """(K, 2) true positions of ``uav_id`` in step order."""
        rows = [self.uav[k][uav_id][:2] for k in sorted(self.uav) if uav_id in self.uav[k]]
        return np.asarray(rows, dtype=np.float64).reshape(-1, 2)


def _rebuilt(name: str) -> property:
    """A read-only attribute of an :class:`EpisodeRow` that is its rebuilt record's ``name``."""
    return property(lambda row: getattr(row.rebuilt, name), doc=f"The rebuilt episode's {name}.")


@dataclass(frozen=True)
class EpisodeRow:
    """Rebuilt metrics of one episode, the live ones next to them, and what was missing."""

    rebuilt: EpisodeRecord  # the accumulator's record of the steps the bag holds (NaN, () where none)
    live: EpisodeRecord | None  # the recorded EpisodeMetrics
    problems: tuple[str, ...]
    reward_source: str  # where total_reward comes from: REWARD_FROM_USERS, REWARD_FROM_EXPERIENCE or ""
    reward_abs_sum: float = 0.0  # sum_k |r_k|, the scale of the float32 rounding of Experience rewards
    notes: tuple[str, ...] = ()  # how an older bag was read (not problems: the exit status ignores them)

    episode = _rebuilt("episode")
    mode = _rebuilt("mode")
    steps = _rebuilt("steps")
    total_reward = _rebuilt("total_reward")
    mean_support_rate = _rebuilt("mean_support_rate")
    mean_total_qos = _rebuilt("mean_total_qos")
    mean_overlap = _rebuilt("mean_overlap")
    mean_residual_j = _rebuilt("mean_residual_j")
    energy_consumed_j_per_uav = _rebuilt("energy_consumed_j_per_uav")
    final_residual_j_per_uav = _rebuilt("final_residual_j_per_uav")

    @property
    def columns(self) -> dict[str, float]:
        """The rebuilt :data:`EPISODE_COLUMNS` (episodes.csv)."""
        return self.rebuilt.to_row()


def _invalid(msgtype: str, msg: object) -> str | None:
    """Why a recorded state message cannot be used (None if it can)."""
    if msgtype == UAV_STATE:
        values = (msg.true_position.x, msg.true_position.y, msg.residual_energy_j)
        if not all(math.isfinite(v) for v in values):
            return "position or residual energy is NaN or infinite"
    elif msgtype == USER_STATES:
        n = len(msg.positions)
        sizes = {"serving_uav": len(msg.serving_uav), "qos": len(msg.qos)}
        wrong = [f"{name} has {size}" for name, size in sizes.items() if size != n]
        if wrong:
            return f"{n} positions but {', '.join(wrong)} values"
        if not np.all(np.isfinite(np.asarray(msg.qos, dtype=np.float64))):
            return "qos contains NaN or infinity"
        if n and int(np.min(msg.serving_uav)) < -1:
            return f"serving_uav value {int(np.min(msg.serving_uav))} < -1"
        if not all(math.isfinite(getattr(msg, name, 0.0)) for name in ("reward", "overlap")):
            return "reward or overlap is NaN or infinite"
    elif msgtype == EXPERIENCE and not math.isfinite(msg.reward):
        return "reward is NaN or infinite"
    return None


def collect(
    messages: Iterable[tuple[str, int, object]], problems: list[str] | None = None
) -> list[EpisodeTrace]:
    """Group decoded ``(msgtype, timestamp_ns, message)`` by episode, in order of first appearance.

    A message that repeats what an episode's trace already holds (same step, same UAV; a second
    EpisodeMetrics) starts a new trace of that episode number: the sim was restarted and counted again.
    An ``Experience`` never does (a restarted sim's states start the new trace before its experiences):
    one of a step the trace already holds is a replay (this run's or an earlier run's, recorded because
    it was on the topic), counted in the trace's ``repeated_experiences`` and left out.
    Inconsistent messages are left out and described in ``problems``; their step then counts as missing.
    """
    problems = [] if problems is None else problems
    current: dict[int, EpisodeTrace] = {}
    ordered: list[EpisodeTrace] = []

    def trace(episode: int, stamp: int, repeats: Callable[[EpisodeTrace], bool]) -> EpisodeTrace:
        t = current.get(int(episode))
        if t is None or repeats(t):
            t = EpisodeTrace(
                int(episode), first_stamp_ns=stamp, occurrence=0 if t is None else t.occurrence + 1
            )
            current[int(episode)] = t
            ordered.append(t)
        return t

    for msgtype, stamp, msg in messages:
        k = int(getattr(msg, "step", 0))
        reason = _invalid(msgtype, msg)
        if reason is not None:
            problems.append(f"{msgtype.split('/')[-1]} of episode {msg.episode} step {k} ignored: {reason}")
            continue
        if msgtype == UAV_STATE:
            m = int(msg.uav_id)
            t = trace(msg.episode, stamp, lambda t, k=k, m=m: m in t.uav.get(k, {}))
            pos = msg.true_position
            t.uav.setdefault(k, {})[m] = (
                float(pos.x),
                float(pos.y),
                float(msg.residual_energy_j),
                bool(msg.alive),
            )
        elif msgtype == USER_STATES:
            xy = np.array([[p.x, p.y] for p in msg.positions], dtype=np.float64).reshape(-1, 2)
            t = trace(msg.episode, stamp, lambda t, k=k: k in t.users)
            t.users[k] = UsersSample(
                xy,
                np.asarray(msg.serving_uav, dtype=np.int64),
                np.asarray(msg.qos, dtype=np.float64),
                _optional_float(msg, "reward"),
                _optional_float(msg, "overlap"),
            )
        elif msgtype == EXPERIENCE:
            t = trace(msg.episode, stamp, lambda t: False)
            if k in t.rewards:
                t.repeated_experiences += 1
            else:
                t.rewards[k] = float(msg.reward)
        elif msgtype == EPISODE_METRICS:
            trace(msg.episode, stamp, lambda t: t.live is not None).live = msg
    return ordered


def _optional_float(msg: object, name: str) -> float | None:
    """``msg.name`` as a float, None when the bag's definition of the message has no such field."""
    value = getattr(msg, name, None)
    return None if value is None else float(value)


def _missing(name: str, present: Iterable[int], expected: range) -> list[str]:
    absent = sorted(set(expected) - set(present))
    if not absent:
        return []
    shown = ", ".join(map(str, absent[:10])) + (" ..." if len(absent) > 10 else "")
    return [f"{name} missing for {len(absent)} of {len(expected)} steps ({shown})"]


def rebuild(trace: EpisodeTrace) -> EpisodeRow:
    """The metrics of one episode from its trace, summed by the accumulator (see the module docstring)."""
    live = EpisodeRecord.from_msg(trace.live) if trace.live is not None else None
    recorded_steps = max([*trace.users, *trace.uav], default=0)
    steps = live.steps if live else recorded_steps
    problems: list[str] = []
    if trace.occurrence:
        problems.append(f"episode number recorded {trace.occurrence + 1} times (the sim restarted its count)")
    if live is None:
        problems.append("no EpisodeMetrics recorded (episode unfinished or message lost)")
    elif recorded_steps != steps:
        problems.append(f"states recorded up to step {recorded_steps}, EpisodeMetrics says {steps} steps")
    problems += _missing("UserStates", trace.users, range(1, steps + 1))
    n_uavs = trace.n_uavs()
    uav_steps = [k for k, per in trace.uav.items() if len(per) == n_uavs]
    problems += _missing("UavState", uav_steps, range(0, steps + 1))

    mode = live.mode if live else ("training" if trace.rewards else "unknown")
    reward_of, source, notes = _reward_source(trace)
    if mode == "training" and trace.rewards:
        problems += _missing("Experience", trace.rewards, range(0, steps))
        if source == REWARD_FROM_USERS:
            problems += _experience_disagreements(trace)
    elif mode == "training" and source != REWARD_FROM_USERS:
        problems.append("no Experience recorded: reward unknown")

    if trace.repeated_experiences:
        notes.append(f"{trace.repeated_experiences} Experience messages of steps already recorded left out "
                     "(replays)")
    acc = _accumulate(trace, steps, reward_of)
    return EpisodeRow(
        rebuilt=_rebuilt_record(acc, trace.episode, mode, steps),
        live=live,
        problems=tuple(problems),
        reward_source=source if acc.steps[0] else "",
        reward_abs_sum=float(sum(abs(r) for r in trace.rewards.values())),
        notes=tuple(notes),
    )


def _step_metrics(users: UsersSample, reward: float, before: np.ndarray, after: np.ndarray) -> StepMetrics:
    """One recorded step as the accumulator takes it (a batch of one episode).

    ``users``: the step's UserStates; ``reward``: its r; ``before``, ``after``: (M,) residual energies at
    the step given before it (the reset at first) and after it.
    """
    served = users.serving >= 0
    overlap = math.nan if users.overlap is None else users.overlap
    team = (reward, float(served.sum()) / max(served.size, 1), float(users.qos[served].sum()), overlap)
    return StepMetrics(*(np.array([v], dtype=np.float64) for v in team), (before - after)[None], after[None])


def _accumulate(trace: EpisodeTrace, steps: int, reward_of: Callable[[int], float]) -> EpisodeAccumulator:
    """An accumulator given the steps ``1..steps`` of ``trace`` whose UserStates the bag holds.

    ``reward_of(k)`` is the reward of step k; a UAV's residual is its last recorded one (NaN before any).
    """
    acc = EpisodeAccumulator(1, trace.n_uavs())
    residual = given = np.full(trace.n_uavs(), math.nan)
    for k in range(steps + 1):
        residual = residual.copy()
        for m, state in trace.uav.get(k, {}).items():
            residual[m] = state[2]
        if k > 0 and k in trace.users:
            acc.add(_step_metrics(trace.users[k], reward_of(k), given, residual))
        if k == 0 or k in trace.users:
            given = residual
    return acc


_RECORD_COLUMNS = [c for c in EPISODE_COLUMNS if c != "mean_final_residual_j"]  # that one is derived


def _rebuilt_record(acc: EpisodeAccumulator, episode: int, mode: str, steps: int) -> EpisodeRecord:
    """The accumulator's record of ``episode`` (``steps`` played; epsilon is not in the states: NaN);
    NaN metrics and no per-UAV values when it was given no step."""
    record = dataclasses.replace(acc.record(episode, mode, math.nan), steps=steps)
    if acc.steps[0]:
        return record
    return dataclasses.replace(record, **dict.fromkeys(_RECORD_COLUMNS, math.nan),
                               **dict.fromkeys(MSG_PER_UAV.values(), ()))


def _reward_source(trace: EpisodeTrace) -> tuple[Callable[[int], float], str, list[str]]:
    """(the reward of step k, where it comes from, notes).

    ``UserStates.reward`` when the bag's UserStates have it; otherwise (a bag from before the field) the
    float32 ``Experience.reward`` of move k - 1 (a lost one adds nothing), and NaN without experiences.
    """
    if any(s.reward is not None for s in trace.users.values()):
        return (lambda k: math.nan if trace.users[k].reward is None else trace.users[k].reward,
                REWARD_FROM_USERS, [])
    old = "UserStates without reward and overlap (recorded before they were added)"
    if trace.rewards:
        notes = [f"{old}: reward from Experience (float32), overlap not rebuilt"] if trace.users else []
        return (lambda k: trace.rewards.get(k - 1, 0.0)), REWARD_FROM_EXPERIENCE, notes
    notes = [f"{old}: reward and overlap not rebuilt"] if trace.users else []
    return (lambda k: math.nan), "", notes


def _experience_disagreements(trace: EpisodeTrace) -> list[str]:
    """Steps whose float32 ``Experience.reward`` (move k) is not ``UserStates.reward`` of step k + 1."""
    bad = []
    for k, r in sorted(trace.rewards.items()):
        after = trace.users.get(k + 1)
        if after is not None and after.reward is not None and abs(after.reward - r) > 2**-23 * abs(r) + 1e-12:
            bad.append(k)
    if not bad:
        return []
    return [f"Experience reward differs from UserStates reward at {len(bad)} step(s), first step {bad[0]}"]


def compare(row: EpisodeRow, rel_tol: float = 1e-9) -> list[str]:
    """Differences between the rebuilt and the live metrics of ``row`` (empty when they agree).

    Every value is compared to ``rel_tol``, except a reward summed from ``Experience`` (older bags):
    those carry each r_k as float32, a relative rounding of at most 2**-24, so it is compared with
    ``|rebuilt - live| <= 1e-6 * sum_k |r_k|``.  A reward or overlap the bag cannot give (NaN) is not
    compared.
    """
    if row.live is None:
        return []
    diffs = []
    live = row.live
    names = ["mean_support_rate", "mean_total_qos", "mean_overlap", "mean_residual_j"]
    if row.reward_source == REWARD_FROM_USERS:
        names.insert(0, "total_reward")
    for name in names:
        a, b = getattr(row, name), getattr(live, name)
        if math.isnan(a) and name in ("total_reward", "mean_overlap"):
            continue  # not in the bag (an older bag or all UserStates lost: the notes or problems say so)
        if not math.isclose(a, b, rel_tol=rel_tol, abs_tol=rel_tol):
            diffs.append(f"{name}: rebuilt {a!r} != live {b!r}")
    if row.reward_source == REWARD_FROM_EXPERIENCE:
        a, b = row.total_reward, live.total_reward
        if abs(a - b) > 1e-6 * row.reward_abs_sum + 1e-12:
            diffs.append(f"total_reward: rebuilt {a!r} != live {b!r}")
    for name in MSG_PER_UAV.values():
        a, b = getattr(row, name), getattr(live, name)
        if len(a) != len(b) or not all(
            math.isclose(x, y, rel_tol=rel_tol, abs_tol=1e-6) for x, y in zip(a, b, strict=True)
        ):
            diffs.append(f"{name}: rebuilt {a!r} != live {b!r}")
    return diffs
