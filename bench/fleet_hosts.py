"""The fleet over links: one host vs separate hosts (network namespaces) at 0, 5, 10 and 20 % loss.

Each row is one ``scripts/fleet.sh`` run (inference episodes only, so every row plays the same steps;
same seed), read from its ``summary.json``: lockstep steps/s, step latency p50/p99, move timeouts and
their share of the moves. Rows with ``--hosts`` are run with the fleet's current setting (``--repair
fast``: 5 ms DDS heartbeats) and with Fast DDS's default timing (``--repair default``: 3 s heartbeat
period), the alternative compared side by side; one more row runs one host without authentication (the
cost of signing and checking, ``docs/fleet.md`` "Authentication"). Needs root (namespaces).

    sudo python bench/fleet_hosts.py [--episodes 2] [--steps 40] [--quick]

Prints a table and writes ``bench/results/fleet_hosts.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLEET = ROOT / "scripts" / "fleet.sh"
RESULTS = ROOT / "bench" / "results" / "fleet_hosts.json"
LOSSES = (0, 5, 10, 20)


def rows(quick: bool) -> list[tuple[str, list[str]]]:
    out = [("one host", []), ("one host, no auth", ["--no-auth"])]
    for loss in ((0, 10) if quick else LOSSES):
        for repair in ("fast", "default"):
            out.append((f"hosts, {loss} % loss, {repair} repair",
                        ["--hosts", "--loss", str(loss), "--repair", repair]))
    return out


def run_row(args: list[str], episodes: int, steps: int, tmp: Path, timeout_s: float) -> dict:
    out = tmp / f"run{len(list(tmp.iterdir()))}"
    cmd = ["bash", str(FLEET), "--out", str(out), "--training", "0", "--inference", str(episodes),
           "--max-steps", str(steps), "--seed", "3", "--move-timeout", "1", "--no-record", *args]
    started = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGTERM)  # fleet.sh's trap stops its processes and removes its hosts
        stdout, stderr = proc.communicate(timeout=120)
        raise RuntimeError(f"{' '.join(cmd)}: no result after {timeout_s} s") from None
    proc = subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n"
                           f"{proc.stderr[-2000:]}")
    s = json.loads((out / "summary.json").read_text())
    n_uavs = len(s["move_timeouts_per_uav"])
    return {
        "steps": s["steps"], "steps_per_s": s["steps_per_s"], "latency_p50_ms": s["latency_p50_ms"],
        "latency_p99_ms": s["latency_p99_ms"], "move_timeouts": s["move_timeouts"],
        "timeout_share": s["move_timeouts"] / max(1, s["steps"] * n_uavs),
        "rewards": [e["total_reward"] for e in s["per_episode"]], "wall_s": time.monotonic() - started,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--episodes", type=int, default=2)
    p.add_argument("--steps", type=int, default=40, help="steps per episode")
    p.add_argument("--quick", action="store_true", help="0 and 10 %% loss only")
    p.add_argument("--out", type=Path, default=RESULTS)
    a = p.parse_args(argv)
    if os.geteuid() != 0:
        print("fleet_hosts: the hosts are network namespaces: run as root", file=sys.stderr)
        return 2
    results = []
    with tempfile.TemporaryDirectory(prefix="qmacn-fleet-hosts-") as tmp:
        for name, args in rows(a.quick):
            r = run_row(args, a.episodes, a.steps, Path(tmp), timeout_s=900)
            r.update(row=name, args=args)
            results.append(r)
            print(f"{name:<34} {r['steps_per_s']:8.1f} steps/s  p50 {r['latency_p50_ms']:7.2f} ms  "
                  f"p99 {r['latency_p99_ms']:8.2f} ms  timeouts {r['move_timeouts']:4d} "
                  f"({100 * r['timeout_share']:.2f} %)", flush=True)
    lossless = {r["row"].split(",")[2].strip(): r["steps_per_s"] for r in results
                if ", 0 % loss," in r["row"]}
    for r in results:
        if r["row"].startswith("hosts"):
            repair = r["row"].split(",")[2].strip()
            r["vs_lossless_hosts"] = r["steps_per_s"] / lossless[repair] if lossless.get(repair) else None
    one = next(r for r in results if r["row"] == "one host")
    off = next(r for r in results if r["row"] == "one host, no auth")
    summary = {"auth_cost": 1.0 - one["steps_per_s"] / off["steps_per_s"] if off["steps_per_s"] else None}
    print()
    print("| row | steps/s | vs lossless hosts | p50 ms | p99 ms | move timeouts (share of moves) |")
    print("|---|---|---|---|---|---|")
    for r in results:
        rel = f"{100 * r['vs_lossless_hosts']:.0f} %" if r.get("vs_lossless_hosts") else ""
        print(f"| {r['row']} | {r['steps_per_s']:.1f} | {rel} | {r['latency_p50_ms']:.2f} | "
              f"{r['latency_p99_ms']:.2f} | {r['move_timeouts']} ({100 * r['timeout_share']:.2f} %) |")
    print(f"\nauthentication cost (one host): {100 * summary['auth_cost']:.1f} % fewer steps/s")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"episodes": a.episodes, "steps_per_episode": a.steps, "rows": results,
                                 **summary, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
                                indent=2) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
