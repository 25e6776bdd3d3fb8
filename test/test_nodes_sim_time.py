"""Simulated time and TF over DDS: /clock, sim-time stamps on every fleet message, map -> uav_<m>/base_link
per alive UAV and state, /tf_static, steady timers, qmacn-play --clock (docs/fleet.md "Simulated time",
"Frames and TF")."""

from __future__ import annotations

import itertools
from collections import Counter

from fleet_helpers import N_UAVS, STEPS, make_agent, make_learner, make_sim, params

from qmacn_ros.env import load_env_config
from qmacn_ros.interface import frames, topics
from qmacn_ros.interface.sim_time import SimTime
from qmacn_ros.nodes import qos


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Tap:
    """Subscribes every topic the sim, agents and learner publish; keeps what arrives."""

    def __init__(self, ros):
        from qmacn_msgs.msg import (
            ActorParameters,
            EpisodeMetrics,
            Experience,
            Move,
            Observation,
            UavState,
            UserStates,
        )
        from rosgraph_msgs.msg import Clock
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import MarkerArray

        self.node = ros.make_node("tap")
        self.got: dict[str, list] = {}
        rows = [(topics.UAV_STATES, UavState), (topics.USERS, UserStates), (topics.EXPERIENCE, Experience),
                (topics.EPISODE_METRICS, EpisodeMetrics), (topics.MARKERS, MarkerArray),
                (topics.TF, TFMessage), (topics.TF_STATIC, TFMessage),
                (topics.ACTOR_PARAMETERS, ActorParameters)]
        for row, cls in rows:
            self._sub(row, cls, row.name(), None)
        for m in range(N_UAVS):
            self._sub(topics.OBSERVATION, Observation, topics.OBSERVATION.name(m), m)
            self._sub(topics.MOVE, Move, topics.MOVE.name(m), m)
        self.clock: list[int] = []  # best effort as TimeSource reads it, but deep: keep every tick
        self.node.create_subscription(Clock, "/clock", lambda msg: self.clock.append(_ns(msg.clock)),
                                      qos.profile(topics.Qos(topics.BEST_EFFORT, topics.VOLATILE, 10_000)))

    def _sub(self, row, cls, name, m):
        got = self.got.setdefault(row.name(None if m is None else 0), [])
        self.node.create_subscription(cls, name, got.append, qos.profile(row.qos(N_UAVS).reader(10_000)))


