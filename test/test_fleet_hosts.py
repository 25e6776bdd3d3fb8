"""The fleet across hosts: network namespaces, DDS discovery over veth links, loss, link flaps, cleanup.

Needs root (CI runs as root) and iproute2; the loss and static-discovery tests need nftables, which the
hosts module installs with apt when it is missing. Every namespace made here is removed again, checked
against ``ip netns list`` before and after.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from test_fleet_script import interruptible

from qmacn_ros.tools import hosts

ROOT = Path(__file__).resolve().parents[1]
FLEET = ROOT / "scripts" / "fleet.sh"
PROBE = Path(__file__).resolve().parent / "hosts_probe.py"
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros"

needs_root = pytest.mark.root  # skipped without root and iproute2 (test/conftest.py)
needs_install = pytest.mark.skipif(not (EXE / "sim").exists(), reason="not set up: run scripts/setup.sh")


def _run_id(tag: str) -> str:
    return f"t{os.getpid() % 100000}{tag}"


@pytest.fixture
def namespaces_unchanged():
    """``ip netns list`` is the same after the test as before it (and whatever the test left is removed)."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        yield None
        return
    before = set(hosts.list_namespaces())
    made: list[hosts.Network] = []
    yield made
    for net in made:
        hosts.down(net)
    assert set(hosts.list_namespaces()) == before


def _up(made, tag, n_uavs=2, **kwargs) -> hosts.Network:
    net = hosts.plan(_run_id(tag), n_uavs, profile_dir="/tmp", **kwargs)
    made.append(net)
    hosts.up(net, say=lambda _line: None)
    return net


def _in_host(net, process, *cmd):
    return [*hosts.prefix(net, process), *cmd]


# ---------------------------------------------------------------------------- no root needed


def test_plan_names_addresses_and_validation(tmp_path):
    net = hosts.plan("abc", 3, profile_dir=tmp_path)
    assert [h.address for h in net.hosts] == ["198.18.0.1", "198.18.0.11", "198.18.0.12", "198.18.0.13"]
    assert net.namespaces == ["qmacn-abc-net", "qmacn-abc-ground", "qmacn-abc-uav0", "qmacn-abc-uav1",
                              "qmacn-abc-uav2"]
    assert net.host_of("sim") == net.host_of("learner") == net.host_of("recorder") == net.ground
    assert net.host_of("agent_2") == net.uav(2)
    assert hosts.Network.from_json(net.to_json()) == net
    for bad in (dict(run="a-b", n_uavs=1), dict(run="x", n_uavs=0), dict(run="x", n_uavs=1, discovery="mdns"),
                dict(run="x", n_uavs=1, loss_pct=100.0), dict(run="x", n_uavs=1, repair="slow")):
        with pytest.raises(ValueError):
            hosts.plan(**bad)


