"""A minimal MCAP writer (profile ``ros2``) with explicit flushes, for crash-tolerant recording.

Layout of a file (https://mcap.dev/spec)::

    magic, Header,
    Schema and Channel records, written to the data section (outside chunks) as they are added,
    Chunk + MessageIndex records, one chunk per :meth:`McapFile.flush`,
    ... ,
    DataEnd, summary (Schema, Channel, ChunkIndex, Statistics, SummaryOffset records), Footer, magic
                                                                           (only on :meth:`close`)

Messages are buffered in memory until the next flush; a flush writes them as one uncompressed chunk
(CRC-32 checked) and hands the bytes to the operating system (``fsync`` optional).  A process killed
after a flush therefore leaves a file whose data section is complete up to that flush; it lacks only
the summary and footer, which :mod:`qmacn_ros.bag.salvage` does not need.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F


def _string(value: str) -> bytes:
    raw = value.encode()
    return struct.pack("<I", len(raw)) + raw


def _string_map(items: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in sorted(items.items()))
    return struct.pack("<I", len(body)) + body


def _record(opcode: int, content: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(content)) + content


@dataclass
class _PendingChunk:
    start_ns: int = 2**63 - 1
    end_ns: int = 0
    data: BytesIO = field(default_factory=BytesIO)
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)

    def empty(self) -> bool:
        return self.data.tell() == 0


class McapFile:
    """One MCAP file being written; schemas and channels are numbered from 1."""

    def __init__(self, path: Path, *, library: str = "qmacn_ros", fsync: bool = False) -> None:
        self.path = Path(path)
        self._fsync = fsync
        self._file: BinaryIO = self.path.open("xb")
        self._write(MAGIC + _record(OP_HEADER, _string("ros2") + _string(library)))
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._chunk = _PendingChunk()
        self._sequence: dict[int, int] = {}
        self.channel_counts: dict[int, int] = {}
        self.start_ns = 2**63 - 1
        self.end_ns = 0
        self.message_count = 0
        self.closed = False

    @property
    def pending_bytes(self) -> int:
        """Bytes of messages buffered since the last flush."""
        return self._chunk.data.tell()

    def _write(self, data: bytes) -> None:
        self._file.write(data)

    def add_schema(self, name: str, encoding: str, data: str) -> int:
        """Register a schema (e.g. ``ros2msg`` text); returns its id."""
        schema_id = len(self._schemas) + 1
        content = struct.pack("<H", schema_id) + _string(name) + _string(encoding)
        content += struct.pack("<I", len(data.encode())) + data.encode()
        record = _record(OP_SCHEMA, content)
        self._schemas.append(record)
        self._write(record)
        return schema_id

    def add_channel(self, schema_id: int, topic: str, encoding: str, metadata: dict[str, str]) -> int:
        """Register a channel on ``schema_id``; returns its id."""
        channel_id = len(self._channels) + 1
        content = struct.pack("<HH", channel_id, schema_id) + _string(topic) + _string(encoding)
        content += _string_map(metadata)
        record = _record(OP_CHANNEL, content)
        self._channels.append(record)
        self._write(record)
        self._sequence[channel_id] = 0
        self.channel_counts[channel_id] = 0
        return channel_id

    def write_message(
        self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int = -1
    ) -> None:
        """Buffer one serialized message; it reaches the file at the next :meth:`flush`."""
        if channel_id not in self._sequence:
            raise KeyError(f"unknown channel id {channel_id}")
        publish_time_ns = log_time_ns if publish_time_ns < 0 else publish_time_ns
        chunk = self._chunk
        chunk.index.setdefault(channel_id, []).append((log_time_ns, chunk.data.tell()))
        header = struct.pack("<HIQQ", channel_id, self._sequence[channel_id], log_time_ns, publish_time_ns)
        chunk.data.write(_record(OP_MESSAGE, header + bytes(data)))
        self._sequence[channel_id] = (self._sequence[channel_id] + 1) & 0xFFFFFFFF
        chunk.start_ns = min(chunk.start_ns, log_time_ns)
        chunk.end_ns = max(chunk.end_ns, log_time_ns)
        self.start_ns = min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        self.channel_counts[channel_id] += 1
        self.message_count += 1

    def flush(self) -> None:
        """Write the buffered messages as one chunk and hand everything to the OS (fsync if asked)."""
        chunk = self._chunk
        if not chunk.empty():
            records = chunk.data.getvalue()
            chunk_start = self._file.tell()
            content = struct.pack("<QQQI", chunk.start_ns, chunk.end_ns, len(records), zlib.crc32(records))
            content += _string("") + struct.pack("<Q", len(records)) + records
            self._write(_record(OP_CHUNK, content))
            chunk_length = self._file.tell() - chunk_start
            offsets: dict[int, int] = {}
            for channel_id, entries in sorted(chunk.index.items()):
                offsets[channel_id] = self._file.tell()
                pairs = b"".join(struct.pack("<QQ", t, o) for t, o in sorted(entries))
                self._write(_record(OP_MESSAGE_INDEX, struct.pack("<HI", channel_id, len(pairs)) + pairs))
            index_length = self._file.tell() - chunk_start - chunk_length
            offset_map = b"".join(struct.pack("<HQ", c, o) for c, o in offsets.items())
            index = struct.pack("<QQQQ", chunk.start_ns, chunk.end_ns, chunk_start, chunk_length)
            index += struct.pack("<I", len(offset_map)) + offset_map + struct.pack("<Q", index_length)
            index += _string("") + struct.pack("<QQ", len(records), len(records))
            self._chunk_indexes.append(_record(OP_CHUNK_INDEX, index))
            self._chunk = _PendingChunk()
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())

    def _summary_bytes(self, pending_channels: int = -1) -> int:
        """Size of DataEnd, summary and footer as :meth:`close` would write them (``pending_channels``:
        channels in the chunk still to be flushed, -1 if none)."""
        n_channels = len(self.channel_counts)
        extra = 0 if pending_channels < 0 else 9 + 64 + 10 * pending_channels
        stats = 9 + 42 + 4 + 10 * n_channels
        groups = sum(1 for r in (self._schemas, self._channels) if r) + 1
        groups += 1 if self._chunk_indexes or extra else 0
        return (
            13
            + sum(map(len, self._schemas))
            + sum(map(len, self._channels))
            + sum(map(len, self._chunk_indexes))
            + extra
            + stats
            + groups * 26
            + 29
            + len(MAGIC)
        )

    def size_if_closed(self, extra_message_bytes: int = 0) -> int:
        """The file size :meth:`close` would leave after one more message of ``extra_message_bytes``
        (exact, or up to 25 bytes over when that message opens a channel's index in the chunk)."""
        chunk = self._chunk
        pending = chunk.data.tell() + (9 + 22 + extra_message_bytes if extra_message_bytes else 0)
        entries = sum(map(len, chunk.index.values())) + (1 if extra_message_bytes else 0)
        if not pending:
            return self._file.tell() + self._summary_bytes()
        channels = len(chunk.index) + (1 if extra_message_bytes else 0)
        chunk_record = 9 + 28 + 4 + 8 + pending
        message_indexes = 15 * channels + 16 * entries
        return self._file.tell() + chunk_record + message_indexes + self._summary_bytes(channels)

    def close(self) -> None:
        """Flush, then write the summary section and footer."""
        if self.closed:
            return
        self.flush()
        self._write(_record(OP_DATA_END, struct.pack("<I", 0)))
        summary_start = self._file.tell()
        groups: list[tuple[int, int, int]] = []
        for opcode, records in (
            (OP_SCHEMA, self._schemas),
            (OP_CHANNEL, self._channels),
            (OP_CHUNK_INDEX, self._chunk_indexes),
        ):
            if records:
                start = self._file.tell()
                self._write(b"".join(records))
                groups.append((opcode, start, self._file.tell() - start))
        start = self._file.tell()
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in sorted(self.channel_counts.items()))
        message_start = self.start_ns if self.message_count else 0
        stats = struct.pack(
            "<QHIIII",
            self.message_count,
            len(self._schemas),
            len(self._channels),
            0,
            0,
            len(self._chunk_indexes),
        )
        stats += struct.pack("<QQI", message_start, self.end_ns, len(counts)) + counts
        self._write(_record(OP_STATISTICS, stats))
        groups.append((OP_STATISTICS, start, self._file.tell() - start))
        summary_offset_start = self._file.tell()
        for opcode, start, length in groups:
            self._write(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, start, length)))
        self._write(_record(OP_FOOTER, struct.pack("<QQI", summary_start, summary_offset_start, 0)) + MAGIC)
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._file.close()
        self.closed = True
