"""Fleet scale (#27 item 3): `scripts/fleet.sh` fleets of M = 4, 8, 16, 32, 64 UAVs, N scaled with M.

Each row is one `fleet.sh` run (its own ROS domain, the default K = ceil(M / cores) agents per process,
authentication on, recorder and analysis on, an untrained policy): ``inference`` rows fly one inference
episode of ``--steps`` steps, the ``training`` row (``--training-uavs``) one training episode (learner,
experiences, replay buffer) and one inference episode. The profiles are the shipped ones grown with the
fleet (docs/environment.md "Scale profiles": side 3 km x sqrt(M / 4), 6.25 users per UAV): M = 4 the
default, 8/16/32 config/scale<M>.yaml, 64 scale32.yaml with 64 UAVs, 400 users on a 12 km map (written to
the run folder).

Per row: steps/s, step latency p50/p99 (the sim's summary: from the first step to the last), total RSS
of every fleet process (sim, agent processes, learner, recorder and their children; sampled every
``--sample-s``: the peak and the value at the end of the run), CPU of those processes over the run's
window (from the sim's summary: the last ``wall_s`` before its final drain), per UAV and step and per UAV
as cores, whether the bag is complete and matches the live metrics (fleet.sh's exit status 0), and for
every row the replay buffer's full size from the profile (learning/replay_memory.py) and the size the
run's learner holds (``capacity_for_run``: at most what its training episodes fill), beside the
learner's RSS. Prints a table, writes bench/results/fleet_scale.json (rows merged by (M, mode) into an
existing file unless --fresh) and fleet_scale.png.

Usage (after ``source scripts/env.sh``): python bench/fleet_scale.py [--sizes 4 8 16 32 64]
[--steps 150] [--training-uavs 8] [--no-training] [--fresh]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from qmacn_ros.interface.profile import load_config  # noqa: E402
from qmacn_ros.interface.scale import scaled, write_profile  # noqa: E402
from qmacn_ros.learning.replay_memory import buffer_bytes, capacity_for_run  # noqa: E402

RESULTS = ROOT / "bench" / "results" / "fleet_scale.json"
PLOT = RESULTS.with_suffix(".png")
SCRIPT = ROOT / "scripts" / "fleet.sh"
GIB = 1024 ** 3
PAGE = os.sysconf("SC_PAGE_SIZE")
TICK = os.sysconf("SC_CLK_TCK")
GOALS = {"steps_per_s_at_32": 50.0, "rss_gib_at_64": 4.0}


def profile_for(m: int, out: Path) -> Path:
    """The profile of an M-UAV row (module docstring)."""
    shipped = {4: ROOT / "config" / "default.yaml", 8: ROOT / "config" / "scale8.yaml",
               16: ROOT / "config" / "scale16.yaml", 32: ROOT / "config" / "scale32.yaml"}
    if m in shipped:
        return shipped[m]
    project = scaled(load_config(shipped[32]), m, round(6.25 * m))
    side = round(3000.0 * math.sqrt(m / 4))
    world = dataclasses.replace(project.env.world, width_m=float(side), height_m=float(side))
    project = dataclasses.replace(project, env=dataclasses.replace(project.env, world=world))
    return write_profile(project, out / f"scale{m}.yaml")


# ----------------------------------------------------------------------------- /proc sampling
def _children_map() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            kids.setdefault(ppid, []).append(int(entry))
    return kids


def _rss_cpu(pid: int) -> tuple[int, float] | None:
    try:
        rss = int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError, ValueError):
        return None
    return rss, (int(fields[11]) + int(fields[12])) / TICK  # utime, stime


class Sampler(threading.Thread):
    """Every ``period`` s: the summed RSS and CPU of the fleet's processes (OUT/pids and descendants)."""

    def __init__(self, out: Path, period: float) -> None:
        super().__init__(daemon=True)
        self.out, self.period = out, period
        self.samples: list[tuple[float, int, float]] = []  # (wall time, total RSS, total CPU s)
        self.cpu: dict[int, float] = {}  # last CPU seen per pid (a process that exits keeps its share)
        self.rss_by_name: dict[str, int] = {}
        self.stop = threading.Event()

    def _roots(self) -> dict[int, str]:
        try:
            lines = (self.out / "pids").read_text().splitlines()
        except OSError:
            return {}
        return {int(line.split()[1]): line.split()[0] for line in lines if len(line.split()) == 2}

    def run(self) -> None:
        while not self.stop.is_set():
            roots, kids = self._roots(), _children_map()
            total = 0
            for root, name in roots.items():
                todo, rss = [root], 0
                while todo:
                    pid = todo.pop()
                    todo.extend(kids.get(pid, []))
                    got = _rss_cpu(pid)
                    if got is not None:
                        rss += got[0]
                        self.cpu[pid] = got[1]
                total += rss
                if rss:
                    self.rss_by_name[name] = max(self.rss_by_name.get(name, 0), rss)
            self.samples.append((time.time(), total, sum(self.cpu.values())))
            self.stop.wait(self.period)

    def cpu_between(self, t0: float, t1: float) -> float:
        """CPU seconds used between wall times t0 and t1 (linear between samples)."""
        def at(t: float) -> float:
            pts = self.samples
            if not pts:
                return 0.0
            if t <= pts[0][0]:
                return pts[0][2]
            for (ta, _, ca), (tb, _, cb) in itertools.pairwise(pts):
                if ta <= t <= tb:
                    return ca + (cb - ca) * (t - ta) / (tb - ta) if tb > ta else cb
            return pts[-1][2]
        return at(t1) - at(t0)


