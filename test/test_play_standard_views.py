"""qmacn-play --standard-views: the sim's standard views (/tf, /tf_static, Odometry, NavSatFix, BatteryState,
PoseArray) rebuilt from a bag's UavState/UserStates by the sim's own converters (docs/recording.md "The
standard views from a bag"): the states come back as the sim's StepOutputs, RViz-QoS viewers get the views
stamped in the bag's sim time, /tf_static reaches a late listener, views the bag holds are not published
twice, and bad inputs stop with a clear error."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from bag_synthetic import TOPIC_EXP, TOPIC_UAV, TOPIC_USERS, synthetic_run, write_run
from fleet_profile import write_small_profile

from qmacn_ros.bag.reader import read_bag
from qmacn_ros.bag.views import RecordedStates
from qmacn_ros.env import load_env_config
from qmacn_ros.interface.geodesy import GeodeticOrigin

ORIGIN = GeodeticOrigin(-33.9, 151.2, 58.0)  # not the default: the views must use the profile's


def _profile(path, n_uavs=2, n_users=5, origin: GeodeticOrigin | None = ORIGIN):
    """The small profile with the synthetic run's fleet (2 UAVs, 5 users) and ``origin``."""
    write_small_profile(path)
    data = yaml.safe_load(path.read_text())
    data["env"]["world"].update(n_uavs=n_uavs, n_users=n_users)
    if origin is None:
        data.pop("geodetic_origin", None)
    else:
        data["geodetic_origin"] = {"latitude_deg": origin.latitude_deg, "longitude_deg": origin.longitude_deg,
                                   "altitude_m": origin.altitude_m}
    path.write_text(yaml.safe_dump(data))
    return path


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _stamp_of(msg) -> int:
    """A view's stamp: its header's, a TFMessage's first transform's."""
    return _ns((msg.transforms[0] if hasattr(msg, "transforms") else msg).header.stamp)


def test_recorded_states_are_the_step_outputs_the_messages_carry(tmp_path):
    """Each state (every UAV's UavState and the UserStates) comes back as a StepOutput of those values, due
    when its last message was recorded, stamped with the UavStates' stamp; the energy drawn is the
    residual's drop (0 at the reset, NaN after a state the bag lacks); an incomplete state is left out."""
    run = synthetic_run(n_episodes=2, steps=3)
    dropped = next(i for i, r in enumerate(run) if r.topic == TOPIC_UAV and (r.msg.episode, r.msg.step,
                                                                             r.msg.uav_id) == (1, 1, 0))
    write_run(tmp_path / "bag", run[:dropped] + run[dropped + 1:])
    states = RecordedStates(read_bag(tmp_path / "bag"), load_env_config(str(_profile(tmp_path / "p.yaml"))))
    assert states.namespace == "/fleet" and states.skipped == 1
    keys = [(s.episode, s.step) for s in states.states]
    assert keys == [(e, k) for e in range(2) for k in range(4) if (e, k) != (1, 1)]
    uav = {(r.msg.episode, r.msg.step, r.msg.uav_id): r for r in run if r.topic == TOPIC_UAV}
    users = {(r.msg.episode, r.msg.step): r for r in run if r.topic == TOPIC_USERS}
    for due in states.states:
        e, k = due.episode, due.step
        stamp_ns, out = states.output(due)
        i, u = out.info, users[(e, k)].msg
        assert due.timestamp_ns == users[(e, k)].timestamp_ns  # the synthetic sim sends users last
        assert stamp_ns == _ns(uav[(e, k, 0)].msg.header.stamp)
        for m in range(2):
            s = uav[(e, k, m)].msg
            assert tuple(i.uav_xy[0, m]) == (s.true_position.x, s.true_position.y)
            assert tuple(i.gps_xy[0, m]) == (s.gps_position.x, s.gps_position.y)
            assert (i.altitude_m[0, m], i.energy_j[0, m], i.alive[0, m]) == (
                s.altitude_m, s.residual_energy_j, s.alive)
            if k == 0:
                assert i.energy_used_j[0, m] == 0.0
            elif (e, k - 1) == (1, 1):
                assert np.isnan(i.energy_used_j[0, m])
            else:  # the synthetic run draws 80 J hovering, 100 J moving
                assert i.energy_used_j[0, m] == pytest.approx(
                    uav[(e, k - 1, m)].msg.residual_energy_j - s.residual_energy_j, abs=1e-9)
                assert round(i.energy_used_j[0, m]) in (80, 100)
        assert [tuple(p) for p in i.user_xy[0]] == [(p.x, p.y) for p in u.positions]
        assert list(i.serving_uav[0]) == list(u.serving_uav) and out.reward[0] == u.reward
        served = np.asarray(u.serving_uav) >= 0
        assert i.support_rate[0] == served.mean() and i.total_qos[0] == pytest.approx(u.qos[served].sum())
        assert np.array_equal(i.served[0], np.asarray(u.serving_uav)[None, :] == np.arange(2)[:, None])
        assert np.all(np.isneginf(i.sinr_db[0][~served]))
        assert list(i.sinr_db[0][served]) == [10.0] * served.sum()
        assert (bool(out.terminated[0]), bool(out.truncated[0])) == (False, k == 4)