def test_fleet_on_sim_time_stamps_everything_with_the_mapping(ros, profile, tmp_path):
    """Every node on use_sim_time: the run finishes (the sim's own timer is steady: /clock comes only from
    its steps), /clock advances with the states, every message's stamp is t(episode, step), one TF per
    alive UAV per state at the UAV's true position, and the nodes' ROS clocks follow /clock."""
    sim_time = SimTime.of(load_env_config(str(profile)))
    tap = Tap(ros)
    on_sim_time = {"use_sim_time": True}
    learner = make_learner(ros, profile, tmp_path / "learner.pt", **on_sim_time)
    agents = [make_agent(ros, profile, m, **on_sim_time) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=1, inference_episodes=1, **on_sim_time)
    assert all(n.get_parameter("use_sim_time").value for n in (sim, learner, *agents))
    assert ros.spin_until(lambda: sim.finished, timeout_s=90.0), sim.statistics()
    assert sim.exit_code == 0
    n_states = 2 * (STEPS + 1)
    g = tap.got
    assert ros.spin_until(lambda: len(g[topics.USERS.name()]) == len(g[topics.TF.name()]) == n_states
                          and len(g[topics.UAV_STATES.name()]) == n_states * N_UAVS
                          and len(g[topics.EPISODE_METRICS.name()]) == 2, timeout_s=10.0)
    states = [sim_time.ns(e, k) for e in range(2) for k in range(STEPS + 1)]

    # /clock: every value is a state's time, strictly increasing (best effort: most arrive here)
    assert tap.clock and set(tap.clock) <= set(states)
    assert all(a < b for a, b in zip(tap.clock, tap.clock[1:], strict=False))
    assert len(tap.clock) >= n_states // 2 and sim.clock_pub.last_ns == states[-1]
    # the learner's and agents' ROS clocks are on it (the last tick might be lost: one of the last two)
    assert ros.spin_until(lambda: all(n.get_clock().now().nanoseconds in states[-2:]
                                      for n in (learner, *agents)))

    # stamps: t(episode, step) of the message's own episode and step
    for name in (topics.UAV_STATES.name(), topics.USERS.name(), topics.OBSERVATION.name(0),
                 topics.MOVE.name(0), topics.EXPERIENCE.name()):
        assert g[name], name
        for msg in g[name]:
            assert _ns(msg.header.stamp) == sim_time.ns(msg.episode, msg.step), name
    assert {(m.episode, m.step) for m in g[topics.OBSERVATION.name(0)]} == {
        (e, k) for e in range(2) for k in range(STEPS)}
    for msg in g[topics.EPISODE_METRICS.name()]:  # the episode's last state
        assert _ns(msg.header.stamp) == sim_time.ns(msg.episode, msg.steps) and msg.steps == STEPS
    for msg in g[topics.MARKERS.name()]:
        assert {_ns(mk.header.stamp) for mk in msg.markers} <= set(states)
    for msg in g[topics.ACTOR_PARAMETERS.name()]:  # the learner's ROS clock: 0 before the first /clock
        assert _ns(msg.header.stamp) in {0, *states}

    # TF: one message per state, one transform per alive UAV, at its true position, stamped t(e, k)
    uav = {(s.episode, s.step, s.uav_id): s for s in g[topics.UAV_STATES.name()]}
    tf_msgs = g[topics.TF.name()]
    assert sorted(_ns(msg.transforms[0].header.stamp) for msg in tf_msgs) == states
    for msg in tf_msgs:
        stamps = {_ns(t.header.stamp) for t in msg.transforms}
        assert len(stamps) == 1
        e, k = sim_time.episode_step(stamps.pop())
        alive = [m for m in range(N_UAVS) if uav[(e, k, m)].alive]
        assert [t.child_frame_id for t in msg.transforms] == [frames.base_link(m) for m in alive]
        for t, m in zip(msg.transforms, alive, strict=True):
            p, tr = uav[(e, k, m)].true_position, t.transform
            assert t.header.frame_id == "map" and tr.rotation.w == 1.0
            assert (tr.translation.x, tr.translation.y, tr.translation.z) == (p.x, p.y, p.z)
    (static,) = g[topics.TF_STATIC.name()]
    parents = Counter(t.header.frame_id for t in static.transforms)
    assert parents == {"earth": 1, **{frames.base_link(m): 2 for m in range(N_UAVS)}}
    earth = static.transforms[0]  # earth -> map at the profile's geodetic origin (test_frames.py checks it)
    assert earth.child_frame_id == "map" and earth.transform.rotation.w != 1.0
    assert {t.child_frame_id for t in static.transforms} == {
        "map", *(c for m in range(N_UAVS) for c in (frames.gps_link(m), frames.antenna_link(m)))}


def test_tf_only_when_watched_and_static_frames_for_late_listeners(ros, profile):
    """Nobody on /tf: the sim builds no transforms; /tf_static (transient local) reaches a late listener.
    Agents on wall time (no use_sim_time) stamp their moves with the wall clock."""
    import time

    from qmacn_msgs.msg import Move
    from tf2_msgs.msg import TFMessage

    moves = []
    ros.make_node("moves").create_subscription(Move, topics.MOVE.name(0), moves.append,
                                               qos.profile(topics.MOVE.qos(N_UAVS).reader(1000)))
    started = time.time()
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=0, inference_episodes=1, wait_for_learner=False,
                   startup_settle_s=0.2)
    built = []
    publish = sim.tf.publish
    sim.tf.publish = lambda stamp, info: built.append(publish(stamp, info))
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0) and agents
    assert built == [False] * (STEPS + 1)  # asked every state, built none
    assert ros.spin_until(lambda: len(moves) == STEPS)
    assert all(started <= _ns(mv.header.stamp) / 1e9 <= time.time() for mv in moves)
    late = ros.make_node("late")
    static = []
    late.create_subscription(TFMessage, "/tf_static", static.append, qos.profile(topics.TF_STATIC.qos(0)))
    assert ros.spin_until(lambda: static, timeout_s=5.0)
    assert len(static[0].transforms) == 1 + 2 * N_UAVS  # earth -> map, two frames per UAV


