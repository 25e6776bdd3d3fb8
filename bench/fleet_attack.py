"""The fleet under a keyless flood of junk moves (#26 item 4): steps/s and move timeouts, beside a clean run.

Rows, each its own set of processes on its own ROS_DOMAIN_ID (LOCALHOST discovery), the same seeded
inference episodes with authentication on and the recorder writing a bag (the sim waits for it, as in
``scripts/fleet.sh``): ``clean`` (no attacker), then ``flood R`` for R = 5 000, 20 000 and ``unlimited``
junk moves/s on UAV 0's move topic from ``python -m qmacn_ros.nodes.attacker flood`` (always this tree's
attacker), started before the sim and niced (``--nice``, default 19: the issue's "niced keyless flood").
Each junk move claims the open step with this run's stamp and a random tag (the sim computes an HMAC to
reject one that arrives before UAV 0's genuine move of that step, and refuses the others by their key).
Per row: steps/s and its ratio to the clean row, move timeouts, the junk sent and the rate reached, what
the sim counted as dropped (its summary's ``dropped_moves``), whether ``qmacn-analyze`` found every step
in the bag (exit 0), and the genuine moves in the bag (``moves``: one per (episode, step, UAV) that
verifies under its UAV's key; a flood row that lost none from the bag has the clean row's number
wherever no move timed out). A row whose sim has no result after ``--row-timeout``
seconds is stopped and reported ``stalled``, with the steps it reached (UAV 1's observations in its bag) and
the junk it had rejected (its log's count).

The fleet nodes run as ``python -m qmacn_ros.nodes.<node>_node`` with ``--code DIR`` (default: this tree;
e.g. ``git archive HEAD qmacn_ros config | tar -x -C DIR`` to measure a commit, not a working tree others
edit) first on ``PYTHONPATH``; ``--before DIR`` runs every row again with another tree, interleaved, as rows
marked ``(before)``. Rows are repeated ``--repeat`` times, interleaved; medians reported.
Prints a table, writes bench/results/fleet_attack.json.
``--executor`` runs the sim on the other executor (default: config/fleet.yaml's, the EventsExecutor).
Usage: python bench/fleet_attack.py [--episodes 2] [--steps 60] [--repeat 1] [--row-timeout 120]
       [--floods clean,5000,20000,unlimited] [--code DIR] [--before DIR] [--executor KIND] [--work DIR]
(after ``source scripts/env.sh``)
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fleet_rate import _stop  # SIGINT to each process group, SIGKILL what is left after 10 s

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "fleet_attack.json"
N_AGENTS = 4
FLOODS = ("clean", "5000", "20000", "unlimited")
BEFORE = " (before)"


def _env(domain: int, code: Path) -> dict[str, str]:
    path = os.pathsep.join([str(code), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1", PYTHONPATH=path)
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def _spawn(cmd: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    """``cmd`` in its own process group, run from ``log``'s folder (``python -m`` puts the working folder
    first on ``sys.path``: not this tree's, so ``PYTHONPATH`` decides which ``qmacn_ros`` runs)."""
    with open(log, "w") as out:
        return subprocess.Popen(cmd, env=env, start_new_session=True, stdout=out, stderr=subprocess.STDOUT,
                                cwd=log.parent)


def _node(role: str) -> list[str]:
    return [sys.executable, "-m", f"qmacn_ros.nodes.{role}_node"]


def _bag_complete(bag: Path, keys: Path, out: Path) -> bool:
    """qmacn-analyze's verdict (exit 0: every step recorded, every episode matches its live metrics)."""
    from qmacn_ros.bag.analyze import analyze
    from qmacn_ros.interface.metrics_auth import MetricsCheck

    status, _ = analyze(bag, out, why_not=MetricsCheck.from_folder(keys).why_not)
    return status == 0


