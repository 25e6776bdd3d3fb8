"""The sim's states rebuilt from a bag, for ``qmacn-play --standard-views`` (no rclpy).

The sim builds its standard views (``/tf``, Odometry, NavSatFix, BatteryState, the users' PoseArray,
markers) from each state's ``StepOutput`` (:mod:`qmacn_ros.fleet.standard_views`, the nodes' message
builders); the recorder keeps that state as the ``UavState`` of every UAV and the ``UserStates`` of the
step. :class:`RecordedStates` finds those states in a bag and gives each back as a ``StepOutput``
(:meth:`RecordedStates.output`), so that the player hands it to the same converters the sim uses.

What the messages carry comes back exactly (positions, GPS readings, altitudes, residual energies,
alive flags; the users' positions, classes, requests, association, rates, SINR, QoS, the reward and
overlap), and so does what follows from them (``served``, support rate, total QoS, ``terminated``,
``truncated``). A UAV's energy drawn in step ``k`` is the drop of its residual since step ``k - 1``
(0 at ``k = 0``, NaN where the bag lacks step ``k - 1``), as qmacn-analyze reads it. Not recorded, so
NaN (``episode_seed``: -1): the observations, the state vector, the wind; no view uses them.

A state is played when its last ``UavState``/``UserStates`` was recorded (``timestamp_ns``), stamped as
the sim stamped it (the ``UavState``'s header: t(e, k) of :mod:`qmacn_ros.interface.sim_time`). A state
without every UAV's ``UavState`` and its ``UserStates`` is left out and counted (``skipped``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from qmacn_ros.bag import older
from qmacn_ros.bag.reader import BagContents, RawMessage
from qmacn_ros.env import StepOutput
from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.mobile_access import StepInfo
from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import header_episode_step
from qmacn_ros.interface.profile import env_digest

__all__ = ["RecordedStates", "StateDue"]

SINR_NOT_SERVED_DB = -1000.0  # UserStates.sinr_db of a user nobody serves (nodes/convert.py writes it)
DIGEST_TYPES = (topics.OBSERVATION.msgtype, topics.EXPERIENCE.msgtype)  # messages with env_digest


@dataclass(frozen=True)
class StateDue:
    """One recorded state of the fleet, due when its last message was recorded."""

    timestamp_ns: int  # bag time of the state's last UavState/UserStates
    episode: int
    step: int
    index: int  # in RecordedStates


@dataclass
class _Group:
    episode: int
    step: int
    uavs: list[RawMessage] = field(default_factory=list)
    users: RawMessage | None = None
    last_ns: int = 0
    previous: _Group | None = None  # the state (episode, step - 1) recorded before it
    residual: np.ndarray | None = None  # (M,) decoded residual energies, once read


def _batch(values: object) -> np.ndarray:
    """``values`` with the env's leading batch axis (a batch of one)."""
    return np.asarray(values)[None]


def _namespace(contents: BagContents) -> str:
    """The fleet namespace of the bag's one UavState topic; ValueError without one or with several."""
    suffix = "/" + topics.UAV_STATES.relative
    found = sorted(t for t, info in contents.topics.items()
                   if info.msgtype == topics.UAV_STATES.msgtype and t.endswith(suffix) and info.count)
    if not found:
        raise ValueError(f"standard views: the bag has no {topics.UAV_STATES.msgtype} topic "
                         f"({topics.UAV_STATES.name()}) to rebuild them from")
    if len(found) > 1:
        raise ValueError(f"standard views: the bag holds several fleets' UavState topics: {', '.join(found)}")
    return found[0][:-len(suffix)] or "/"


