"""Rewrite what is readable of a damaged or unclosed bag as a new, closed one.

``python -m qmacn_ros.bag.repair SRC DST`` (the counterpart of ``ros2 bag reindex``): reads SRC with
:func:`qmacn_ros.bag.reader.read_bag` (salvaging if needed) and writes every readable message, with its
original topic, type, offered QoS and timestamp, to the new bag DST, which any rosbag2/MCAP reader opens.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from qmacn_ros.bag.reader import BagContents, BagReadError, read_bag
from qmacn_ros.bag.writer import BagWriter, BagWriterConfig


def repair_bag(src: str | Path, dst: str | Path, config: BagWriterConfig | None = None) -> BagContents:
    """Copy the readable part of ``src`` into the new bag ``dst``; returns what was read from ``src``."""
    contents = read_bag(src)
    with BagWriter(dst, config, typestore=contents.typestore) as writer:
        for topic, info in sorted(contents.topics.items()):
            writer.add_topic(topic, info.msgtype, info.offered_qos)
        for message in contents.messages:
            writer.write(message.topic, message.timestamp_ns, message.data)
    return contents


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="qmacn-bag-repair", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("src", type=Path, help="damaged or unclosed bag (directory or .mcap file)")
    parser.add_argument("dst", type=Path, help="new bag directory (must not exist)")
    args = parser.parse_args(argv)
    if args.dst.exists():
        print(f"repair: {args.dst} exists already", file=sys.stderr)
        return 2
    try:
        contents = repair_bag(args.src, args.dst)
    except BagReadError as exc:
        print(f"repair: {exc}", file=sys.stderr)
        return 1
    print(contents.report())
    print(f"wrote {len(contents.messages)} messages to {args.dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
