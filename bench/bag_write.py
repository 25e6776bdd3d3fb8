"""Bag writing cost and size, chunk compression none vs zstd side by side, in one run.

The same pre-serialized fleet messages (a recorded bag with ``--bag``, else a synthetic sim output:
UavState, UserStates, Experience, EpisodeMetrics, in publication order) are written to a new bag by
  rosbags            rosbags.rosbag2.Writer (MCAP, v9; 1 MiB chunks, no flush until close): reference,
  none|zstd 1s       qmacn_ros.bag.BagWriter with the recorder's default policy (flush every 1 s or 1 MiB),
  none|zstd each     BagWriter flushing after every message (flush_bytes=1: the crash-safest setting),
  none|zstd each+fsync  the same with fsync on every flush (only with --fsync: slow),
and, one level down, the same stream into one MCAP file flushed every 25 messages by
  file own@REV       the hand-written McapFile this project used before #25 (``git show REV:...``),
  file mcap-lib      qmacn_ros.bag.mcap.McapFile, the mcap library's Writer (none),
to show what the switch to the library costs.

Per variant: the median over interleaved repeats of the wall time and of this process's CPU time
(``time.process_time``; what a recorder would take from the fleet's cores), per message and per fleet step
(a step = one UserStates message), and the bytes on disk. ``zstd vs none``: the ratios of zstd to none
at the same flush policy. ``fleet share``: the extra recorder CPU per step of zstd over none times the
fastest ``training + recorder`` steps/s of bench/results/fleet_rate.json: the most the fleet's
steps/s could lose to zstd if the recorder took that CPU from the lockstep path (it runs in its own
process, off that path, and holds the sim back only when it falls 20 steps behind). This is a measurement
of the writer in isolation, not of a fleet run. Prints a table, writes bench/results/bag_write.json.

    source scripts/env.sh && python bench/bag_write.py [--bag DIR] [--episodes 10] [--repeats 5] [--fsync]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from bag_synthetic import TYPES, synthetic_run

from qmacn_ros.bag.mcap import McapFile
from qmacn_ros.bag.reader import read_bag
from qmacn_ros.bag.typestore import fleet_typestore
from qmacn_ros.bag.writer import BagWriter, BagWriterConfig

ROOT = Path(__file__).resolve().parents[1]
Message = tuple[str, int, bytes]
OLD_REV = "1da724b"  # the last commit with the hand-written MCAP writer


def write_rosbags(types: dict[str, str]) -> Callable[[Path, list[Message]], None]:
    def run(path: Path, messages: list[Message]) -> None:
        store = fleet_typestore()
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {t: writer.add_connection(t, ty, typestore=store) for t, ty in types.items()}
            for topic, stamp, data in messages:
                writer.write(conns[topic], stamp, data)

    return run


def write_bag(types: dict[str, str], config: BagWriterConfig) -> Callable[[Path, list[Message]], None]:
    def run(path: Path, messages: list[Message]) -> None:
        with BagWriter(path, config) as writer:
            for topic, msgtype in types.items():
                writer.add_topic(topic, msgtype)
            for topic, stamp, data in messages:
                writer.write(topic, stamp, data)

    return run


def write_file(factory: Callable[[Path], object]) -> Callable[[Path, list[Message]], None]:
    """One MCAP file of every message, a flush every 25 messages (file-level writers)."""

    def run(path: Path, messages: list[Message]) -> None:
        path.mkdir()
        f = factory(path / "f.mcap")
        schema = f.add_schema("qmacn_msgs/msg/UserStates", "ros2msg", "uint8 x")
        channels: dict[str, int] = {}
        for i, (topic, stamp, data) in enumerate(messages):
            if topic not in channels:
                channels[topic] = f.add_channel(schema, topic, "cdr", {})
            f.write_message(channels[topic], stamp, data)
            if i % 25 == 24:
                f.flush()
        f.close()

    return run


def old_mcap_file() -> type | None:
    """McapFile of OLD_REV (the hand-written writer), or None without git."""
    try:
        source = subprocess.run(["git", "-C", str(ROOT), "show", f"{OLD_REV}:qmacn_ros/bag/mcap.py"],
                                check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    folder = Path(tempfile.mkdtemp(prefix="old_mcap_"))
    (folder / "old_mcap.py").write_text(source)
    spec = importlib.util.spec_from_file_location("old_mcap", folder / "old_mcap.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["old_mcap"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    shutil.rmtree(folder)
    return module.McapFile


def load_messages(bag: Path | None, episodes: int) -> tuple[list[Message], dict[str, str]]:
    if bag is not None:
        contents = read_bag(bag)
        return [(m.topic, m.timestamp_ns, m.data) for m in contents.messages], {
            t: i.msgtype for t, i in contents.topics.items() if i.count}
    run = synthetic_run(n_episodes=episodes, steps=20, n_uavs=4, n_users=25)
    return [(r.topic, r.timestamp_ns, bytes(r.cdr())) for r in run], dict(TYPES)


def fleet_rate() -> float | None:
    """The fastest ``training + recorder`` steps/s in bench/results/fleet_rate.json (its before/after rows),
    if there is one: the faster the fleet, the larger the recorder's share of a step."""
    path = ROOT / "bench" / "results" / "fleet_rate.json"
    if not path.is_file():
        return None
    rates = [r["steps_per_s"] for r in json.loads(path.read_text()).get("rows", [])
             if r.get("name", "").startswith("training + recorder")]
    return max(rates, default=None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", type=Path, default=None, help="take the messages of this recorded bag")
    parser.add_argument("--episodes", type=int, default=10, help="synthetic episodes (without --bag)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--fsync", action="store_true", help="also the each+fsync rows (slow)")
    args = parser.parse_args(argv)
    messages, types = load_messages(args.bag, args.episodes)
    steps = max(1, sum(1 for m in messages if m[0].endswith("/users")))
    total_bytes = sum(len(m[2]) for m in messages)
    variants: dict[str, Callable[[Path, list[Message]], None]] = {"rosbags": write_rosbags(types)}
    policies = {"1s": {}, "each": {"flush_bytes": 1}, "each+fsync": {"flush_bytes": 1, "fsync": True}}
    for policy, extra in policies.items():
        if policy == "each+fsync" and not args.fsync:
            continue
        for compression in ("none", "zstd"):
            config = BagWriterConfig(compression=compression, **extra)
            variants[f"{compression} {policy}"] = write_bag(types, config)
    old = old_mcap_file()
    if old is not None:
        variants[f"file own@{OLD_REV}"] = write_file(old)
    variants["file mcap-lib"] = write_file(lambda p: McapFile(p, compression="none"))
    wall: dict[str, list[float]] = {name: [] for name in variants}
    cpu: dict[str, list[float]] = {name: [] for name in variants}
    size: dict[str, int] = {}
    tmp = Path(tempfile.mkdtemp(prefix="bag_write_"))
    try:
        for rep in range(args.repeats):
            for name, fn in variants.items():
                path = tmp / f"{name.replace(' ', '_').replace('@', '_')}_{rep}"
                w0, c0 = time.perf_counter(), time.process_time()
                fn(path, messages)
                wall[name].append(time.perf_counter() - w0)
                cpu[name].append(time.process_time() - c0)
                size[name] = sum(f.stat().st_size for f in path.rglob("*.mcap"))
                shutil.rmtree(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def median(v: list[float]) -> float:
        return sorted(v)[len(v) // 2]

    rows = [
        {
            "writer": name,
            "wall_s": median(wall[name]),
            "cpu_s": median(cpu[name]),
            "wall_us_per_message": median(wall[name]) / len(messages) * 1e6,
            "cpu_us_per_message": median(cpu[name]) / len(messages) * 1e6,
            "cpu_us_per_step": median(cpu[name]) / steps * 1e6,
            "bytes_on_disk": size[name],
        }
        for name in variants
    ]
    by_name = {r["writer"]: r for r in rows}
    rate = fleet_rate()
    comparisons = []
    for policy in ("1s", "each", "each+fsync"):
        none, zstd = by_name.get(f"none {policy}"), by_name.get(f"zstd {policy}")
        if none is None or zstd is None:
            continue
        extra_cpu_s_per_step = max(0.0, zstd["cpu_us_per_step"] - none["cpu_us_per_step"]) / 1e6
        comparisons.append({
            "flush": policy,
            "size_ratio_zstd_vs_none": zstd["bytes_on_disk"] / none["bytes_on_disk"],
            "cpu_ratio_zstd_vs_none": zstd["cpu_s"] / none["cpu_s"],
            "wall_ratio_zstd_vs_none": zstd["wall_s"] / none["wall_s"],
            "extra_cpu_us_per_step": extra_cpu_s_per_step * 1e6,
            "fleet_steps_per_s": rate,
            "fleet_share": extra_cpu_s_per_step * rate if rate else None,
        })
    source = str(args.bag) if args.bag else f"synthetic {args.episodes} episodes x 20 steps, 4 UAVs, 25 users"
    load = os.getloadavg()
    print(f"{source}: {len(messages)} messages, {steps} steps, {total_bytes / 2**20:.2f} MiB of CDR, "
          f"median of {args.repeats}; load average {load[0]:.1f} (2 cores shared: wall times are noisy)")
    print(f"{'writer':<22}{'wall us/msg':>12}{'cpu us/msg':>12}{'cpu us/step':>13}{'KiB on disk':>13}")
    for r in rows:
        print(f"{r['writer']:<22}{r['wall_us_per_message']:>12.1f}{r['cpu_us_per_message']:>12.1f}"
              f"{r['cpu_us_per_step']:>13.0f}{r['bytes_on_disk'] / 1024:>13.1f}")
    print(f"\n{'zstd vs none':<14}{'size':>8}{'cpu':>8}{'wall':>8}{'+cpu us/step':>14}{'fleet share':>13}")
    for c in comparisons:
        share = f"{100 * c['fleet_share']:.2f} %" if c["fleet_share"] is not None else "-"
        print(f"{'flush ' + c['flush']:<14}{c['size_ratio_zstd_vs_none']:>8.3f}"
              f"{c['cpu_ratio_zstd_vs_none']:>8.2f}{c['wall_ratio_zstd_vs_none']:>8.2f}"
              f"{c['extra_cpu_us_per_step']:>14.0f}{share:>13}")
    if rate:
        print(f"fleet share: extra recorder CPU per step x {rate:.0f} steps/s (fleet_rate.json, fastest "
              "training + recorder row); the writer measured alone, not a fleet run")
    out = ROOT / "bench" / "results" / "bag_write.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({
        "source": source, "messages": len(messages), "steps": steps, "bytes": total_bytes,
        "repeats": args.repeats, "machine": platform.platform(), "load_average": load,
        "results": rows, "zstd_vs_none": comparisons,
    }, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