def run_row(flood: str, code: Path, domain: int, tmp: Path, episodes: int, steps: int, nice: int,
            row_timeout_s: float, executor: str = "") -> dict:
    """One fleet run (sim, 4 agents, recorder) under ``flood`` ('clean' or a rate for the attacker); a sim
    without a result after ``row_timeout_s`` is stopped and reported ``stalled``."""
    from qmacn_ros.fleet.key_files import make_keys, new_run

    keys, run = tmp / "keys", tmp / f"run_{domain}_{time.monotonic_ns()}"
    run.mkdir()
    if not keys.is_dir():
        make_keys(keys, N_AGENTS)
    new_run(keys)
    env = _env(domain, code)
    params = ["--ros-args", "--params-file", str(code / "config" / "fleet.yaml"), "-p", "seed:=3",
              "-p", "authenticate:=true", "-p", f"key_dir:={keys}"]
    procs = [_spawn([*_node("agent"), *params, "-r", f"__ns:=/fleet/uav_{m}", "-p", f"uav_id:={m}"], env,
                    run / f"agent_{m}.log") for m in range(N_AGENTS)]
    procs.append(_spawn([*_node("recorder"), *params, "-p", f"bag_path:={run / 'bag'}", "-p",
                         f"n_uavs:={N_AGENTS}"], env, run / "recorder.log"))
    attacker = None
    if flood != "clean":  # this tree's attacker, whatever --code runs
        attacker = _spawn(["nice", "-n", str(nice), sys.executable, "-m", "qmacn_ros.nodes.attacker",
                           "--out", str(run / "attacker.json"), "flood", "--uav", "0", "--rate", flood],
                          _env(domain, ROOT), run / "attacker.log")
    summary, sim_log = run / "summary.json", run / "sim.log"
    sim = _spawn([*_node("sim"), *params, "-p", "training_episodes:=0",
                  "-p", f"inference_episodes:={episodes}", "-p", f"max_steps_per_episode:={steps}",
                  "-p", f"summary_path:={summary}", "-p", "wait_for_recorder:=true",
                  "-p", "wait_for_learner:=false",
                  *(["-p", f"executor:={executor}"] if executor else [])], env, sim_log)
    stalled = False
    try:
        sim.wait(timeout=row_timeout_s)
    except subprocess.TimeoutExpired:
        stalled = True  # reported with the steps it reached (the bag's observations)
    finally:
        _stop([attacker] if attacker is not None else [])  # the flood ends first
        _stop([sim, *procs])
    report = run / "attacker.json"
    sent = json.loads(report.read_text()) if report.exists() else {}
    junk = {"junk_sent": sent.get("sent", 0), "junk_rate": sent.get("rate", 0.0)}
    if stalled:
        return {"stalled": True, "steps": _steps_recorded(run / "bag"), "rejected": _rejected_logged(sim_log),
                **junk}
    if sim.returncode != 0 or not summary.exists():
        raise RuntimeError(f"sim failed ({sim.returncode}): {sim_log.read_text()[-1500:]}")
    s = json.loads(summary.read_text())
    return {"stalled": False, "steps": s["steps"], "steps_per_s": s["steps_per_s"],
            "latency_p50_ms": s["latency_p50_ms"], "latency_p99_ms": s["latency_p99_ms"],
            "move_timeouts": s["move_timeouts"], "dropped": sum(s.get("dropped_moves", {}).values()),
            "dropped_by_reason": s.get("dropped_moves", {}), **junk,
            "bag_complete": _bag_complete(run / "bag", keys, run / "analysis"),
            "genuine_moves_in_bag": _genuine_moves(run / "bag", keys),
            "per_episode": s["per_episode"]}


def _genuine_moves(bag: Path, keys: Path) -> int:
    """The moves in the bag that verify under their UAV's key (this run), one per (episode, step, UAV): what
    the agents sent and the recorder kept, junk left out (the bag holds every junk move it received)."""
    from rclpy.serialization import deserialize_message

    from qmacn_ros.bag.reader import read_bag
    from qmacn_ros.fleet.auth import sim_auth
    from qmacn_ros.interface.cdr import header_episode_step
    from qmacn_ros.interface.topics import MOVE
    from qmacn_ros.nodes.common import message_class

    guard, cls, found = sim_auth(True, str(keys), N_AGENTS), message_class(MOVE.msgtype), set()
    for message in read_bag(bag, topics=[MOVE.name(m) for m in range(N_AGENTS)]).messages:
        try:
            key = (message.topic, *header_episode_step(message.data))
        except ValueError:
            continue
        if key not in found and guard.accept_move(deserialize_message(message.data, cls)) is not None:
            found.add(key)
    return len(found)