# ----------------------------------------------------------------------------- one row
def _done_time(sim_log: Path) -> float | None:
    """Wall time of the sim's 'done:' line (ROS log prefix [LEVEL] [epoch])."""
    for line in sim_log.read_text(errors="replace").splitlines():
        found = re.match(r"\[INFO\] \[(\d+\.\d+)\] \[sim\]: done:", line)
        if found:
            return float(found.group(1))
    return None


def run_row(m: int, mode: str, steps: int, work: Path, sample_s: float, timeout_s: int) -> dict[str, Any]:
    out = work / f"{mode}_{m}"
    profile = profile_for(m, work)
    project = load_config(profile)
    training = 1 if mode == "training" else 0
    cmd = ["bash", str(SCRIPT), "--profile", str(profile), "--training", str(training), "--inference", "1",
           "--max-steps", str(steps), "--policy", "untrained", "--out", str(out), "--timeout", str(timeout_s)]
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    started = time.time()
    out.mkdir(parents=True)
    sampler = Sampler(out, sample_s)
    sampler.start()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout_s + 60)
    except subprocess.TimeoutExpired as exc:
        proc = subprocess.CompletedProcess(cmd, 124, str(exc.stdout or ""), str(exc.stderr or ""))
    finally:
        sampler.stop.set()
        sampler.join()
    row: dict[str, Any] = {"uavs": m, "users": project.env.world.n_users, "map_m": project.env.world.width_m,
                           "mode": mode, "exit": proc.returncode, "total_s": time.time() - started}
    summary_path = out / "summary.json"
    if not summary_path.exists():
        row["error"] = proc.stdout[-2000:] + proc.stderr[-2000:]
        return row
    if proc.returncode != 0:  # what fleet.sh said about it
        row["error"] = proc.stdout[-2000:] + proc.stderr[-2000:]
    s = json.loads(summary_path.read_text())
    names = [line.split()[0] for line in (out / "pids").read_text().splitlines()]
    t_done = _done_time(out / "logs" / "sim.log")
    t_end = (t_done - s.get("final_drain_s", 0.0)) if t_done else None
    cpu = sampler.cpu_between(t_end - s["wall_s"], t_end) if t_end else float("nan")
    peak = max((r for _, r, _ in sampler.samples), default=0)
    row.update({
        "agent_processes": sum(n.startswith("agent") for n in names), "processes": len(names),
        "steps": s["steps"], "wall_s": s["wall_s"], "steps_per_s": s["steps_per_s"],
        "latency_p50_ms": s["latency_p50_ms"], "latency_p99_ms": s["latency_p99_ms"],
        "move_timeouts": s["move_timeouts"], "backpressure_wait_s": s["backpressure_wait_s"],
        "final_drain_s": s.get("final_drain_s"), "bag_complete": "every step recorded" in proc.stdout,
        "peak_rss_gib": peak / GIB,
        "rss_gib_by_process": {k: v / GIB for k, v in sampler.rss_by_name.items()},
        "cpu_s": cpu, "cpu_cores": cpu / s["wall_s"], "cpu_cores_per_uav": cpu / s["wall_s"] / m,
        "cpu_ms_per_uav_step": 1e3 * cpu / (m * s["steps"]),
    })
    dims = project.env
    # the profile's full-size buffer, and the one this run's learner holds (fleet.sh passes --training:
    # learning/replay_memory.capacity_for_run)
    held = capacity_for_run(project.training.buffer_capacity, training, dims.steps_per_episode)
    row["replay_buffer_gib"] = buffer_bytes(project.training.buffer_capacity, dims.state_dim, m,
                                            dims.obs_dim) / GIB
    row["buffer_capacity"] = project.training.buffer_capacity
    row["run_buffer_capacity"] = held
    row["run_buffer_gib"] = buffer_bytes(held, dims.state_dim, m, dims.obs_dim) / GIB
    return row