def test_discovery_environment_of_each_mode(tmp_path):
    subnet = hosts.process_env(hosts.plan("a", 2, profile_dir=tmp_path))
    assert subnet["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and "ROS_STATIC_PEERS" not in subnet
    assert subnet["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"  # no shared memory past the links
    assert subnet["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("qmacn-a-dds.xml")
    static = hosts.process_env(hosts.plan("a", 2, discovery="static", repair="default", profile_dir=tmp_path))
    assert static["ROS_STATIC_PEERS"] == "198.18.0.1;198.18.0.11;198.18.0.12"
    assert static["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in static
    words = hosts.prefix(hosts.plan("a", 2, profile_dir=tmp_path), "agent_1")
    assert words[:4] == ["ip", "netns", "exec", "qmacn-a-uav1"] and "-u" in words


def test_fault_rules_text():
    rules = hosts.fault_rules(10, block_multicast=True)
    assert 'iifname != "lo" meta l4proto udp numgen random mod 100 < 10 drop' in rules
    assert 'oifname != "lo" ip daddr 224.0.0.0/4 drop' in rules
    assert "drop" not in hosts.fault_rules(0, block_multicast=False)


def test_link_flap_spec():
    assert hosts.parse_flap("1:2.5-4", 4) == (1, 2.5, 4.0)
    for bad in ("1:4-2", "4:1-2", "x", "1:2"):
        with pytest.raises(ValueError):
            hosts.parse_flap(bad, 4)


def test_fleet_sh_hosts_without_root_exits_2(tmp_path):
    if os.geteuid() == 0:  # run it as nobody
        if shutil.which("setpriv") is None:
            pytest.skip("no setpriv to drop root")
        # The script comes on stdin, opened here as root: nobody cannot open it by its path when the
        # checkout lies in a folder other users cannot enter (a clone in `mktemp -d`, mode 0700: bash then
        # exits 126, "Permission denied"). Its ROOT is then /, and --hosts is refused before ROOT is used.
        cmd = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "bash", "/dev/stdin", "--hosts"]
    else:
        cmd = ["bash", str(FLEET), "--hosts"]
    with FLEET.open() as script:
        proc = subprocess.run(cmd, stdin=script, capture_output=True, text=True, timeout=60, cwd="/")
    assert proc.returncode == 2, proc.stderr
    assert "needs root" in proc.stderr


def test_fleet_sh_loss_needs_hosts():
    proc = subprocess.run(["bash", str(FLEET), "--loss", "10"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "need --hosts" in proc.stderr


# ---------------------------------------------------------------------------- namespaces


@needs_root
def test_hosts_up_and_down(namespaces_unchanged):
    root_links = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout
    net = _up(namespaces_unchanged, "a", n_uavs=2)
    assert set(net.namespaces) <= set(hosts.list_namespaces())
    for h in net.hosts:
        addr = subprocess.run(["ip", "-n", h.netns, "-o", "-4", "addr", "show", "eth0"], capture_output=True,
                              text=True).stdout
        assert f"{h.address}/24" in addr
        routes = subprocess.run(["ip", "-n", h.netns, "route"], capture_output=True, text=True).stdout
        assert "default" not in routes  # nothing leaves the namespaces
        assert sorted(r.split()[0] for r in routes.splitlines()) == ["198.18.0.0/24", "224.0.0.0/4"]
    # the caller's namespace is untouched: no new link, no 198.18 address
    assert subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout == root_links
    assert "198.18." not in subprocess.run(["ip", "-o", "addr"], capture_output=True, text=True).stdout
    hosts.set_link(net, 1, False)
    state = subprocess.run(["ip", "-n", net.switch, "-o", "link", "show", net.uav(1).port],
                           capture_output=True, text=True).stdout
    assert "state DOWN" in state
    hosts.set_link(net, 1, True)
    assert sorted(hosts.down(net)) == sorted(net.namespaces)


@needs_root
def test_failed_setup_removes_what_it_made(namespaces_unchanged, monkeypatch):
    net = hosts.plan(_run_id("f"), 2, profile_dir="/tmp")
    namespaces_unchanged.append(net)
    calls = []
    real = hosts._run

    def failing(*cmd, **kwargs):
        calls.append(cmd)
        if len(calls) == 12:
            raise hosts.HostsError("injected failure")
        return real(*cmd, **kwargs)

    monkeypatch.setattr(hosts, "_run", failing)
    with pytest.raises(hosts.HostsError, match="injected"):
        hosts.up(net, say=lambda _line: None)
    assert not [ns for ns in hosts.list_namespaces() if ns.startswith(f"qmacn-{net.run}-")]


@needs_root
@pytest.mark.parametrize("discovery", ["subnet", "static"])
def test_dds_discovery_across_hosts(namespaces_unchanged, discovery):
    """A publisher on the ground host reaches a subscriber on a UAV host, over the links only."""
    net = _up(namespaces_unchanged, discovery[:2], n_uavs=1, discovery=discovery)
    assert _probe_pair(net, lambda words: words, wait_s=180) == 0  # generous: a loaded machine starts slowly
    if discovery == "static":
        # the control: the same hosts without the static peers (multicast discovery, but multicast is
        # dropped there) find nobody, so it was the static peers that did it
        def no_peers(words):
            return [w.replace("=LOCALHOST", "=SUBNET") for w in words
                    if not w.startswith("ROS_STATIC_PEERS=")]
        assert _probe_pair(net, no_peers, wait_s=8) == 1


def _probe_pair(net, change, wait_s) -> int:
    """Publisher on the ground host, subscriber on UAV 0's; the subscriber's exit status."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50))
    pub = subprocess.Popen([*change(hosts.prefix(net, "sim")), sys.executable, str(PROBE), "dds-pub"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        sub = subprocess.run([*change(hosts.prefix(net, "agent_0")), sys.executable, str(PROBE), "dds-sub",
                              "3", str(wait_s)], env=env, capture_output=True, text=True, timeout=wait_s + 60)
        return sub.returncode
    finally:
        pub.send_signal(signal.SIGINT)
        pub.wait(timeout=20)


@needs_root
def test_loss_drops_that_share_of_udp(namespaces_unchanged):
    net = _up(namespaces_unchanged, "l", n_uavs=1, loss_pct=20)
    recv = subprocess.Popen(_in_host(net, "agent_0", sys.executable, str(PROBE), "udp-recv", "5555", "4"),
                            stdout=subprocess.PIPE, text=True)
    time.sleep(1.0)  # the receiver binds
    subprocess.run(_in_host(net, "sim", sys.executable, str(PROBE), "udp-send", net.uav(0).address, "5555",
                            "3000"), check=True, timeout=60)
    received = int(recv.communicate(timeout=30)[0].strip())
    # 20 % dropped on the UAV host's way in: 2400 expected, binomial sd ~22; a wide band, never flaky
    assert 2150 < received < 2650, received
    rules = subprocess.run(["ip", "netns", "exec", net.uav(0).netns, "nft", "list", "table", "inet",
                            hosts.FAULT_TABLE], capture_output=True, text=True).stdout
    assert "numgen random mod 100 < 20 drop" in rules
    ground = subprocess.run(["ip", "netns", "exec", net.ground.netns, "nft", "list", "ruleset"],
                            capture_output=True, text=True).stdout
    assert "numgen" not in ground  # only the UAV hosts' links are lossy


# ---------------------------------------------------------------------------- fleet.sh --hosts


def _fleet(out: Path, *args: str, timeout_s: float = 600, move_timeout: str = "1",
           during: Callable[[subprocess.Popen], None] | None = None) -> subprocess.CompletedProcess:
    """Run fleet.sh to its end; ``during(proc)``, if given, runs while it does (its output waits in the
    pipes meanwhile: fleet.sh prints a few lines before the sim's progress)."""
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    cmd = ["bash", str(FLEET), "--out", str(out), "--move-timeout", move_timeout, "--agents-per-process", "1",
           *args]  # an agent process and host per UAV, as these tests' names expect
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        if during is not None:
            during(proc)
        stdout, stderr = proc.communicate(timeout=timeout_s)
    except BaseException as exc:  # SIGTERM: its trap stops the processes and removes the hosts
        proc.send_signal(signal.SIGTERM)
        try:
            stdout, stderr = proc.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
        hosts.down_run(f"f{proc.pid}")  # its run id: whatever the trap could not remove
        if not isinstance(exc, subprocess.TimeoutExpired):
            raise
        pytest.fail(f"fleet.sh gave no result in {timeout_s} s:\n{stdout[-3000:]}\n{stderr[-3000:]}")
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


def _no_child_alive(out: Path) -> None:
    for line in (out / "pids").read_text().splitlines():
        pid = int(line.split()[1])
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def _bag_steps(bag: Path):
    from qmacn_ros.bag.gaps import index_steps
    from qmacn_ros.bag.reader import read_bag

    contents = read_bag(bag)
    counts = {}
    for m in contents.messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return index_steps(contents.messages), counts


@needs_root
@needs_install
@pytest.mark.processes
def test_fleet_across_hosts_under_loss(tmp_path, namespaces_unchanged):
    """--hosts --loss 10: completes, records every step's messages, leaves no namespace or process."""
    out = tmp_path / "run"
    steps, episodes, n_uavs = 8, 3, 4
    proc = _fleet(out, "--hosts", "--loss", "10", "--training", "2", "--inference", "1",
                  "--max-steps", str(steps))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "discovery subnet, loss 10 % per UAV host" in proc.stdout
    assert "removed 6 namespaces" in proc.stdout
    _no_child_alive(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == episodes and summary["steps"] == episodes * steps
    assert summary["authenticated"] and summary["auth_rejections"] == {}
    _assert_every_step_recorded(out, summary, episodes, steps, n_uavs, training=2)
    assert (out / "analysis" / "episodes.csv").is_file()


@needs_root
@needs_install
@pytest.mark.processes
def test_fleet_across_group_hosts(tmp_path, namespaces_unchanged):
    """--hosts --agents-per-process 2 (#27 item 2): a namespace per agent process, each holding two UAVs'
    agents; the run completes, every step recorded, nothing left behind."""
    out = tmp_path / "run"
    steps, episodes, n_uavs = 6, 2, 4
    proc = _fleet(out, "--hosts", "--agents-per-process", "2", "--training", "1", "--inference", "1",
                  "--max-steps", str(steps))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    net = hosts.Network.from_json((out / "hosts.json").read_text())
    assert [h.name for h in net.hosts] == ["ground", "uavs0-1", "uavs2-3"] and net.group_size == 2
    assert net.host_of("agents_2-3") == net.uav(3) == net.hosts[2]
    assert "removed 4 namespaces" in proc.stdout  # the switch, the ground and the two group hosts
    assert sorted(line.split()[0] for line in (out / "pids").read_text().splitlines()) == [
        "agents_0-1", "agents_2-3", "learner", "recorder", "sim"]
    _no_child_alive(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == episodes and summary["steps"] == episodes * steps
    assert summary["authenticated"] and summary["auth_rejections"] == {}
    _assert_every_step_recorded(out, summary, episodes, steps, n_uavs, training=1)


def _assert_every_step_recorded(out: Path, summary: dict, episodes: int, steps: int, n_uavs: int,
                                training: int) -> dict[str, int]:
    """The reliable topics in the bag: every step's observations, a move or a counted timeout for every
    UAV and step, the training episodes' experiences, the UAV and user states once each. The bag's
    message count per topic."""
    index, counts = _bag_steps(out / "bag")
    timeouts = summary["move_timeouts_per_uav"]
    for m in range(n_uavs):
        for e in range(episodes):
            assert index.steps["Observation"][m][e] == set(range(steps)), (m, e)
        moves = sum(len(index.steps["Move"][m][e]) for e in range(episodes))
        assert moves + timeouts[m] >= episodes * steps  # every step: a recorded move or a counted timeout
    for e in range(training):
        assert index.steps["Experience"][-1][e] == set(range(steps))
    assert counts["/fleet/users"] == episodes * (steps + 1)
    assert counts["/fleet/uav_states"] == episodes * (steps + 1) * n_uavs
    return counts


def _started_hosts(out: Path, proc: subprocess.Popen, timeout_s: float = 180) -> hosts.Network:
    """The hosts of the fleet.sh run ``proc`` writes to ``out``, once they are up (its first process
    started)."""
    deadline = time.monotonic() + timeout_s
    while not (out / "logs" / "learner.log").exists():
        assert proc.poll() is None, "fleet.sh ended before it started the fleet"
        assert time.monotonic() < deadline, "fleet.sh made no hosts"
        time.sleep(0.1)
    return hosts.Network.from_json((out / "hosts.json").read_text())


def _probe_lines(path: Path) -> dict[str, set[tuple[int, ...]]]:
    """What the ``views`` probe received: reader -> the keys of its messages (repeats collapse)."""
    got: dict[str, set[tuple[int, ...]]] = {}
    for line in path.read_text().splitlines():
        _time, reader, *key = line.split()
        got.setdefault(reader, set()).add(tuple(int(k) for k in key))
    return got


def _bag_marker_stamps(bag: Path) -> list[tuple[int, int]]:
    """The stamps of the MarkerArrays in the bag (the first marker's header), in order."""
    from qmacn_ros.bag.reader import read_bag

    contents = read_bag(bag, topics=["/fleet/markers"])
    stamps = []
    for raw in contents.messages:
        markers = contents.decode(raw).markers
        stamps.append((int(markers[0].header.stamp.sec), int(markers[0].header.stamp.nanosec)) if markers
                      else (0, 0))
    return stamps


def _from_first(received: set[tuple[int, ...]], published: list[tuple[int, ...]]) -> tuple[int, int]:
    """(received, published) counted from the first message ``received`` on: a subscription that matched
    late does not count as one that lost what came before it."""
    if not received:
        return 0, 0
    first = min(received)
    return len(received), sum(1 for key in published if key >= first)


@needs_root
@needs_install
@pytest.mark.processes
def test_under_loss_best_effort_views_thin_out_and_reliable_topics_deliver(tmp_path, namespaces_unchanged):
    """--hosts --loss 20, with a viewer on UAV 0's (lossy) host: its best-effort subscriptions of the
    viewing topics miss messages, its reliable one of the same topic misses none, and the reliable
    topics are complete in the bag.

    The sim publishes the UAV and user states and the markers reliably (a viewer such as RViz subscribes
    reliable by default); a viewer that subscribes best effort, as this probe does, misses messages,
    so what thins out is a best-effort subscription of a reliable writer (test/hosts_probe.py
    ``views``: all three, and the user states once more reliably). Discovery over a lossy link takes
    seconds (a lost endpoint announcement waits for its repair: 0.2-4 s measured at 20 % loss), so each
    subscription is judged from its own first message on, and ``--step-period 0.1`` keeps the lockstep
    going for 12 s. At 20 % loss a best-effort reader keeps about 80 % (less for the markers, which span
    two IP fragments)."""
    out, seen = tmp_path / "run", tmp_path / "probe.txt"
    steps, episodes, n_uavs = 40, 3, 4
    probe: list[subprocess.Popen] = []

    def start_probe(proc: subprocess.Popen) -> None:
        net = _started_hosts(out, proc)
        env = dict(os.environ, ROS_DOMAIN_ID="177")
        probe.append(subprocess.Popen(_in_host(net, "agent_0", sys.executable, str(PROBE), "views", str(seen),
                                               "600"), env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))

    try:
        proc = _fleet(out, "--hosts", "--loss", "20", "--training", "2", "--inference", "1", "--max-steps",
                      str(steps), "--step-period", "0.1", "--domain-id", "177", "--no-analyze",
                      move_timeout="3", during=start_probe)
    finally:
        for p in probe:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == episodes and summary["steps"] == episodes * steps
    _assert_every_step_recorded(out, summary, episodes, steps, n_uavs, training=2)
    _no_child_alive(out)

    got = _probe_lines(seen)
    users = [(e, k, 0) for e in range(episodes) for k in range(steps + 1)]
    uav_states = [(e, k, m) for e, k, _ in users for m in range(n_uavs)]
    counted = {"users_reliable": _from_first(got.get("users_reliable", set()), users),
               "users_best_effort": _from_first(got.get("users_best_effort", set()), users),
               "uav_states_best_effort": _from_first(got.get("uav_states_best_effort", set()), uav_states),
               "markers": _from_first(got.get("markers", set()), _bag_marker_stamps(out / "bag"))}
    # the control: the reliable subscription on the same lossy host has every state from its first on
    received, published = counted["users_reliable"]
    assert received == published >= 20, counted
    for reader in ("users_best_effort", "uav_states_best_effort", "markers"):
        received, published = counted[reader]
        assert published >= 20, (reader, counted)  # it was there for at least 20 messages
        # fewer, and not nothing: thinned out (the markers are counted against the recorder's, on the
        # lossless ground host)
        assert 0 < received < published, (reader, counted)


@needs_root
@needs_install
@pytest.mark.processes
def test_link_flap_hovers_and_rejoins(tmp_path, namespaces_unchanged):
    """UAV 1's link down for 10 s: its moves time out (hover), its agent keeps running, it answers again.

    A 3 s move timeout: only the flap, not a slow answer on a loaded machine, makes a move time out. The
    flap starts 4 s after the sim saw every peer, so that the first parameters reach every agent before it
    (a flap from 0 s can cover the whole start-up sync on a loaded machine: no step opens while the link is
    down, and nothing times out), and steps of at least 0.2 s keep the 90 steps running through it."""
    out = tmp_path / "run"
    steps = 30
    proc = _fleet(out, "--hosts", "--link-flap", "1:4-14", "--training", "1", "--inference", "2",
                  "--max-steps", str(steps), "--step-period", "0.2", "--no-analyze", move_timeout="3")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    flap_log = (out / "logs" / "flap_1.log").read_text()
    assert "link down" in flap_log and "link up" in flap_log
    summary = json.loads((out / "summary.json").read_text())
    per_uav = summary["move_timeouts_per_uav"]
    assert per_uav[1] > 0 and per_uav[0] == per_uav[2] == per_uav[3] == 0, per_uav
    assert summary["per_episode"][-1]["move_timeouts"] == 0  # back after the flap: it answers every step
    index, _ = _bag_steps(out / "bag")
    assert index.steps["Move"][1][2] == set(range(steps))
    _no_child_alive(out)


def _log_times(log: Path, pattern: str) -> list[tuple[float, re.Match]]:
    """(wall time, match) of every line of a ROS log (``[INFO] [<time>] [<node>]: ...``) that matches
    ``pattern`` (none while the log does not exist)."""
    found = []
    for line in (log.read_text(errors="replace") if log.exists() else "").splitlines():
        stamp, match = re.match(r"\[\w+\] \[(\d+\.\d+)\]", line), re.search(pattern, line)
        if stamp and match:
            found.append((float(stamp.group(1)), match))
    return found


def _moves(bag: Path, n_uavs: int) -> dict[int, list[tuple[int, int, int, float]]]:
    """Each UAV's recorded moves as (episode, step, policy version, stamp in s), in step order."""
    from qmacn_ros.bag.reader import read_bag

    contents = read_bag(bag, topics=[f"/fleet/uav_{m}/move" for m in range(n_uavs)])
    moves: dict[int, list[tuple[int, int, int, float]]] = {m: [] for m in range(n_uavs)}
    for raw in contents.messages:
        mv = contents.decode(raw)
        moves[int(mv.uav_id)].append((int(mv.episode), int(mv.step), int(mv.policy_version),
                                      mv.header.stamp.sec + mv.header.stamp.nanosec * 1e-9))
    return {m: sorted(found) for m, found in moves.items()}


@needs_root
@needs_install
@pytest.mark.processes
def test_link_flap_rejoins_with_the_newest_parameters(tmp_path, namespaces_unchanged):
    """UAV 1's link is down while the learner publishes v2; when it returns, agent 1 gets v2 (the
    learner's transient-local packets) and flies it, and the bag holds every step.

    3 training + 1 inference episodes of 90 steps (fleet.yaml's learning_starts is 180: the learner
    publishes v2 after episode 1, v3 after episode 2). The test takes the link down itself when the sim
    logs the end of episode 0 and brings it back when the learner logs v2, so the order does not depend
    on the machine's speed (``--link-flap``'s own timing: the test above). Most of episode 1 waits the
    0.5 s move timeout for UAV 1: the link is down for longer than Fast DDS's 20 s participant lease, so
    the ground host's participants forget agent 1's and match it anew on its return."""
    out = tmp_path / "run"
    down: list[float] = []  # wall times: the link cut, and restored
    up: list[float] = []

    def flap_around_v2(proc: subprocess.Popen) -> None:
        net = _started_hosts(out, proc)
        deadline = time.monotonic() + 480
        for log, pattern, is_up, times in (("sim", r"episode 0 \[", False, down),
                                           ("learner", r"published v2\b", True, up)):
            while not _log_times(out / "logs" / f"{log}.log", pattern):
                assert proc.poll() is None, f"fleet.sh ended before {pattern!r} in {log}.log"
                assert time.monotonic() < deadline, f"no {pattern!r} in {log}.log"
                time.sleep(0.05)
            if is_up:
                times.append(time.time())  # before: nothing can reach agent 1 until the link is up
            hosts.set_link(net, 1, is_up)
            if not is_up:
                times.append(time.time())  # after: agent 1 is cut off from here on

    steps = 90
    proc = _fleet(out, "--hosts", "--training", "3", "--inference", "1", "--max-steps", str(steps),
                  "--no-analyze", "--wall-time",  # the moves' stamps: when they were made, as log times
                  move_timeout="0.5", during=flap_around_v2, timeout_s=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert not (out / "restarts").exists()  # agent 1 kept running through the flap
    _no_child_alive(out)
    summary = json.loads((out / "summary.json").read_text())
    # the bag holds every step, the timeouts counted, also the moves the sim took before the recorder
    # matched agent 1 again (missing before the moves were transient local: qmacn-analyze failed the run)
    _assert_every_step_recorded(out, summary, 4, steps, 4, training=3)
    assert summary["move_timeouts_per_uav"][1] >= 20  # UAV 1 hovered while its link was down
    published = [(t, int(m.group(1)))
                 for t, m in _log_times(out / "logs" / "learner.log", r"published v(\d+)")]
    assert [v for _, v in published] == [2, 3], published  # after episodes 1 and 2 (v1 at start)
    assert down[0] < published[0][0] < up[0]  # v2 came out while the link was down
    every = _moves(out / "bag", 4)
    moves = every[1]
    assert len(moves) == len({(e, k) for e, k, *_ in moves})  # re-sent moves were written once
    after = [mv for mv in moves if mv[3] > up[0]]
    # an answer made before v2 reached it (the observations may come first) is dropped by the sim
    # (old_parameters: UAV 1 hovers); every one it flew after rejoining is the newest version
    drops = summary["dropped_moves"]
    old = [mv for mv in after if mv[2] < 2]
    assert len(old) <= drops.get("old_parameters", 0) + drops.get("stale_step", 0), (old, drops)
    flown = [mv for mv in after if mv[2] >= 2]
    assert flown, moves[-3:]
    *_, version, stamp = flown[0]  # the first move it flew after rejoining
    newest = max(v for t, v in published if t <= stamp)
    assert version == newest == 2 and flown[0][0] == 2, (flown[0], published)
    for e, _, v, t in flown:  # then episode by episode the fleet's version (v3 from episode 3 on)
        assert v == max(x for t_pub, x in published if t_pub <= t) == (2 if e == 2 else 3), (e, v)
    others = {(e, v) for m in (0, 2, 3) for e, _, v, _ in every[m] if e >= 2}
    assert others == {(2, 2), (3, 3)}  # the versions the rest of the fleet flew
    # its log: v2 swapped in once the link was back (straight from v1: it never flew anything else)
    swaps = [(t, int(m.group(1))) for t, m in _log_times(out / "logs" / "agent_1.log",
                                                          r"using actor parameters v(\d+) \(was v\d+\)")]
    assert [v for t, v in swaps if t > up[0]] == [2, 3] and [v for t, v in swaps if t < up[0]] == [1]


@needs_root
@needs_install
@pytest.mark.processes
def test_ctrl_c_removes_the_hosts(tmp_path, namespaces_unchanged):
    out = tmp_path / "run"
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    proc = subprocess.Popen(["bash", str(FLEET), "--out", str(out), "--hosts", "--training", "50",
                             "--agents-per-process", "1"],  # a host per UAV, as the count below expects
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            start_new_session=True, preexec_fn=interruptible)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # the sim is running
            log = out / "logs" / "sim.log"
            if log.exists() and "every peer is up" in log.read_text(errors="replace"):
                break
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        text, _ = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, text[-3000:]
    assert "removed 6 namespaces" in text
    _no_child_alive(out)