def _rejected_logged(sim_log: Path) -> int:
    """The most rejections the sim's rate-limited log lines counted ("(N so far)"): a stalled sim writes no
    summary."""
    return max((int(n) for n in re.findall(r"\((\d+) so far\)", sim_log.read_text())), default=0)


def _steps_recorded(bag: Path) -> int:
    """The steps a stalled run opened: UAV 1's observations in its bag (UAV 0's topic is flooded)."""
    from qmacn_ros.bag.reader import read_bag

    return len(read_bag(bag, topics=["/fleet/uav_1/observation"]).messages)


def _median(results: list[dict]) -> dict:
    """Medians over the repeats that finished; a row is ``stalled`` if any repeat was (its steps reached)."""
    done = [r for r in results if not r["stalled"]]
    out: dict = {"repeats_done": len(done), "stalled_repeats": len(results) - len(done),
                 "steps_reached_when_stalled": [r["steps"] for r in results if r["stalled"]],
                 "rejected_when_stalled": [r["rejected"] for r in results if r["stalled"]],
                 "junk_rate": float(np.median([r["junk_rate"] for r in results])),
                 "junk_sent": int(np.sum([r["junk_sent"] for r in results])), "same_results_as_clean": None}
    if done:
        out.update({k: float(np.median([r[k] for r in done])) for k in
                    ("steps_per_s", "latency_p50_ms", "latency_p99_ms")})
        out.update({k: int(np.sum([r[k] for r in done])) for k in ("move_timeouts", "dropped",
                                                                   "genuine_moves_in_bag")})
        out.update(steps=done[0]["steps"], bag_complete=all(r["bag_complete"] for r in done),
                   steps_per_s_each_repeat=[r["steps_per_s"] for r in done],
                   dropped_by_reason_each_repeat=[r["dropped_by_reason"] for r in done])
    return out


def _line(name: str, r: dict, ratio: float, row_timeout_s: float) -> str:
    if not r["repeats_done"]:
        return (f"{name:<24} {r['junk_rate']:>9.0f}  stalled: no result in {row_timeout_s:.0f} s "
                f"(steps reached {r['steps_reached_when_stalled']}, junk rejected "
                f"{r['rejected_when_stalled']})")
    return (f"{name:<24} {r['junk_rate']:>9.0f} {r['steps_per_s']:>8.1f} {ratio:>7.0%} "
            f"{r['latency_p99_ms']:>8.1f} {r['move_timeouts']:>8} {r['dropped']:>9} "
            f"{'ok' if r['bag_complete'] else 'GAPS':>4} {r['genuine_moves_in_bag']:>6} "
            f"{r['same_results_as_clean']!s:>5}"
            + (f"  ({r['stalled_repeats']} repeats stalled)" if r["stalled_repeats"] else ""))


