"""Lockstep rate of the 4-agent fleet vs a bare rclpy echo of the same topology, in one run.

Rows (each its own set of processes on its own ROS_DOMAIN_ID, LOCALHOST discovery), each run with
one of the two rclpy executors the nodes offer (``executor`` parameter, docs/fleet.md "Executors"):
``single_threaded`` (rclpy's Python executor, what ``rclpy.spin`` uses) or ``events``
(``rclpy.experimental.EventsExecutor``, the fleet's default):

* ``bare echo``: one hub process publishes a ``qmacn_msgs/Observation`` to each of 4 responder
  processes and waits for their 4 ``Move`` replies (same topics, types and QoS as the fleet; no
  environment, no QNN), then the next step. With ``single_threaded`` this is the issue's baseline
  (a bare rclpy echo); with ``events`` it is the same echo on the fleet's executor.
* ``fleet inference``: the ``sim`` and 4 ``agent`` executables (QNN actors, greedy), no learner.
* ``fleet training`` (unless ``--no-training``): the same plus the ``learner`` (epsilon-greedy,
  experiences, training after each episode, parameter swaps).
* ``sim + echo agents``: the ``sim`` answered by the bare echo's responders (no QNN): separates the
  simulator's cost from the agents'.
* ``training + recorder``: the training fleet with the ``recorder`` writing a bag (the sim waits for it
  at start and, since #12, never runs more than ``max_steps_ahead`` steps ahead of what it wrote).

``--before DIR`` runs every fleet row a second time, interleaved, with the ``qmacn_ros`` package of
another source tree (``git archive <commit> qmacn_ros config | tar -x -C DIR``), as rows marked
``(before)``: the speed before and after a change, in one run on one machine. Fleet nodes run as
``python -m qmacn_ros.nodes.<node>_node`` in their tree's folder (``-m`` puts it first on ``sys.path``),
with that tree's ``config/fleet.yaml`` and ``config/default.yaml`` (not the installed profile). A tree
whose messages differ from today's (``Experience`` before #24) brings its own: ``DIR/install/qmacn_msgs``,
built from its ``msg_defs`` (``colcon build --base-paths DIR/msg_defs --install-base DIR/install``), goes
first on its rows' ``PYTHONPATH``, ``LD_LIBRARY_PATH`` and
``AMENT_PREFIX_PATH``. Message authentication (#13) is off in every row (``-p authenticate:=false``)
except the ``+ auth`` rows, the same fleets with authentication on (keys made by
``qmacn_ros.fleet.key_files.make_keys``): their ratio to the rows without is the cost of signing and checking.

Every row is reported against both echoes: ``vs echo`` (the single_threaded bare echo, the goal's
baseline) and ``vs same`` (the echo on the row's own executor).

Steps/s = steps / wall time from the first observation to the last move; latency = from publishing a
step's observations to receiving its last move. The rows are repeated ``--repeat`` times, interleaved,
and the medians reported. Prints a table, writes bench/results/fleet_rate.json.
Usage: python bench/fleet_rate.py [--steps N] [--repeat R] [--no-training] [--before DIR]
(after ``source scripts/env.sh``)
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros"
RESULTS = ROOT / "bench" / "results" / "fleet_rate.json"
N_AGENTS = 4
STEPS_PER_EPISODE = 180  # the default profile's episode length


# ----------------------------------------------------------------------------- bare echo roles
def _executor(kind: str) -> Any:  # rclpy is imported in the roles only
    from qmacn_ros.nodes.common import make_executor

    return make_executor(kind)


def _echo_responder(uav_id: int, kind: str) -> None:
    import rclpy
    from qmacn_msgs.msg import Move, Observation

    from qmacn_ros.nodes import qos
    from qmacn_ros.nodes.common import SPIN_POLL_S

    rclpy.init()
    node = rclpy.create_node(f"echo_{uav_id}")
    pub = node.create_publisher(Move, qos.move_topic(uav_id), qos.move_qos())

    def answer(msg: Observation) -> None:
        pub.publish(Move(episode=msg.episode, step=msg.step, uav_id=uav_id, action=0))

    node.create_subscription(Observation, qos.observation_topic(uav_id), answer, qos.observation_qos())
    executor = _executor(kind)
    executor.add_node(node)
    try:
        if kind == "events":  # as nodes/common.spin_until_done: EventsExecutor.spin() busy-loops
            while rclpy.ok():
                executor.spin_once(timeout_sec=SPIN_POLL_S)
        else:
            executor.spin()  # what rclpy.spin(node) does
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


def _echo_hub(steps: int, warmup: int, out: str, kind: str) -> None:
    import rclpy
    import rclpy.executors
    from qmacn_msgs.msg import Move, Observation

    from qmacn_ros.nodes import convert, qos

    rclpy.init()
    node = rclpy.create_node("echo_hub")
    pubs = [node.create_publisher(Observation, qos.observation_topic(m), qos.observation_qos())
            for m in range(N_AGENTS)]
    got: set[int] = set()
    state = {"step": 0}

    def on_move(msg: Move) -> None:
        if msg.step == state["step"]:
            got.add(msg.uav_id)

    for m in range(N_AGENTS):
        node.create_subscription(Move, qos.move_topic(m), on_move, qos.move_qos())
    executor = _executor(kind)
    executor.add_node(node)
    while not all(p.get_subscription_count() and node.count_publishers(qos.move_topic(m))
                  for m, p in enumerate(pubs)):
        executor.spin_once(timeout_sec=0.05)
    time.sleep(1.0)
    values = np.zeros(2 + N_AGENTS + 1)
    latencies, start = [], 0.0
    for step in range(warmup + steps):
        if step == warmup:
            start = time.perf_counter()
        state["step"] = step
        got.clear()
        t0 = time.perf_counter()
        stamp = node.get_clock().now().to_msg()
        for m, p in enumerate(pubs):
            p.publish(convert.observation_msg(stamp, 0, step, m, values, True, False, 0.0))
        while len(got) < N_AGENTS:
            executor.spin_once(timeout_sec=1.0)
        if step >= warmup:
            latencies.append(time.perf_counter() - t0)
    wall = time.perf_counter() - start
    lat = np.asarray(latencies) * 1e3
    Path(out).write_text(json.dumps({"steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
                                     "latency_p50_ms": float(np.percentile(lat, 50)),
                                     "latency_p99_ms": float(np.percentile(lat, 99)), "move_timeouts": 0}))
    rclpy.try_shutdown()


# ----------------------------------------------------------------------------- runs
def _die_with_parent() -> None:
    """Child pre-exec: receive SIGTERM when the bench dies, however it dies (Linux prctl)."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _spawn(cmd: list[str], env: dict[str, str], cwd: Path | None = None) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=env, cwd=cwd, start_new_session=True, preexec_fn=_die_with_parent,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _env(domain: int) -> dict[str, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def _stop(procs: list[subprocess.Popen]) -> None:
    for sig in (signal.SIGINT, signal.SIGKILL):
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, sig)
        deadline = time.monotonic() + 10.0
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
            time.sleep(0.1)


