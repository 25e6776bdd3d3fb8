"""The fleet as separate hosts on one machine: network namespaces, veth pairs, a bridge (no rclpy).

``scripts/fleet.sh --hosts`` calls this module's command line (``python -m qmacn_ros.tools.hosts``):

* ``up``: one namespace per host, a ground host (sim, learner, recorder) and one per UAV (its agent),
  or with ``--agents-per-process K`` one per group of K UAVs (their agent process, ``uavs<a>-<b>``),
  plus a switch namespace holding the bridge ``br0``. Each host's ``eth0`` is one end of a veth pair
  whose other end is a port of the bridge. Nothing is created in the caller's namespace: no interface,
  no address, no route there changes. Addresses come from the benchmarking range 198.18.0.0/15
  (``198.18.0.1`` ground, ``198.18.0.<11+g>`` UAV host g, /24); a host's only routes are its /24 and the
  multicast range on ``eth0``, so nothing can leave the namespaces (there is nowhere to go).
* ``prefix``: the command prefix that runs a fleet process in its host (``ip netns exec NS env ...``),
  with the discovery settings of the chosen mode and Fast DDS on UDPv4 only (its shared-memory
  transport would otherwise carry the data between processes of one machine past the veth links):

  - ``subnet``: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast discovery over the bridge);
  - ``static``: ``ROS_STATIC_PEERS`` = every host's address, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
    and multicast dropped by nftables in every host: discovery by unicast only, as on a radio network
    without multicast.
* ``repair``: ``fast`` (the default) gives every process a Fast DDS profile
  (``FASTRTPS_DEFAULT_PROFILES_FILE``) in which reliable writers send heartbeats every 5 ms and answer
  NACKs at once, and participants announce themselves every 0.5 s: a lost datagram is repaired within tens
  of milliseconds instead of Fast DDS's default 3 s heartbeat period, which at 10 % loss turned a third of
  the steps into move timeouts (measured: docs/fleet.md "Hosts"). ``default`` keeps Fast DDS's timing.
* ``loss``: nftables in each UAV host drops that share of its UDP datagrams, in and out (``numgen random``;
  the kernel here has no ``netem``). nftables is installed with apt when missing and the user is root.
* ``flap``: takes UAV m's link down (its bridge port) between two times and back up.
* ``down``: deletes every namespace of the run (with them their veths, bridge and nftables tables).

Everything needs root; without it the command says so and exits 2.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from qmacn_ros.fleet.groups import agent_groups, uav_of_host

PREFIX = "qmacn"
SUBNET = "198.18.0"  # inside 198.18.0.0/15 (RFC 2544 benchmarking); /24 per run, runs are isolated
GROUND_ADDRESS = f"{SUBNET}.1"
MULTICAST = "224.0.0.0/4"
FAULT_TABLE = "qmacn_fault"
DISCOVERY_MODES = ("subnet", "static")
REPAIR_MODES = ("fast", "default")
FAST_REPAIR_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="qmacn_fast_repair_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>5000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="qmacn_fast_repair_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
    <participant profile_name="qmacn_fast_repair_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


class HostsError(RuntimeError):
    """A namespace command failed (the message names it and its output)."""


@dataclass(frozen=True)
class Host:
    name: str          # "ground", "uav<m>" or (K UAVs per host) "uavs<first>-<last>"
    netns: str         # qmacn-<run>-<name>
    address: str
    port: str          # its bridge port in the switch namespace


@dataclass(frozen=True)
class Network:
    run: str
    switch: str        # the namespace holding the bridge
    hosts: tuple[Host, ...]
    discovery: str = "subnet"
    loss_pct: float = 0.0
    repair: str = "fast"
    dds_profile: str = ""  # the fast-repair profile's path ("" with repair "default")
    group_size: int = 1    # UAVs per host (fleet.sh --agents-per-process K: a host per agent process)

    @property
    def ground(self) -> Host:
        return self.hosts[0]

    def uav(self, m: int) -> Host:
        """The host of UAV m (its group's, K > 1)."""
        return self.hosts[1 + int(m) // self.group_size]

    def host_of(self, process: str) -> Host:
        """The host a fleet process runs on: ``agent_<m>`` / ``agents_<a>-<b>`` on its UAVs', the rest on
        the ground host."""
        if process.startswith(("agent_", "agents_")):
            return self.uav(uav_of_host(process))
        return self.ground

    @property
    def namespaces(self) -> list[str]:
        return [self.switch] + [h.netns for h in self.hosts]

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)

    @classmethod
    def from_json(cls, text: str) -> Network:
        d = json.loads(text)
        return cls(d["run"], d["switch"], tuple(Host(**h) for h in d["hosts"]), d.get("discovery", "subnet"),
                   float(d.get("loss_pct", 0.0)), d.get("repair", "fast"), d.get("dds_profile", ""),
                   int(d.get("group_size", 1)))


def plan(run: str, n_uavs: int, discovery: str = "subnet", loss_pct: float = 0.0, repair: str = "fast",
         profile_dir: str | os.PathLike = "", group_size: int = 1) -> Network:
    """Names and addresses of a run's hosts (nothing is created; the DDS profile goes into profile_dir):
    a host per UAV, or per group of ``group_size`` UAVs (one agent process each)."""
    if not run or not all(c.isalnum() for c in run) or len(run) > 20:
        raise ValueError(f"run id must be 1-20 letters or digits, got {run!r}")
    if not 1 <= n_uavs <= 200:
        raise ValueError(f"1..200 UAV hosts, got {n_uavs}")
    if discovery not in DISCOVERY_MODES:
        raise ValueError(f"discovery must be one of {DISCOVERY_MODES}, got {discovery!r}")
    if not 0.0 <= loss_pct < 100.0:
        raise ValueError(f"loss must be in [0, 100) %, got {loss_pct}")
    if repair not in REPAIR_MODES:
        raise ValueError(f"repair must be one of {REPAIR_MODES}, got {repair!r}")
    profile = str(Path(profile_dir or ".").resolve() / f"{PREFIX}-{run}-dds.xml") if repair == "fast" else ""
    base = f"{PREFIX}-{run}"
    hosts = [Host("ground", f"{base}-ground", GROUND_ADDRESS, "p-ground")]
    for g, group in enumerate(agent_groups(n_uavs, group_size)):
        name = f"uav{group[0]}" if group_size == 1 else f"uavs{group[0]}-{group[-1]}"
        hosts.append(Host(name, f"{base}-{name}", f"{SUBNET}.{11 + g}", f"p-{name}"))
    return Network(run, f"{base}-net", tuple(hosts), discovery, float(loss_pct), repair, profile, group_size)


# ---------------------------------------------------------------------------- commands


def _run(*cmd: str, stdin: str | None = None) -> str:
    proc = subprocess.run(list(cmd), input=stdin, capture_output=True, text=True)
    if proc.returncode != 0:
        detail = proc.stderr.strip() or proc.stdout
        raise HostsError(f"`{' '.join(cmd)}` failed ({proc.returncode}): {detail}")
    return proc.stdout


def require_root() -> None:
    if os.geteuid() != 0:
        raise PermissionError("the fleet's hosts are network namespaces: this needs root (run as root or "
                              "with sudo; the one-host mode needs nothing)")


def list_namespaces() -> list[str]:
    """``ip netns list`` names."""
    out = _run("ip", "netns", "list")
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def ensure_nft(say=print) -> str:
    """The nft command; installs Debian's nftables with apt when it is missing and we are root."""
    nft = shutil.which("nft")
    if nft:
        return nft
    require_root()
    say("nftables is missing: installing it (apt-get install -y nftables)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    cmd = ["apt-get", "install", "-y", "-q", "nftables"]
    if subprocess.run(cmd, env=env, capture_output=True).returncode != 0:
        subprocess.run(["apt-get", "update", "-q"], env=env, capture_output=True)
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise HostsError(f"apt-get install nftables failed: {proc.stderr.strip()[-500:]}")
    nft = shutil.which("nft") or "/usr/sbin/nft"
    say(f"nftables installed ({nft})")
    return nft


def fault_rules(loss_pct: float, block_multicast: bool) -> str:
    """The nftables table of one host: UDP loss both ways (not on loopback), multicast blocked."""
    rules = []
    if block_multicast:
        rules.append(f"ip daddr {MULTICAST} drop")
    if loss_pct > 0:
        # numgen random mod 100 < p: drops p % of the matching datagrams (integer percent)
        rules.append(f"meta l4proto udp numgen random mod 100 < {round(loss_pct)} drop")
    chains = []
    for chain, hook, lo in (("input", "input", "iifname"), ("output", "output", "oifname")):
        body = "".join(f"        {lo} != \"lo\" {r}\n" for r in rules)
        chains.append(f"    chain {chain} {{\n        type filter hook {hook} priority 0; policy accept;\n"
                      f"{body}    }}\n")
    return f"table inet {FAULT_TABLE} {{\n{''.join(chains)}}}\n"


def set_faults(host: Host, loss_pct: float, block_multicast: bool) -> None:
    """Replace ``host``'s fault table (loss and multicast blocking); nothing when neither is wanted."""
    nft = ensure_nft()
    subprocess.run(["ip", "netns", "exec", host.netns, nft, "delete", "table", "inet", FAULT_TABLE],
                   capture_output=True)
    if loss_pct > 0 or block_multicast:
        _run("ip", "netns", "exec", host.netns, nft, "-f", "-", stdin=fault_rules(loss_pct, block_multicast))


def up(net: Network, say=print) -> None:
    """Create the run's namespaces, bridge, links, addresses and faults; on any failure remove them again."""
    require_root()
    existing = set(list_namespaces())
    clash = [ns for ns in net.namespaces if ns in existing]
    if clash:
        raise HostsError(f"namespaces already exist: {', '.join(clash)} (another run with this id?)")
    if net.loss_pct > 0 or net.discovery == "static":
        ensure_nft(say)
    if net.dds_profile:
        Path(net.dds_profile).write_text(FAST_REPAIR_PROFILE)
    try:
        sw = net.switch
        _run("ip", "netns", "add", sw)
        _run("ip", "-n", sw, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0")
        _run("ip", "-n", sw, "link", "set", "br0", "up")
        for h in net.hosts:
            _run("ip", "netns", "add", h.netns)
            _run("ip", "-n", sw, "link", "add", h.port, "type", "veth", "peer", "name", "eth0",
                 "netns", h.netns)
            _run("ip", "-n", sw, "link", "set", h.port, "master", "br0", "up")
            _run("ip", "-n", h.netns, "link", "set", "lo", "up")
            _run("ip", "-n", h.netns, "addr", "add", f"{h.address}/24", "dev", "eth0")
            _run("ip", "-n", h.netns, "link", "set", "eth0", "up")
            _run("ip", "-n", h.netns, "route", "add", MULTICAST, "dev", "eth0")
            is_uav = h.name != "ground"
            set_faults(h, net.loss_pct if is_uav else 0.0, net.discovery == "static")
    except BaseException:
        down(net)
        raise
    say(f"hosts up: ground {net.ground.address} ({net.ground.netns}), {len(net.hosts) - 1} UAV hosts "
        f"{net.hosts[1].address}..{net.hosts[-1].address}, bridge in {net.switch}, discovery "
        f"{net.discovery}, loss {net.loss_pct:g} % per UAV host, {net.repair} repair")


def down(net: Network) -> list[str]:
    """Delete every namespace of the run that exists (their links, bridge and tables go with them)."""
    return down_run(net.run)


def down_run(run: str) -> list[str]:
    prefix = f"{PREFIX}-{run}-"
    removed = []
    for ns in list_namespaces():
        if ns.startswith(prefix):
            subprocess.run(["ip", "netns", "delete", ns], capture_output=True)
            removed.append(ns)
    return removed


def set_link(net: Network, m: int, is_up: bool) -> None:
    """UAV m's link: its bridge port down (no carrier on its eth0) or up."""
    _run("ip", "-n", net.switch, "link", "set", net.uav(m).port, "up" if is_up else "down")


def process_env(net: Network) -> dict[str, str]:
    """The variables a fleet process gets in its host (``prefix`` sets them; ROS_DOMAIN_ID is inherited)."""
    env = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    if net.dds_profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = net.dds_profile
    if net.discovery == "static":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env["ROS_STATIC_PEERS"] = ";".join(h.address for h in net.hosts)
    else:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return env


def prefix(net: Network, process: str) -> list[str]:
    """The argv prefix that runs ``process`` (``sim``, ``agent_<m>``, ...) in its host."""
    host = net.host_of(process)
    env = process_env(net)
    unset = ["-u", "ROS_LOCALHOST_ONLY"] + ([] if "ROS_STATIC_PEERS" in env else ["-u", "ROS_STATIC_PEERS"])
    return ["ip", "netns", "exec", host.netns, "env", *unset, *(f"{k}={v}" for k, v in env.items())]


def parse_flap(spec: str, n_uavs: int) -> tuple[int, float, float]:
    """``M:T1-T2`` -> (m, t1, t2), seconds; raises ValueError naming what is wrong."""
    try:
        m_text, times = spec.split(":", 1)
        t1_text, t2_text = times.split("-", 1)
        m, t1, t2 = int(m_text), float(t1_text), float(t2_text)
    except ValueError:
        raise ValueError(f"--link-flap wants M:T1-T2 (UAV, seconds from the start), got {spec!r}") from None
    if not 0 <= m < n_uavs:
        raise ValueError(f"--link-flap UAV must be in 0..{n_uavs - 1}, got {m}")
    if not 0 <= t1 < t2:
        raise ValueError(f"--link-flap needs 0 <= T1 < T2, got {t1:g}-{t2:g}")
    return m, t1, t2


def wait_for_pattern(path: Path, pattern: str, poll_s: float = 0.1) -> None:
    while True:
        try:
            if pattern in path.read_text(errors="replace"):
                return
        except FileNotFoundError:
            pass
        time.sleep(poll_s)


def flap(net: Network, m: int, t1: float, t2: float, say=print, sleep=time.sleep,
         clock=time.monotonic) -> None:
    """Take UAV m's link down at t1 and up at t2 (seconds from now); always up again when interrupted."""
    start = clock()
    down_now = False

    def restore(*_args) -> None:
        if down_now:
            set_link(net, m, True)
        raise SystemExit(0)

    signal.signal(signal.SIGTERM, restore)
    signal.signal(signal.SIGINT, restore)
    sleep(max(0.0, t1 - (clock() - start)))
    set_link(net, m, False)
    down_now = True
    say(f"UAV {m}: link down at {clock() - start:.2f} s")
    sleep(max(0.0, t2 - (clock() - start)))
    set_link(net, m, True)
    down_now = False
    say(f"UAV {m}: link up at {clock() - start:.2f} s")


# ---------------------------------------------------------------------------- command line


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m qmacn_ros.tools.hosts",
                                     description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_up = sub.add_parser("up", help="create a run's hosts")
    p_up.add_argument("--run", required=True)
    p_up.add_argument("--uavs", type=int, required=True)
    p_up.add_argument("--agents-per-process", type=int, default=1, help="UAVs per host (K)")
    p_up.add_argument("--discovery", choices=DISCOVERY_MODES, default="subnet")
    p_up.add_argument("--repair", choices=REPAIR_MODES, default="fast")
    p_up.add_argument("--loss", type=float, default=0.0,
                      help="percent of each UAV host's UDP datagrams dropped")
    p_up.add_argument("--state", required=True,
                      help="JSON file describing the hosts (for the other commands)")
    p_down = sub.add_parser("down", help="remove a run's hosts")
    p_down.add_argument("--state")
    p_down.add_argument("--run")
    p_prefix = sub.add_parser("prefix", help="print the command prefix of a process, one word a line")
    p_prefix.add_argument("--state", required=True)
    p_prefix.add_argument("--process", required=True)
    p_flap = sub.add_parser("flap", help="take a UAV's link down and up, then wait until stopped")
    p_flap.add_argument("--state", required=True)
    p_flap.add_argument("--spec", required=True, help="M:T1-T2")
    p_flap.add_argument("--after-log", help="start the clock when this file contains --pattern")
    p_flap.add_argument("--pattern", default="")
    args = parser.parse_args(None if argv is None else list(argv))

    def say(line: str) -> None:
        print(f"[hosts] {line}", flush=True)

    try:
        if args.cmd == "prefix":  # no root needed to print it
            print("\n".join(prefix(Network.from_json(Path(args.state).read_text()), args.process)))
            return 0
        require_root()
        if args.cmd == "up":
            net = plan(args.run, args.uavs, args.discovery, args.loss, args.repair, Path(args.state).parent,
                       args.agents_per_process)
            Path(args.state).write_text(net.to_json())
            up(net, say)
        elif args.cmd == "down":
            run = args.run or (Network.from_json(Path(args.state).read_text()).run if args.state else None)
            if not run:
                parser.error("down needs --state or --run")
            removed = down_run(run)
            say(f"removed {len(removed)} namespaces" + (f" ({', '.join(removed)})" if removed else ""))
        elif args.cmd == "flap":
            net = Network.from_json(Path(args.state).read_text())
            m, t1, t2 = parse_flap(args.spec, (len(net.hosts) - 1) * net.group_size)
            if args.after_log:
                wait_for_pattern(Path(args.after_log), args.pattern)
                say(f"clock started ({args.pattern!r} seen)")
            flap(net, m, t1, t2, say)
            signal.pause()  # stay until stopped, like the fleet's other processes
    except PermissionError as exc:
        print(f"[hosts] error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, HostsError, FileNotFoundError) as exc:
        print(f"[hosts] error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