def test_recorded_states_refuse_a_bag_or_profile_they_cannot_rebuild(tmp_path):
    run = synthetic_run(n_episodes=1, steps=2)
    write_run(tmp_path / "full", run)
    full = read_bag(tmp_path / "full")
    config = load_env_config(str(_profile(tmp_path / "p2.yaml")))
    write_run(tmp_path / "users", [r for r in run if r.topic != TOPIC_UAV])
    with pytest.raises(ValueError, match="no qmacn_msgs/msg/UavState topic"):
        RecordedStates(read_bag(tmp_path / "users"), config)
    write_run(tmp_path / "uavs", [r for r in run if r.topic != TOPIC_USERS])
    with pytest.raises(ValueError, match="has /fleet/uav_states but no /fleet/users"):
        RecordedStates(read_bag(tmp_path / "uavs"), config)
    with pytest.raises(ValueError, match=r"UAVs \[0, 1\], the profile has 1 UAVs"):
        RecordedStates(full, load_env_config(str(_profile(tmp_path / "p1.yaml", n_uavs=1))))
    with pytest.raises(ValueError, match="no state in the bag has the UavStates of all 3 UAVs"):
        RecordedStates(full, load_env_config(str(_profile(tmp_path / "p3.yaml", n_uavs=3))))
    for r in run:  # a fleet that ran another profile: its experiences carry that env section's digest
        if r.topic == TOPIC_EXP:
            r.msg.env_digest = "0123456789abcdef"
    write_run(tmp_path / "other", run)
    with pytest.raises(ValueError, match="recorded with environment digest 0123456789abcdef"):
        RecordedStates(read_bag(tmp_path / "other"), config)


@pytest.mark.slow  # loads a profile (and torch with it)
def test_play_cli_standard_views_rejects_bad_inputs(tmp_path, capsys):
    pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
    from qmacn_ros.nodes.play import main as play_main

    run = synthetic_run(n_episodes=1, steps=1)
    write_run(tmp_path / "bag", run)
    write_run(tmp_path / "users", [r for r in run if r.topic != TOPIC_UAV])
    profile = _profile(tmp_path / "p.yaml")
    bad_origin = _profile(tmp_path / "bad.yaml", origin=GeodeticOrigin(100.0, 0.0, 0.0))
    bag = str(tmp_path / "bag")
    assert play_main([bag, "--standard-views", "--profile", str(tmp_path / "missing.yaml")]) == 2
    assert "config file not found" in capsys.readouterr().err
    assert play_main([bag, "--standard-views", "--profile", str(bad_origin)]) == 2
    assert "geodetic_origin.latitude_deg" in capsys.readouterr().err
    assert play_main([str(tmp_path / "users"), "--standard-views", "--profile", str(profile)]) == 2
    assert "no qmacn_msgs/msg/UavState topic" in capsys.readouterr().err
    assert play_main([bag, "--profile", str(profile)]) == 2
    assert "--profile: only with --standard-views" in capsys.readouterr().err