# ----------------------------------------------------------------------------- report
def table(rows: list[dict[str, Any]]) -> str:
    head = (f"{'M':>3} {'N':>4} {'mode':>9} {'procs':>5} {'steps':>5} {'steps/s':>8} {'p50 ms':>8} "
            f"{'p99 ms':>8} {'RSS GiB':>8} {'cores':>6} {'ms/UAV-step':>11} {'bag':>4} {'exit':>4}")
    lines = [head]
    for r in rows:
        if "steps" not in r:
            lines.append(f"{r['uavs']:>3} {r['users']:>4} {r['mode']:>9} failed (exit {r['exit']})")
            continue
        lines.append(f"{r['uavs']:>3} {r['users']:>4} {r['mode']:>9} {r['processes']:>5} {r['steps']:>5} "
                     f"{r['steps_per_s']:>8.1f} {r['latency_p50_ms']:>8.1f} {r['latency_p99_ms']:>8.1f} "
                     f"{r['peak_rss_gib']:>8.2f} {r['cpu_cores']:>6.2f} {r['cpu_ms_per_uav_step']:>11.2f} "
                     f"{'ok' if r['bag_complete'] else 'GAPS':>4} {r['exit']:>4}")
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    inf = sorted((r for r in rows if r["mode"] == "inference" and "steps" in r), key=lambda r: r["uavs"])
    ms = [r["uavs"] for r in inf]
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    ax[0, 0].plot(ms, [r["steps_per_s"] for r in inf], "o-")
    ax[0, 0].axhline(GOALS["steps_per_s_at_32"], ls="--", c="gray", label="goal at M = 32")
    ax[0, 0].set(ylabel="steps/s", title="lockstep rate (inference)")
    ax[0, 1].plot(ms, [r["latency_p50_ms"] for r in inf], "o-", label="p50")
    ax[0, 1].plot(ms, [r["latency_p99_ms"] for r in inf], "s-", label="p99")
    ax[0, 1].set(ylabel="ms", title="step latency", yscale="log")
    ax[1, 0].plot(ms, [r["peak_rss_gib"] for r in inf], "o-")
    ax[1, 0].axhline(GOALS["rss_gib_at_64"], ls="--", c="gray", label="goal at M = 64")
    ax[1, 0].set(ylabel="GiB", title="peak total RSS of the fleet's processes")
    ax[1, 1].plot(ms, [r["cpu_ms_per_uav_step"] for r in inf], "o-")
    ax[1, 1].set(ylabel="CPU ms", title="CPU per UAV and step")
    for a in ax.flat:
        a.set(xlabel="UAVs M", xscale="log", xticks=ms or [4])
        a.set_xticklabels([str(m) for m in ms] or ["4"])
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend()
    fig.suptitle("fleet.sh at scale (N = 6.25 M users, map side 3 km x sqrt(M/4)); bench/fleet_scale.py")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def save(old: list[dict[str, Any]], rows: list[dict[str, Any]], steps: int) -> list[dict[str, Any]]:
    """Merge ``rows`` into the earlier rows by (M, mode), write the JSON and the plot; the merged rows."""
    fresh = {(r["uavs"], r["mode"]) for r in rows}
    merged = sorted([r for r in old if (r["uavs"], r["mode"]) not in fresh] + rows,
                    key=lambda r: (r["mode"] != "inference", r["uavs"]))
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    meta = {"cores": os.cpu_count(), "steps_per_episode": steps, "goals": GOALS,
            "load_average_at_end": os.getloadavg(), "commit": commit or os.environ.get("QMACN_COMMIT", "")}
    RESULTS.write_text(json.dumps({"meta": meta, "rows": merged}, indent=1) + "\n")
    plot(merged, PLOT)
    return merged


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 8, 16, 32, 64])
    ap.add_argument("--steps", type=int, default=150, help="steps of each episode (--max-steps)")
    ap.add_argument("--training-uavs", type=int, default=8, help="M of the training row")
    ap.add_argument("--no-training", action="store_true")
    ap.add_argument("--sample-s", type=float, default=0.5)
    ap.add_argument("--timeout", type=int, default=540, help="fleet.sh --timeout of each row, s")
    ap.add_argument("--work", type=Path, default=Path("/tmp") / f"fleet_scale_{os.getpid()}")
    ap.add_argument("--fresh", action="store_true", help="do not merge into an existing results file")
    args = ap.parse_args(argv)
    plan = [(m, "inference") for m in args.sizes]
    if not args.no_training:
        plan.append((args.training_uavs, "training"))
    args.work.mkdir(parents=True, exist_ok=True)
    old = [] if args.fresh or not RESULTS.exists() else json.loads(RESULTS.read_text())["rows"]
    rows: list[dict[str, Any]] = []
    merged = old
    for m, mode in plan:
        print(f"[fleet_scale] M={m} {mode} ...", flush=True)
        rows.append(run_row(m, mode, args.steps, args.work, args.sample_s, args.timeout))
        print(table(rows[-1:]).splitlines()[-1], flush=True)
        merged = save(old, rows, args.steps)  # after every row: a run cut short keeps what it measured
    print(table(merged))
    print(f"wrote {RESULTS} and {PLOT}")
    return 0 if all(r.get("exit") == 0 for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