def report(runs: dict, rows: list, args: argparse.Namespace, trees: dict, load_start: tuple,
           final: bool) -> None:
    """Write bench/results/fleet_attack.json from the rows run so far; ``final``: print the table too."""
    result = {"n_agents": N_AGENTS, "episodes": args.episodes, "steps_per_episode": args.steps,
              "repeat": args.repeat, "attacker_nice": args.nice, "row_timeout_s": args.row_timeout,
              "sim_executor": args.executor or "config/fleet.yaml's",
              "code": str(trees[""]), "code_label": args.label,
              "before": str(trees.get(BEFORE)) if args.before else None, "before_label": args.before_label,
              "complete": final, "load_average_start_end": [load_start, os.getloadavg()], "rows": []}
    header = ("row", "junk/s", "steps/s", "vs clean", "p99 ms", "timeouts", "dropped", "bag", "moves",
              "same")
    lines = ["{:<24} {:>9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>4} {:>6} {:>5}".format(*header)]
    for flood, mark in rows:
        if not runs[(flood, mark)]:
            continue
        r = _median(runs[(flood, mark)])
        clean = _median(runs[("clean", mark)]) if runs[("clean", mark)] else None
        ratio = float("nan")
        if clean is not None and clean["repeats_done"] and r["repeats_done"]:
            ratio = r["steps_per_s"] / clean["steps_per_s"]
            first = next(x for x in runs[("clean", mark)] if not x["stalled"])
            r["same_results_as_clean"] = all(x["per_episode"] == first["per_episode"]
                                             for x in runs[(flood, mark)] if not x["stalled"])
        name = ("clean" if flood == "clean" else f"flood {flood}") + mark
        lines.append(_line(name, r, ratio, args.row_timeout))
        result["rows"].append({"name": name, "flood": flood, "ratio_to_clean": ratio, **r})
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2))
    if final:
        print("\n".join(lines))
        print(f"wrote {RESULTS.relative_to(ROOT)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=2, help="inference episodes per row (default 2)")
    parser.add_argument("--steps", type=int, default=60, help="steps per episode (default 60)")
    parser.add_argument("--repeat", type=int, default=1, help="interleaved repetitions; medians reported")
    parser.add_argument("--nice", type=int, default=19, help="the attacker's niceness (default 19)")
    parser.add_argument("--floods", default=",".join(FLOODS),
                        help=f"the rows, comma-separated (default {','.join(FLOODS)})")
    parser.add_argument("--row-timeout", type=float, default=120.0,
                        help="seconds a row's sim may take before it counts as stalled (default 120)")
    parser.add_argument("--code", type=Path, default=ROOT,
                        help="the source tree the fleet runs (default: this one)")
    parser.add_argument("--before", type=Path, default=None,
                        help="another source tree: every row again with it, interleaved")
    parser.add_argument("--label", default="", help="what --code is (e.g. its commit), kept in the JSON")
    parser.add_argument("--before-label", default="", help="what --before is, kept in the JSON")
    parser.add_argument("--executor", choices=("events", "single_threaded"), default=None,
                        help="the sim's executor (default: config/fleet.yaml's)")
    parser.add_argument("--work", type=Path, default=None,
                        help="keep every row's logs and bag here (default: a temporary folder)")
    args = parser.parse_args(argv)
    for name, value, low in (("--episodes", args.episodes, 1), ("--steps", args.steps, 5),
                             ("--repeat", args.repeat, 1), ("--row-timeout", args.row_timeout, 10)):
        if value < low:
            parser.error(f"{name} must be >= {low}, got {value}")
    if not 0 <= args.nice <= 19:
        parser.error(f"--nice must be in 0..19, got {args.nice}")
    floods = [f.strip() for f in args.floods.split(",") if f.strip()]
    if "clean" not in floods or any(f not in FLOODS for f in floods):
        parser.error(f"--floods: 'clean' and any of {', '.join(FLOODS[1:])}, got {args.floods!r}")
    trees = {"": args.code.resolve()} | ({BEFORE: args.before.resolve()} if args.before else {})
    for tree in trees.values():
        if not (tree / "qmacn_ros" / "nodes" / "sim_node.py").is_file():
            parser.error(f"{tree}: no qmacn_ros/nodes/sim_node.py there")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # run the finally blocks that stop the children
    rows = [(flood, mark) for flood in floods for mark in trees]  # before and after side by side
    runs: dict[tuple[str, str], list[dict]] = {row: [] for row in rows}
    base = random.randint(101, 230 - len(rows))
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        for rep in range(args.repeat):
            for i, (flood, mark) in enumerate(rows):
                try:
                    runs[(flood, mark)].append(run_row(flood, trees[mark], base + i, work, args.episodes,
                                                       args.steps, args.nice, args.row_timeout,
                                                       args.executor or ""))
                except RuntimeError as exc:
                    print(f"{flood}{mark} repeat {rep}: failed: {str(exc)[-600:]}", file=sys.stderr)
                report(runs, rows, args, trees, load_start, final=False)  # a kill keeps what is done
    report(runs, rows, args, trees, load_start, final=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