@pytest.mark.slow  # loads a profile (and torch with it)
def test_a_profile_without_geodetic_origin_uses_the_sims_default_and_says_so(tmp_path):
    pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
    from qmacn_ros.nodes.play import standard_views

    write_run(tmp_path / "bag", synthetic_run(n_episodes=1, steps=1))
    states, views, notes = standard_views(read_bag(tmp_path / "bag"), str(_profile(tmp_path / "p.yaml",
                                                                                      origin=None)))
    assert views.origin == GeodeticOrigin() and len(states.states) == 2
    assert len(notes) == 1 and "has no geodetic_origin" in notes[0] and "as the sim did" in notes[0]


def _rviz_qos(depth=5, latched=False):
    """RViz's display default (reliable, volatile, keep last 5); tf2_ros's listeners: /tf reliable depth 100,
    /tf_static reliable, transient local."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


@pytest.mark.slow  # loads a profile (and torch with it)
def test_player_publishes_each_recorded_states_views_as_the_sim_would(ros, tmp_path):
    """In one process: every state's /tf (the UAVs' true poses), Odometry (pose, the step's velocity),
    NavSatFix (the GPS reading from the profile's origin), BatteryState (the residual's drop as current),
    PoseArray, stamped as the UavStates; /tf_static to a listener that subscribes after the playback."""
    pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
    pytest.importorskip("tf2_msgs.msg", reason="tf2_msgs not built: run scripts/setup.sh")
    from geometry_msgs.msg import PoseArray
    from nav_msgs.msg import Odometry
    from qmacn_msgs.msg import UserStates
    from sensor_msgs.msg import BatteryState, NavSatFix
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray

    from qmacn_ros.interface import topics
    from qmacn_ros.interface.geodesy import geodetic_to_enu
    from qmacn_ros.nodes.play import BagPlayer, standard_views
    from qmacn_ros.nodes.tf_view import static_message

    run = synthetic_run(n_episodes=2, steps=3, dt_ns=20_000_000)
    write_run(tmp_path / "bag", run)
    contents = read_bag(tmp_path / "bag")
    states, views, notes = standard_views(contents, str(_profile(tmp_path / "p.yaml")))
    assert notes == [] and views.origin == ORIGIN
    viewer = ros.make_node("rviz_like")
    got: dict[str, list] = {}

    def sub(cls, name, qos):
        got[name] = []
        viewer.create_subscription(cls, name, got[name].append, qos)

    deep = _rviz_qos(100)  # RViz's reliability and durability; deep: one executor runs player and viewer
    sub(TFMessage, "/tf", deep)
    sub(UserStates, TOPIC_USERS, deep)
    sub(MarkerArray, topics.MARKERS.name(), deep)
    sub(PoseArray, topics.USER_POSES.name(), deep)
    for m in range(2):
        for cls, row in ((Odometry, topics.ODOMETRY), (NavSatFix, topics.GPS_FIX),
                         (BatteryState, topics.BATTERY)):
            sub(cls, row.name(m), deep)
    player = BagPlayer(ros.make_node("player"), contents, topics=[TOPIC_USERS], states=states, views=views)
    assert player.replay.pubs.from_bag == [] and player.replay.markers is not None

    def spin(seconds: float) -> None:
        ros.executor.spin_once(timeout_sec=max(seconds, 0.0))

    assert player.wait_for_subscribers(spin, timeout_s=10.0)
    assert ros.spin_until(lambda: all(viewer.count_publishers(name) for name in got))  # both sides matched
    ros.spin_until(lambda: False, timeout_s=0.5)  # as qmacn-play's --delay: let discovery settle
    player.play(spin)
    n = len(states.states)
    assert n == 8 and player.replay.published == n
    per_state = [name for name in got if name != topics.MARKERS.name()]
    assert ros.spin_until(lambda: all(len(got[name]) == n for name in per_state)), {
        name: len(v) for name, v in got.items()}
    assert got[topics.MARKERS.name()]  # at most 10 a second (the sim's MarkerView)

    uav = {(r.msg.episode, r.msg.step, r.msg.uav_id): r.msg for r in run if r.topic == TOPIC_UAV}
    users = {(r.msg.episode, r.msg.step): r.msg for r in run if r.topic == TOPIC_USERS}
    order = [(s.episode, s.step) for s in states.states]
    stamps = [_ns(uav[(e, k, 0)].header.stamp) for e, k in order]
    assert [_ns(t.transforms[0].header.stamp) for t in got["/tf"]] == stamps
    for tf, (e, k) in zip(got["/tf"], order, strict=True):
        assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [
            ("map", f"uav_{m}/base_link") for m in range(2)]
        for m, t in enumerate(tf.transforms):
            p = uav[(e, k, m)].true_position
            assert (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == (
                p.x, p.y, p.z)
    step_s, voltage = 10.0, 15.2  # the profile's step and battery voltage
    for m in range(2):
        odoms, fixes = got[topics.ODOMETRY.name(m)], got[topics.GPS_FIX.name(m)]
        batteries = got[topics.BATTERY.name(m)]
        for i, (e, k) in enumerate(order):
            s = uav[(e, k, m)]
            o, f, b = odoms[i], fixes[i], batteries[i]
            assert [_ns(x.header.stamp) for x in (o, f, b)] == [stamps[i]] * 3
            p = o.pose.pose.position
            assert (p.x, p.y, p.z) == (s.true_position.x, s.true_position.y, s.true_position.z)
            v = o.twist.twist.linear
            if k == 0:
                assert (v.x, v.y) == (0.0, 0.0)
            else:
                before = uav[(e, k - 1, m)].true_position
                assert (v.x, v.y) == pytest.approx(((p.x - before.x) / step_s, (p.y - before.y) / step_s))
            east, north, up = (float(c) for c in geodetic_to_enu(f.latitude, f.longitude, f.altitude, ORIGIN))
            gps = (s.gps_position.x, s.gps_position.y, s.altitude_m)
            assert (east, north, up) == pytest.approx(gps, abs=1e-6)
            used = 0.0 if k == 0 else uav[(e, k - 1, m)].residual_energy_j - s.residual_energy_j
            assert b.current == pytest.approx(-used / step_s / voltage, rel=1e-6)  # float32 on the wire
            assert b.present == s.alive
    for poses, key in zip(got[topics.USER_POSES.name()], order, strict=True):
        assert [(q.position.x, q.position.y) for q in poses.poses] == [
            (q.x, q.y) for q in users[key].positions]

    late: list = []  # a listener that comes after the playback: /tf_static is latched (transient local)
    viewer.create_subscription(TFMessage, "/tf_static", late.append, _rviz_qos(1, latched=True))
    assert ros.spin_until(lambda: late)
    assert late[0] == static_message(2, ORIGIN)


@pytest.mark.slow  # loads a profile (and torch with it)
def test_views_the_bag_holds_are_played_from_it_not_rebuilt(ros, tmp_path):
    pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
    pytest.importorskip("tf2_msgs.msg", reason="tf2_msgs not built: run scripts/setup.sh")
    from qmacn_ros.bag.typestore import fleet_typestore
    from qmacn_ros.bag.writer import BagWriter, qos_profile
    from qmacn_ros.nodes.play import BagPlayer, standard_views

    store = fleet_typestore()
    empty = {"/tf": ("tf2_msgs/msg/TFMessage", store.types["tf2_msgs/msg/TFMessage"]([])),
             "/fleet/markers": ("visualization_msgs/msg/MarkerArray",
                                store.types["visualization_msgs/msg/MarkerArray"]([]))}
    run = synthetic_run(n_episodes=1, steps=1)
    with BagWriter(tmp_path / "bag") as writer:
        for topic, msgtype in ((TOPIC_UAV, "qmacn_msgs/msg/UavState"),
                               (TOPIC_USERS, "qmacn_msgs/msg/UserStates"),
                               *((t, v[0]) for t, v in empty.items())):
            writer.add_topic(topic, msgtype, [qos_profile()])
        for r in run:
            if r.topic in (TOPIC_UAV, TOPIC_USERS):
                writer.write(r.topic, r.timestamp_ns, r.cdr())
        for topic, (msgtype, msg) in empty.items():
            writer.write(topic, run[-1].timestamp_ns, store.serialize_cdr(msg, msgtype))
    contents = read_bag(tmp_path / "bag")
    states, views, _ = standard_views(contents, str(_profile(tmp_path / "p.yaml")))
    player = BagPlayer(ros.make_node("player"), contents, states=states, views=views)
    replay = player.replay
    assert sorted(replay.pubs.from_bag) == ["/fleet/markers", "/tf"] and replay.markers is None
    assert "/tf" not in replay.pubs.rebuilt and "/tf_static" in replay.pubs.rebuilt
    assert {"/tf", "/fleet/markers"} <= set(player.publishers)  # played as recorded


@pytest.mark.processes
@pytest.mark.slow
def test_play_of_a_recorded_fleet_shows_the_views_the_sim_showed(ros, tmp_path, reaper):
    """A fleet on sim time recorded (sim, agents, recorder; state noise on, a non-default geodetic origin),
    then qmacn-play --standard-views in its own process: a viewer with RViz's/tf2's default QoS gets /tf,
    Odometry, NavSatFix, BatteryState and PoseArray for every recorded state, stamped t(e, k), equal to what
    the live sim published at that stamp (the battery current to float32: the bag has the residual's drop,
    the sim the energy drawn), /clock, and /tf_static after it subscribed late."""
    import os
    import subprocess
    import sys

    from fleet_helpers import N_UAVS, ROOT, STEPS, fleet_keys, make_agent, make_sim, params, stop
    from geometry_msgs.msg import PoseArray
    from nav_msgs.msg import Odometry
    from qmacn_msgs.msg import UavState
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import BatteryState, NavSatFix
    from tf2_msgs.msg import TFMessage

    from qmacn_ros.interface import topics
    from qmacn_ros.interface.sim_time import SimTime
    from qmacn_ros.nodes import qos
    from qmacn_ros.nodes.recorder_node import RecorderNode

    profile = _profile(tmp_path / "noisy.yaml", n_uavs=N_UAVS, n_users=8)
    data = yaml.safe_load(profile.read_text())
    data["env"]["noise"]["state_noise"] = True
    profile.write_text(yaml.safe_dump(data))
    rows = [(TFMessage, topics.TF.name()), (PoseArray, topics.USER_POSES.name())] + [
        (cls, row.name(m)) for m in range(N_UAVS)
        for cls, row in ((Odometry, topics.ODOMETRY), (NavSatFix, topics.GPS_FIX),
                         (BatteryState, topics.BATTERY))]

    def subscribe(node, got, qos_of):
        for cls, name in rows:
            got[name] = []
            node.create_subscription(cls, name, got[name].append, qos_of(name))

    # the live run: what the sim published (deep readers: the reference)
    live_node, live = ros.make_node("live"), {}
    subscribe(live_node, live, lambda name: _rviz_qos(1000))
    live_static: list = []
    live_node.create_subscription(TFMessage, "/tf_static", live_static.append, _rviz_qos(1, latched=True))
    recorder = ros.add_node(RecorderNode(context=ros.context, parameter_overrides=params(
        bag_path=str(tmp_path / "bag"), n_uavs=N_UAVS, flush_interval_s=0.2, authenticate=True,
        key_dir=str(fleet_keys()), use_sim_time=True)))
    agents = [make_agent(ros, profile, m, use_sim_time=True) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=0, inference_episodes=2, wait_for_learner=False,
                   wait_for_recorder=True, startup_settle_s=1.0, use_sim_time=True)
    assert ros.spin_until(lambda: sim.finished, timeout_s=120.0), sim.statistics()
    n_states = 2 * (STEPS + 1)
    assert ros.spin_until(lambda: recorder.counts.get(qos.UAV_STATES, 0) == n_states * N_UAVS
                          and recorder.counts.get(qos.USERS, 0) == n_states, timeout_s=20.0), recorder.counts
    for node in (sim, *agents, recorder):
        stop(ros, node)  # gone before the playback: what the viewer gets below comes from qmacn-play
    assert live_static and len(live[topics.TF.name()]) >= STEPS

    viewer, got = ros.make_node("rviz_like"), {}
    subscribe(viewer, got, lambda name: _rviz_qos(100 if name == topics.TF.name() else 5))
    recorded = []
    viewer.create_subscription(UavState, qos.UAV_STATES, recorded.append, qos.uav_states_qos())
    ticks: list = []
    viewer.create_subscription(Clock, "/clock", ticks.append, qos.profile(topics.CLOCK.qos(0)))
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, "-m", "qmacn_ros.nodes.play", str(tmp_path / "bag"), "--standard-views",
           "--profile", str(profile), "--rate", "20", "--topics", qos.UAV_STATES,
           "--wait-for-subscribers", "60", "--delay", "1.0"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    reaper.append(proc)
    late: list = []  # subscribes once the playback runs: /tf_static was published before it, latched
    assert ros.spin_until(lambda: got[topics.TF.name()] or proc.poll() is not None, timeout_s=90.0)
    viewer.create_subscription(TFMessage, "/tf_static", late.append, _rviz_qos(1, latched=True))
    assert ros.spin_until(lambda: proc.poll() is not None, timeout_s=90.0)
    assert proc.returncode == 0, proc.stderr.read()
    assert ros.spin_until(lambda: late and all(len(got[name]) == n_states for _, name in rows),
                          timeout_s=10.0), {name: len(v) for name, v in got.items()}
    assert late[0] == live_static[0]  # earth -> map at the profile's origin, every UAV's sensor frames
    assert ticks and len(recorded) == n_states * N_UAVS  # --standard-views implies --clock

    sim_time = SimTime.of(load_env_config(str(profile)))
    state_stamps = sorted({sim_time.ns(s.episode, s.step) for s in recorded})
    assert len(state_stamps) == n_states
    by_stamp = {name: {_stamp_of(msg): msg for msg in msgs} for name, msgs in live.items()}
    compared = 0
    for _, name in rows:
        played = got[name]
        stamps = [_stamp_of(msg) for msg in played]
        assert stamps == state_stamps, name  # every state, in order, at t(e, k)
        for stamp, msg in zip(stamps, played, strict=True):
            reference = by_stamp[name].get(stamp)
            if reference is None:
                continue  # the live sim had not seen the subscriber yet
            compared += 1
            if isinstance(msg, BatteryState):
                assert msg.current == pytest.approx(reference.current, rel=1e-6), name
                assert math.isnan(msg.temperature) and math.isnan(reference.temperature)  # not modelled
                msg.current, msg.temperature, reference.temperature = reference.current, 0.0, 0.0
            assert msg == reference, name
    assert compared >= len(rows) * STEPS
    tf_alive = [len(t.transforms) for t in got[topics.TF.name()]]
    assert tf_alive == [sum(s.alive for s in recorded if sim_time.ns(s.episode, s.step) == t)
                        for t in state_stamps]