def _responder_cmd(uav_id: int, kind: str) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--role", "responder", "--uav", str(uav_id),
            "--executor", kind]


def run_echo(steps: int, domain: int, tmp: Path, kind: str) -> dict:
    env, out = _env(domain), tmp / "echo.json"
    procs = [_spawn(_responder_cmd(m, kind), env) for m in range(N_AGENTS)]
    try:
        hub = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--role", "hub", "--steps",
                              str(steps), "--out", str(out), "--executor", kind], env=env,
                             timeout=600, capture_output=True, text=True)
        if hub.returncode != 0:
            raise RuntimeError(f"echo hub failed: {hub.stderr[-2000:]}")
    finally:
        _stop(procs)
    return json.loads(out.read_text())


def _node(role: str) -> list[str]:
    """A fleet node as a module, run in its tree's folder: ``python -m`` puts the working directory first
    on ``sys.path``, before ``PYTHONPATH``, so the folder decides which tree's code runs."""
    return [sys.executable, "-m", f"qmacn_ros.nodes.{role}_node"]


def _auth_args(auth: bool, tmp: Path) -> list[str]:
    """ROS arguments switching message authentication off, or on with a fleet's keys in ``tmp/keys``."""
    if not auth:
        return ["-p", "authenticate:=false"]
    keys = tmp / "keys"
    if not keys.is_dir():
        from qmacn_ros.fleet.key_files import make_keys

        make_keys(keys, N_AGENTS)
    return ["-p", "authenticate:=true", "-p", f"key_dir:={keys}"]


def _own_messages(env: dict[str, str], code: Path) -> list[str]:
    """``code``'s own build of qmacn_msgs (``code/install/qmacn_msgs``, a ``--before`` tree's), if it has
    one: its libraries and prefix go first in ``env``; returns its Python folder for ``PYTHONPATH``."""
    prefix = code / "install" / "qmacn_msgs"
    if code == ROOT or not prefix.is_dir():
        return []
    for var, path in (("LD_LIBRARY_PATH", prefix / "lib"), ("AMENT_PREFIX_PATH", prefix)):
        env[var] = os.pathsep.join([str(path), env.get(var, "")])
    python = f"python{sys.version_info.major}.{sys.version_info.minor}"
    return [str(prefix / "lib" / python / "site-packages")]


