"""Synthetic fleet runs for the bag tests: the sim's message conventions, without ROS.

:func:`synthetic_run` plays a tiny made-up world (random-walk UAVs, nearest-UAV association within a
radius, random QoS, linear energy use) and returns the messages the sim would publish, built with
rosbags' typestore, plus the live EpisodeMetrics computed independently of qmacn_ros.bag with the
sim's own accumulator (qmacn_ros.env.episode_metrics). :func:`legacy_store` and :func:`as_legacy` give the
same run as a bag recorded before ``UserStates`` had ``reward`` and ``overlap``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from qmacn_ros.bag.typestore import SOURCE_MSG_DIR, custom_types, fleet_typestore
from qmacn_ros.env.episode_metrics import EpisodeAccumulator, StepMetrics

TOPIC_UAV = "/fleet/uav_states"
TOPIC_USERS = "/fleet/users"
TOPIC_EXP = "/fleet/experience"
TOPIC_METRICS = "/fleet/episode_metrics"
# offered QoS as the sim's publishers offer it (docs/architecture.md "Topics")
QOS = {
    "/fleet/uav_states": ("reliable", "volatile", 1000),
    "/fleet/users": ("reliable", "volatile", 100),
    "/fleet/experience": ("reliable", "volatile", 1000),
    "/fleet/episode_metrics": ("reliable", "transient_local", 100),
}
TYPES = {
    TOPIC_UAV: "qmacn_msgs/msg/UavState",
    TOPIC_USERS: "qmacn_msgs/msg/UserStates",
    TOPIC_EXP: "qmacn_msgs/msg/Experience",
    TOPIC_METRICS: "qmacn_msgs/msg/EpisodeMetrics",
}


NEW_USER_FIELDS = ("reward", "overlap")  # the UserStates fields a legacy bag lacks


@dataclass
class Recorded:
    topic: str
    timestamp_ns: int
    msg: object
    legacy: bool = False  # serialize with legacy_store()

    def cdr(self) -> bytes:
        store = legacy_store() if self.legacy else fleet_typestore()
        return store.serialize_cdr(self.msg, TYPES[self.topic])


@lru_cache(maxsize=1)
def legacy_store():
    """The typestore of bags recorded before UserStates had ``reward`` and ``overlap``."""
    text = (SOURCE_MSG_DIR / "UserStates.msg").read_text().splitlines()
    old = "\n".join(l for l in text if not any(l.startswith(f"float64 {f} ") for f in NEW_USER_FIELDS))
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({**custom_types(), **get_types_from_msg(old, TYPES[TOPIC_USERS])})
    return store


def as_legacy(run: list[Recorded]) -> list[Recorded]:
    """``run`` as an older sim published it: UserStates without ``reward`` and ``overlap``."""
    old_type = legacy_store().types[TYPES[TOPIC_USERS]]
    out = []
    for r in run:
        if r.topic == TOPIC_USERS:
            values = {f.name: getattr(r.msg, f.name) for f in fields(r.msg) if f.name not in NEW_USER_FIELDS}
            r = Recorded(r.topic, r.timestamp_ns, old_type(**values), legacy=True)
        out.append(r)
    return out


def _types():
    t = fleet_typestore().types
    return (
        t["std_msgs/msg/Header"],
        t["builtin_interfaces/msg/Time"],
        t["geometry_msgs/msg/Point"],
        t["qmacn_msgs/msg/UavState"],
        t["qmacn_msgs/msg/UserStates"],
        t["qmacn_msgs/msg/Experience"],
        t["qmacn_msgs/msg/EpisodeMetrics"],
    )


def synthetic_run(
    n_episodes: int = 3,
    steps: int = 6,
    n_uavs: int = 2,
    n_users: int = 5,
    seed: int = 0,
    inference_from: int | None = None,
    t0_ns: int = 1_000_000_000,
    dt_ns: int = 10_000_000,
    fed: list[list[StepMetrics]] | None = None,
) -> list[Recorded]:
    """Messages of ``n_episodes`` episodes in publication order, stamped ``dt_ns`` apart.

    ``fed``: if given, gets one list per episode of the steps given to its live accumulator.
    """
    Header, Time, Point, UavState, UserStates, Experience, EpisodeMetrics = _types()
    fields = {f.name for f in dataclasses.fields(Experience)}  # Experience.signature: newer definitions
    metric_fields = {f.name for f in dataclasses.fields(EpisodeMetrics)}  # EpisodeMetrics.signature too
    rng = np.random.default_rng(seed)
    out: list[Recorded] = []
    clock = [t0_ns]

    def emit(topic: str, msg: object) -> None:
        out.append(Recorded(topic, clock[0], msg))
        clock[0] += dt_ns

    def header() -> object:
        return Header(Time(clock[0] // 10**9, clock[0] % 10**9), "map")

    capacity = 5000.0
    for episode in range(n_episodes):
        mode = "inference" if inference_from is not None and episode >= inference_from else "training"
        uav = rng.uniform(0, 100, size=(n_uavs, 2))
        energy = np.full(n_uavs, capacity) - rng.uniform(0, 50, size=n_uavs)
        users = rng.uniform(0, 100, size=(n_users, 2))
        acc = EpisodeAccumulator(1, n_uavs)
        if fed is not None:
            fed.append([])

        def publish_state(k: int, reward: float, uav=uav, users=users, energy=energy, episode=episode):
            for m in range(n_uavs):
                p = Point(float(uav[m, 0]), float(uav[m, 1]), 50.0)
                emit(
                    TOPIC_UAV,
                    UavState(
                        header(),
                        episode,
                        k,
                        m,
                        p,
                        p,
                        50.0,
                        float(energy[m]),
                        float(energy[m] / capacity),
                        bool(energy[m] > 0),
                    ),
                )
            d = np.linalg.norm(users[:, None, :] - uav[None, :, :], axis=2)
            nearest = d.argmin(axis=1)
            serving = np.where(d.min(axis=1) < 40.0, nearest, -1).astype(np.int16)
            overlap = float(((d < 40.0).sum(axis=1) >= 2).mean())  # tau: users within reach of >= 2 UAVs
            served = serving >= 0
            qos = np.where(served, rng.uniform(0.1, 1.0, size=n_users), 0.0)
            rate = np.where(served, 385.0, 0.0)
            emit(
                TOPIC_USERS,
                UserStates(
                    header(),
                    episode,
                    k,
                    reward,
                    overlap,
                    [Point(float(x), float(y), 0.0) for x, y in users],
                    np.zeros(n_users, dtype=np.uint8),
                    np.full(n_users, 100.0),
                    serving,
                    rate,
                    rate * 2,
                    np.where(served, 10.0, -1000.0),
                    qos,
                ),
            )
            return float(served.mean()), float(qos[served].sum()), overlap

        publish_state(0, 0.0)
        for t in range(steps):
            actions = rng.integers(0, 5, size=n_uavs)
            moves = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], dtype=float)[actions] * 5.0
            uav += moves
            used = 80.0 + 20.0 * (actions != 0)
            energy -= used
            reward = float(rng.normal())
            if mode == "training":
                emit(
                    TOPIC_EXP,
                    Experience(
                        header(),
                        episode,
                        t,
                        n_uavs,
                        3,
                        np.zeros(4, dtype=np.float32),
                        np.zeros(3 * n_uavs, dtype=np.float32),
                        actions.astype(np.uint8),
                        np.float32(reward),
                        np.zeros(4, dtype=np.float32),
                        np.zeros(3 * n_uavs, dtype=np.float32),
                        t == steps - 1,
                        False,
                        *([""] if "env_digest" in fields else []),
                        *([np.zeros(0, dtype=np.uint8)] if "signature" in fields else []),
                    ),
                )
            support, qos_sum, overlap = publish_state(t + 1, reward)
            step = StepMetrics(*(np.array([v]) for v in (reward, support, qos_sum, overlap)), used[None],
                               energy[None].copy())
            acc.add(step)
            if fed is not None:
                fed[-1].append(step)
        s = acc.record(episode, mode, 0.1 if mode == "training" else 0.0)
        emit(
            TOPIC_METRICS,
            EpisodeMetrics(
                header(),
                s.episode,
                s.mode,
                s.steps,
                s.total_reward,
                s.mean_support_rate,
                s.mean_total_qos,
                s.mean_overlap,
                np.array(s.energy_consumed_j_per_uav),
                np.array(s.final_residual_j_per_uav),
                s.mean_residual_j,
                s.move_timeouts,
                np.float32(s.epsilon),
                s.policy_version,
                *([np.zeros(0, dtype=np.uint8)] if "signature" in metric_fields else []),
            ),
        )
    return out


def write_run(path, run: list[Recorded], config=None) -> None:
    """Record ``run`` into a new bag at ``path`` with BagWriter."""
    from qmacn_ros.bag.writer import BagWriter, qos_profile

    store = legacy_store() if any(r.legacy for r in run) else None
    with BagWriter(path, config, typestore=store) as writer:
        for topic, msgtype in TYPES.items():
            writer.add_topic(topic, msgtype, [qos_profile(*QOS[topic])])
        for r in run:
            writer.write(r.topic, r.timestamp_ns, r.cdr())