def test_recorder_on_sim_time_keeps_its_timers_on_wall_time_and_stamps_in_sim_time(ros, tmp_path):
    """A recorder with use_sim_time and no /clock yet still discovers topics (steady timers); once /clock
    runs, it stamps what it writes with it (like ros2 bag record --use-sim-time)."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from qmacn_ros.bag.reader import read_bag
    from qmacn_ros.nodes.recorder_node import RecorderNode

    recorder = ros.add_node(RecorderNode(context=ros.context, parameter_overrides=params(
        bag_path=str(tmp_path / "bag"), n_uavs=N_UAVS, discovery_period_s=0.1, flush_interval_s=0.1,
        use_sim_time=True)))
    pub = ros.make_node("talker")
    extra = pub.create_publisher(String, "/fleet/extra", 10)
    clock = pub.create_publisher(Clock, "/clock", qos.profile(topics.CLOCK.qos(0)))
    assert ros.spin_until(lambda: "/fleet/extra" in recorder.counts and extra.get_subscription_count())
    for i, t in enumerate((30, 40, 50)):
        clock.publish(Clock(clock=Time(sec=t)))
        assert ros.spin_until(lambda t=t: recorder.get_clock().now().nanoseconds == t * 10**9)
        extra.publish(String(data=str(i)))
        assert ros.spin_until(lambda i=i: recorder.counts["/fleet/extra"] == i + 1)
    recorder.close()
    stamps = [m.timestamp_ns for m in read_bag(tmp_path / "bag").messages if m.topic == "/fleet/extra"]
    assert stamps == [30 * 10**9, 40 * 10**9, 50 * 10**9]


def test_play_clock_publishes_the_bags_time(ros, tmp_path):
    """qmacn-play --clock: /clock runs on the bag's time from the first message's and is at each message's
    time before the message goes out, as ros2 bag play --clock; between messages it ticks (50 Hz)."""
    from bag_synthetic import synthetic_run, write_run
    from rosgraph_msgs.msg import Clock

    from qmacn_ros.bag.reader import read_bag
    from qmacn_ros.nodes.play import BagPlayer

    write_run(tmp_path / "bag", synthetic_run(n_episodes=1, steps=3, dt_ns=100_000_000, t0_ns=5 * 10**9))
    contents = read_bag(tmp_path / "bag")
    users = [m for m in contents.messages if m.topic == topics.USERS.name()]
    listener = ros.make_node("listener")
    ticks = []
    listener.create_subscription(Clock, "/clock", lambda m: ticks.append(_ns(m.clock)),
                                 qos.profile(topics.Qos(topics.BEST_EFFORT, topics.VOLATILE, 1000)))
    player = BagPlayer(ros.make_node("player"), contents, topics=[topics.USERS.name()], rate=2.0,
                       clock_hz=50.0)
    clock_at_publish = []  # /clock's last value when each message was published
    pub = player.publishers[topics.USERS.name()]
    player.publishers[topics.USERS.name()] = type("Tapped", (), {"publish": lambda self, data: (
        clock_at_publish.append(player.clock.last_ns), pub.publish(data))})()

    def spin(seconds: float) -> None:
        ros.executor.spin_once(timeout_sec=max(seconds, 0.0))

    assert ros.spin_until(lambda: player.clock.publisher.get_subscription_count() > 0)
    stats = player.play(spin)
    assert stats.published == len(users) == 4
    late_ns = (stats.max_lag_s * 2.0 + 0.01) * 1e9  # how far past its time a late message's clock may be
    for got, m in zip(clock_at_publish, users, strict=True):
        assert m.timestamp_ns <= got <= m.timestamp_ns + late_ns
    t0, t_end = users[0].timestamp_ns, users[-1].timestamp_ns
    assert ros.spin_until(lambda: ticks and ticks[-1] == player.clock.last_ns)
    assert ticks[0] == t0 and all(a < b for a, b in itertools.pairwise(ticks))
    assert all(t0 <= t <= t_end + late_ns for t in ticks)
    assert len(ticks) > 2 * len(users)  # about 0.3 s of wall time between messages at rate 2: ~15 ticks


def test_play_cli_rejects_a_bad_clock_rate(tmp_path):
    from bag_synthetic import synthetic_run, write_run

    from qmacn_ros.nodes.play import main as play_main

    write_run(tmp_path / "bag", synthetic_run(n_episodes=1, steps=1))
    assert play_main([str(tmp_path / "bag"), "--clock", "-1"]) == 2


def test_tf2_msgs_has_the_standard_type_hash():
    """The workspace's tf2_msgs (or a system ROS's): rosidl's hash equals Jazzy's (rosbags ships it)."""
    import json
    from pathlib import Path

    from ament_index_python import get_package_share_directory
    from rosbags.typesys import Stores, get_typestore

    share = Path(get_package_share_directory("tf2_msgs"))
    entries = json.loads((share / "msg" / "TFMessage.json").read_text())["type_hashes"]
    built = next(e["hash_string"] for e in entries if e["type_name"] == "tf2_msgs/msg/TFMessage")
    assert built == get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
    assert built == "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
