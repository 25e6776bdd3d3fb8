"""Write throughput of the recorder's BagWriter against rosbags' own Writer, side by side.

The same pre-serialized fleet messages (synthetic sim output: UavState, UserStates, Experience,
EpisodeMetrics, in publication order) are written to a new bag by
  rosbags     rosbags.rosbag2.Writer (MCAP, v9; 1 MiB chunks, no flush until close),
  ours-1s     qmacn_ros.bag.BagWriter with the default policy (flush every 1 s or 1 MiB),
  ours-each   BagWriter flushing after every message (flush_bytes=1: the crash-safest setting),
  ours-each+fsync  the same with fsync on every flush.
Median of interleaved repeats; ratios are time per message relative to rosbags. Prints a table and
writes bench/results/bag_write.json.

    source scripts/env.sh && python bench/bag_write.py [--episodes 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from bag_synthetic import TYPES, synthetic_run

from qmacn_ros.bag.typestore import fleet_typestore
from qmacn_ros.bag.writer import BagWriter, BagWriterConfig


def write_rosbags(path: Path, messages: list[tuple[str, int, bytes]]) -> None:
    store = fleet_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, ty, typestore=store) for t, ty in TYPES.items()}
        for topic, stamp, data in messages:
            writer.write(conns[topic], stamp, data)


def write_ours(config: BagWriterConfig):
    def run(path: Path, messages: list[tuple[str, int, bytes]]) -> None:
        with BagWriter(path, config) as writer:
            for topic, msgtype in TYPES.items():
                writer.add_topic(topic, msgtype)
            for topic, stamp, data in messages:
                writer.write(topic, stamp, data)

    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    run = synthetic_run(n_episodes=args.episodes, steps=20, n_uavs=4, n_users=25)
    messages = [(r.topic, r.timestamp_ns, bytes(r.cdr())) for r in run]
    total_bytes = sum(len(m[2]) for m in messages)
    variants = {
        "rosbags": write_rosbags,
        "ours-1s": write_ours(BagWriterConfig()),
        "ours-each": write_ours(BagWriterConfig(flush_bytes=1)),
        "ours-each+fsync": write_ours(BagWriterConfig(flush_bytes=1, fsync=True)),
    }
    times: dict[str, list[float]] = {name: [] for name in variants}
    tmp = Path(tempfile.mkdtemp(prefix="bag_write_"))
    try:
        for rep in range(args.repeats):
            for name, fn in variants.items():
                path = tmp / f"{name}_{rep}"
                t0 = time.perf_counter()
                fn(path, messages)
                times[name].append(time.perf_counter() - t0)
                shutil.rmtree(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    median = {name: sorted(v)[len(v) // 2] for name, v in times.items()}
    base = median["rosbags"]
    rows = [
        {
            "writer": name,
            "median_s": t,
            "messages_per_s": len(messages) / t,
            "MiB_per_s": total_bytes / t / 2**20,
            "time_ratio_vs_rosbags": t / base,
        }
        for name, t in median.items()
    ]
    print(f"{len(messages)} messages, {total_bytes / 2**20:.2f} MiB, median of {args.repeats}")
    print(f"{'writer':<18}{'msg/s':>12}{'MiB/s':>10}{'time / rosbags':>16}")
    for r in rows:
        print(
            f"{r['writer']:<18}{r['messages_per_s']:>12.0f}{r['MiB_per_s']:>10.1f}{r['time_ratio_vs_rosbags']:>16.2f}"
        )
    out = Path(__file__).resolve().parent / "results" / "bag_write.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "messages": len(messages),
                "bytes": total_bytes,
                "repeats": args.repeats,
                "machine": platform.platform(),
                "results": rows,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