def run_fleet(steps: int, domain: int, tmp: Path, kind: str, training: bool,
              echo_agents: bool = False, record: bool = False, code: Path = ROOT, auth: bool = False) -> dict:
    """sim + 4 agents (+ learner) on executor ``kind``: training episodes if ``training``, else inference.

    ``echo_agents``: the bare echo's responders answer the sim instead of the agents (no QNN).
    ``record``: with the recorder. ``code``: the source tree whose ``qmacn_ros`` runs (``--before``).
    """
    env, summary = _env(domain), tmp / f"fleet_{int(training)}_{int(echo_agents)}_{int(record)}.json"
    env["PYTHONPATH"] = os.pathsep.join([str(code), *_own_messages(env, code), env.get("PYTHONPATH", "")])
    episodes = max(1, round(steps / STEPS_PER_EPISODE))
    max_steps = min(STEPS_PER_EPISODE, max(1, steps // episodes))
    params = ["--ros-args", "--params-file", str(code / "config" / "fleet.yaml"), "-p", f"executor:={kind}",
              "-p", f"profile:={code / 'config' / 'default.yaml'}", *_auth_args(auth, tmp)]  # the tree's own
    agents = [_responder_cmd(m, kind) if echo_agents else
              [*_node("agent"), *params, "-r", f"__ns:=/fleet/uav_{m}", "-p", f"uav_id:={m}"]
              for m in range(N_AGENTS)]
    procs = [_spawn(cmd, env, code) for cmd in agents]
    if training:
        procs.append(_spawn([*_node("learner"), *params, "-p", "learning_starts:=32"], env, code))
    if record:
        bag = tmp / f"bag_{domain}_{time.monotonic_ns()}"
        procs.append(_spawn([*_node("recorder"), "--ros-args", "-p", f"bag_path:={bag}",
                             "-p", f"n_uavs:={N_AGENTS}"], env, code))
    sim_args = ["-p", f"wait_for_recorder:={str(record).lower()}",
                "-p", f"training_episodes:={episodes if training else 0}",
                "-p", f"inference_episodes:={0 if training else episodes}",
                "-p", f"max_steps_per_episode:={max_steps}",
                "-p", f"summary_path:={summary}", "-p", f"wait_for_learner:={str(training).lower()}",
                "-p", "publish_markers:=true"]
    try:
        sim = subprocess.run([*_node("sim"), *params, *sim_args], env=env, cwd=code, timeout=600,
                             preexec_fn=_die_with_parent, capture_output=True,
                             text=True)
        if sim.returncode != 0 or not summary.exists():
            raise RuntimeError(f"sim failed: {sim.stderr[-2000:]}")
    finally:
        _stop(procs)
    return json.loads(summary.read_text())


def _median(results: list[dict]) -> dict:
    """Per-field medians of repeated runs (timeouts summed)."""
    keys = ("steps_per_s", "latency_p50_ms", "latency_p99_ms")
    out = {k: float(np.median([r[k] for r in results])) for k in keys}
    out.update(steps=results[0]["steps"], move_timeouts=sum(r["move_timeouts"] for r in results),
               all_steps_per_s=[r["steps_per_s"] for r in results])
    return out


ROWS = (  # (name, runner, executor); "echo" rows are the baselines
    ("bare echo", "echo", "single_threaded"),
    ("bare echo", "echo", "events"),
    ("fleet inference", "inference", "events"),
    ("fleet inference", "inference", "single_threaded"),
    ("fleet training", "training", "events"),
    ("sim + echo agents", "sim_echo", "events"),
    ("training + recorder", "recorded", "events"),
    ("fleet inference + auth", "inference_auth", "events"),
    ("fleet training + auth", "training_auth", "events"),
)
BEFORE = " (before)"


def _run_row(runner: str, kind: str, steps: int, domain: int, tmp: Path, code: Path = ROOT) -> dict:
    if runner == "echo":
        return run_echo(steps, domain, tmp, kind)
    return run_fleet(steps, domain, tmp, kind, training=runner in ("training", "recorded", "training_auth"),
                     echo_agents=runner == "sim_echo", record=runner == "recorded", code=code,
                     auth=runner.endswith("_auth"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=540, help="lockstep steps per row (default 540)")
    parser.add_argument("--no-training", action="store_true", help="skip the fleet-with-learner row")
    parser.add_argument("--repeat", type=int, default=3, help="interleaved repetitions; medians reported")
    parser.add_argument("--rows", default="", help="comma-separated row kinds to run besides the echoes "
                        "(inference, training, sim_echo, recorded, inference_auth, training_auth)")
    parser.add_argument("--fleet-executor", choices=["events", "single_threaded"], default=None,
                        help="only the fleet rows on this executor (the echoes run on both)")
    parser.add_argument("--before", type=Path, default=None,
                        help="source tree of the code before a change: its fleet rows run too, interleaved")
    parser.add_argument("--role", choices=["hub", "responder"], help=argparse.SUPPRESS)
    parser.add_argument("--uav", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--out", default="", help=argparse.SUPPRESS)
    parser.add_argument("--executor", default="single_threaded", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "responder":
        _echo_responder(args.uav, args.executor)
        return 0
    if args.role == "hub":
        _echo_hub(args.steps, 20, args.out, args.executor)
        return 0
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # run the finally blocks that stop the children
    if args.steps < 10:
        parser.error("--steps must be >= 10")
    if not (EXE / "sim").exists():
        parser.error("not set up: run scripts/setup.sh and source scripts/env.sh")
    rows = [r for r in ROWS if not (args.no_training and r[1] in ("training", "recorded", "training_auth"))]
    wanted = {k.strip() for k in args.rows.split(",") if k.strip()}
    executor = args.fleet_executor
    rows = [r for r in rows if r[1] == "echo" or ((not wanted or r[1] in wanted)
                                                  and (executor is None or r[2] == executor))]
    if args.before is not None:
        if not (args.before / "qmacn_ros" / "nodes" / "sim_node.py").is_file():
            parser.error(f"--before {args.before}: no qmacn_ros/nodes/sim_node.py there")
        rows += [(name + BEFORE, runner, kind) for name, runner, kind in rows
                 if runner != "echo" and not runner.endswith("_auth")]
    base = random.randint(101, 230 - len(rows) * min(args.repeat, 10))  # Fast DDS allows domains < 232
    runs: dict[tuple[str, str], list[dict]] = {(name, kind): [] for name, _, kind in rows}
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeat):  # interleaved: a load change on the machine hits every row alike
            for i, (name, runner, kind) in enumerate(rows):
                domain = base + len(rows) * (rep % 10) + i
                code = args.before.resolve() if name.endswith(BEFORE) else ROOT
                try:
                    runs[(name, kind)].append(_run_row(runner, kind, args.steps, domain, Path(tmp), code))
                except (RuntimeError, subprocess.TimeoutExpired) as exc:  # one bad run: say so, go on
                    print(f"{name} ({kind}) repeat {rep}: failed: {str(exc)[-300:]}", file=sys.stderr)
    runs = {key: rs for key, rs in runs.items() if rs}
    medians = {key: _median(rs) for key, rs in runs.items()}
    baseline = medians[("bare echo", "single_threaded")]["steps_per_s"]
    header = ("row", "executor", "steps", "steps/s", "p50 ms", "p99 ms", "vs echo", "vs same", "timeouts")
    print("{:<28} {:<16} {:>6} {:>8} {:>7} {:>7} {:>8} {:>8} {:>8}".format(*header))
    result = {"n_agents": N_AGENTS, "repeat": args.repeat, "baseline": "bare echo, single_threaded",
              "before": str(args.before) if args.before else None,
              "load_average_start_end": [load_start, os.getloadavg()], "rows": []}
    for (name, kind), r in medians.items():
        ratio = r["steps_per_s"] / baseline
        same = r["steps_per_s"] / medians[("bare echo", kind)]["steps_per_s"]
        print(f"{name:<28} {kind:<16} {r['steps']:>6} {r['steps_per_s']:>8.1f} {r['latency_p50_ms']:>7.2f} "
              f"{r['latency_p99_ms']:>7.2f} {ratio:>7.0%} {same:>8.0%} {r['move_timeouts']:>8}")
        result["rows"].append({"name": name, "executor": kind, "steps": r["steps"],
                               "steps_per_s": r["steps_per_s"], "latency_p50_ms": r["latency_p50_ms"],
                               "latency_p99_ms": r["latency_p99_ms"], "ratio_to_echo": ratio,
                               "ratio_to_same_executor_echo": same, "move_timeouts": r["move_timeouts"],
                               "steps_per_s_each_repeat": r["all_steps_per_s"]})
    fleet = medians.get(("fleet inference", "events"), {}).get("steps_per_s")
    same_echo = medians[("bare echo", "events")]["steps_per_s"]
    for label, echo in (("the bare rclpy echo (single_threaded)", baseline),
                        ("the echo on the same executor (events)", same_echo)):
        if fleet is not None:
            verdict = "met" if fleet >= 0.8 * echo else "NOT met"
            print(f"goal: fleet inference (events) >= 80% of {label}: {verdict} ({fleet / echo:.0%})")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2))
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