class RecordedStates:
    """The fleet states a bag records, for a profile's env ``config`` (see the module docstring).

    Raises ValueError when the bag has no ``UavState`` or ``UserStates`` topic, holds a UAV the profile
    does not have, or was recorded with another environment (the ``env_digest`` of its first
    ``Observation``/``Experience``, where it has one).
    """

    def __init__(self, contents: BagContents, config: EnvConfig) -> None:
        self.contents, self.config = contents, config
        self.n_uavs = config.world.n_uavs
        self.namespace = _namespace(contents)
        uav_topic = topics.UAV_STATES.name(namespace=self.namespace)
        users_topic = topics.USERS.name(namespace=self.namespace)
        if not getattr(contents.topics.get(users_topic), "count", 0):
            raise ValueError(f"standard views: the bag has {uav_topic} but no {users_topic}")
        self._check_digest(contents, env_digest(config))
        self._check_fleet(contents, uav_topic)
        groups: list[_Group] = []
        latest: dict[tuple[int, int], _Group] = {}  # (episode, step) -> its latest group (a restart repeats)
        for message in contents.messages:
            is_uav = message.topic == uav_topic
            if not is_uav and message.topic != users_topic:
                continue
            key = header_episode_step(message.data)
            group = latest.get(key)
            if group is None or (len(group.uavs) >= self.n_uavs if is_uav else group.users is not None):
                group = _Group(*key, previous=latest.get((key[0], key[1] - 1)))
                latest[key] = group
                groups.append(group)
            if is_uav:
                group.uavs.append(message)
            else:
                group.users = message
            group.last_ns = max(group.last_ns, message.timestamp_ns)
        complete = [g for g in groups if len(g.uavs) == self.n_uavs and g.users is not None]
        complete.sort(key=lambda g: g.last_ns)  # stable: recording order among equal times
        if not complete:
            raise ValueError(f"standard views: no state in the bag has the UavStates of all {self.n_uavs} "
                             f"UAVs of the profile and its UserStates")
        self.skipped = len(groups) - len(complete)
        self._groups = complete
        self.states = [StateDue(g.last_ns, g.episode, g.step, i) for i, g in enumerate(complete)]

    @staticmethod
    def _check_digest(contents: BagContents, digest: str) -> None:
        for message in contents.messages:
            if message.msgtype in DIGEST_TYPES:
                recorded = older.field(contents.decode(message), "env_digest", "")
                if recorded and recorded != digest:
                    raise ValueError(
                        f"standard views: the bag was recorded with environment digest {recorded} "
                        f"({message.topic}), the profile given has {digest}: give the profile the fleet "
                        "ran with (--profile)")
                return

    def _check_fleet(self, contents: BagContents, uav_topic: str) -> None:
        """No UAV of the bag's first state may lie beyond the profile's ``M``."""
        first = next(m for m in contents.messages if m.topic == uav_topic)  # the topic has messages
        key = header_episode_step(first.data)
        ids = sorted({contents.decode(m).uav_id for m in contents.messages
                      if m.topic == uav_topic and header_episode_step(m.data) == key})
        if ids[-1] >= self.n_uavs:
            raise ValueError(f"standard views: the bag's first state has UavStates of UAVs {ids}, the "
                             f"profile has {self.n_uavs} UAVs: give the profile the fleet ran with "
                             "(--profile)")

    def _uav_states(self, group: _Group) -> list | None:
        """The group's UavStates by UAV id, None unless they are UAVs 0..M-1 once each."""
        states = sorted((self.contents.decode(m) for m in group.uavs), key=lambda s: s.uav_id)
        if [s.uav_id for s in states] != list(range(self.n_uavs)):
            return None
        group.residual = np.array([s.residual_energy_j for s in states], dtype=float)
        return states

    def _residual(self, group: _Group | None) -> np.ndarray | None:
        if group is not None and group.residual is None and len(group.uavs) == self.n_uavs:
            self._uav_states(group)
        return None if group is None else group.residual

    def output(self, state: StateDue) -> tuple[int, StepOutput] | None:
        """The stamp [ns] the sim gave ``state`` and its ``StepOutput`` (batch of one), rebuilt; None
        where its UavStates are not of UAVs 0..M-1 once each (a damaged recording)."""
        group = self._groups[state.index]
        uavs = self._uav_states(group)
        if uavs is None:
            return None
        users = self.contents.decode(group.users)
        m, n = self.n_uavs, len(users.positions)
        stamp = uavs[0].header.stamp
        residual = group.residual
        if group.step == 0:
            used = np.zeros(m)  # the reset draws nothing
        else:
            before = self._residual(group.previous)
            used = before - residual if before is not None else np.full(m, np.nan)
        alive = np.array([s.alive for s in uavs], dtype=bool)
        serving = np.asarray(users.serving_uav, dtype=np.int64)
        sinr = np.asarray(users.sinr_db, dtype=float)
        sinr = np.where((serving < 0) & (sinr == SINR_NOT_SERVED_DB), -np.inf, sinr)
        qos = np.asarray(users.qos, dtype=float)
        one = _batch
        info = StepInfo(
            support_rate=one((serving >= 0).sum() / max(n, 1)), total_qos=one(qos[serving >= 0].sum()),
            overlap=one(float(getattr(users, "overlap", np.nan))),
            uav_xy=one([[s.true_position.x, s.true_position.y] for s in uavs]).astype(float),
            gps_xy=one([[s.gps_position.x, s.gps_position.y] for s in uavs]).astype(float),
            altitude_m=one([s.altitude_m for s in uavs]).astype(float), energy_j=one(residual),
            energy_used_j=one(used), alive=one(alive),
            user_xy=one([[p.x, p.y] for p in users.positions]).astype(float).reshape(1, n, 2),
            traffic_class=one(np.asarray(users.traffic_class, dtype=np.int64)),
            requested_rate_mbps=one(np.asarray(users.requested_rate_mbps, dtype=float)),
            serving_uav=one(serving), rate_mbps=one(np.asarray(users.achieved_rate_mbps, dtype=float)),
            shannon_mbps=one(np.asarray(users.shannon_rate_mbps, dtype=float)), sinr_db=one(sinr),
            qos=one(qos), served=one(serving[None, :] == np.arange(m)[:, None]),
            wind_xy_mps=np.full((1, 2), np.nan), step=one(group.step), episode_seed=one(-1),
        )
        out = StepOutput(
            observations=np.full((1, m, self.config.obs_dim), np.nan),
            state=np.full((1, self.config.state_dim), np.nan),
            reward=one(float(getattr(users, "reward", np.nan))), terminated=one(not alive.any()),
            truncated=one(group.step >= self.config.steps_per_episode), info=info)
        return stamp.sec * 1_000_000_000 + stamp.nanosec, out
