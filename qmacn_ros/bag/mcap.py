"""One MCAP file (profile ``ros2``) written by the ``mcap`` library's Writer, flushed explicitly.

Layout of a file (https://mcap.dev/spec), as ``mcap.writer.Writer`` writes it::

    magic, Header, Metadata records (written at once, outside chunks),
    Chunk + MessageIndex records, one chunk per :meth:`McapFile.flush` (the Schema and Channel records
    added since the previous chunk travel in it, before its messages),
    ... ,
    DataEnd, summary (Schema, Channel, Statistics, ChunkIndex, MetadataIndex, SummaryOffset), Footer, magic
                                                                           (only on :meth:`close`)

Messages are buffered in memory until the next flush; a flush writes them as one chunk (CRC-32 of the
uncompressed records; zstd-compressed with ``compression="zstd"``) and hands the bytes to the
operating system (``fsync`` optional).  A process killed after a flush therefore leaves a file whose
data section is complete up to that flush; it lacks only the summary and footer, which
:mod:`qmacn_ros.bag.salvage` does not need.

What this module adds to the library's Writer is what a recorder needs and the Writer does not expose:
the size the file would have once closed (:meth:`McapFile.size_if_closed`, for splitting by size),
computed from the record layouts of the specification, and the message counts and time range.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from mcap.opcode import Opcode
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

MAGIC = MCAP0_MAGIC
OP_HEADER = Opcode.HEADER
OP_FOOTER = Opcode.FOOTER
OP_SCHEMA = Opcode.SCHEMA
OP_CHANNEL = Opcode.CHANNEL
OP_MESSAGE = Opcode.MESSAGE
OP_CHUNK = Opcode.CHUNK
OP_DATA_END = Opcode.DATA_END

COMPRESSIONS = {"none": (CompressionType.NONE, ""), "zstd": (CompressionType.ZSTD, "zstd")}

_RECORD = 9  # opcode + length
_MESSAGE = _RECORD + 2 + 4 + 8 + 8  # + data
_CHUNK = _RECORD + 8 + 8 + 8 + 4 + 8  # + compression name + records
_CHUNK_INDEX = _RECORD + 8 * 4 + 4 + 8 + 8 + 8  # + compression name + 10 per channel
_MESSAGE_INDEX = _RECORD + 2 + 4  # + 16 per message
_STATISTICS = _RECORD + 8 + 2 + 4 * 4 + 8 + 8 + 4  # + 10 per channel with messages
_METADATA_INDEX = _RECORD + 8 + 8  # + name
_SUMMARY_OFFSETS = 6 * (_RECORD + 1 + 8 + 8)  # schema, channel, statistics, chunk, attachment, metadata
_DATA_END = _RECORD + 4
_FOOTER = _RECORD + 8 + 8 + 4


def _string(value: str) -> int:
    return 4 + len(value.encode())


def _string_map(items: dict[str, str]) -> int:
    return 4 + sum(_string(k) + _string(v) for k, v in items.items())


def _compressed_bound(size: int, compression: str) -> int:
    """The largest compressed size of ``size`` bytes (ZSTD_COMPRESSBOUND for zstd)."""
    if compression != "zstd":
        return size
    return size + (size >> 8) + (((128 << 10) - size) >> 11 if size < (128 << 10) else 0)


def metadata_record_bytes(name: str, data: dict[str, str]) -> int:
    """Bytes a Metadata record ``name`` adds to a closed file: the record and its summary index."""
    return _RECORD + _string(name) + _string_map(data) + _METADATA_INDEX + _string(name)


class McapFile:
    """One MCAP file being written; schemas and channels are numbered from 1."""

    def __init__(
        self, path: Path, *, compression: str = "none", library: str = "qmacn_ros", fsync: bool = False
    ) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {sorted(COMPRESSIONS)}, got {compression!r}")
        self.path = Path(path)
        self.compression = compression
        self._fsync = fsync
        self._file = self.path.open("xb")
        kind, self._compression_name = COMPRESSIONS[compression]
        # chunks end only at flush(): the library's own chunk size limit is never reached
        self._writer = Writer(self._file, chunk_size=2**62, compression=kind)
        self._writer.start("ros2", library)
        self._summary = 0  # bytes of Schema, Channel, ChunkIndex and MetadataIndex records in the summary
        self._pending = 0  # bytes of the records in the chunk being built
        self._pending_messages = 0  # of which Message records
        self._pending_index: dict[int, int] = {}  # channel id -> messages in the chunk being built
        self.channel_counts: dict[int, int] = {}
        self.start_ns = 2**63 - 1
        self.end_ns = 0
        self.message_count = 0
        self.closed = False

    @property
    def pending_bytes(self) -> int:
        """Bytes of Message records buffered since the last flush (before compression)."""
        return self._pending_messages

    def add_schema(self, name: str, encoding: str, data: str) -> int:
        """Register a schema (e.g. ``ros2msg`` text); returns its id."""
        size = _RECORD + 2 + _string(name) + _string(encoding) + _string(data)
        self._pending += size
        self._summary += size
        return self._writer.register_schema(name, encoding, data.encode())

    def add_channel(self, schema_id: int, topic: str, encoding: str, metadata: dict[str, str]) -> int:
        """Register a channel on ``schema_id`` with its ``metadata``; returns its id."""
        size = _RECORD + 2 + 2 + _string(topic) + _string(encoding) + _string_map(metadata)
        self._pending += size
        self._summary += size
        channel_id = self._writer.register_channel(topic, encoding, schema_id, dict(metadata))
        self.channel_counts[channel_id] = 0
        return channel_id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a Metadata record now (outside chunks), indexed in the summary."""
        self._writer.add_metadata(name, dict(data))
        self._summary += _METADATA_INDEX + _string(name)

    def write_message(
        self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int = -1
    ) -> None:
        """Buffer one serialized message; it reaches the file at the next :meth:`flush`."""
        if channel_id not in self.channel_counts:
            raise KeyError(f"unknown channel id {channel_id}")
        publish_time_ns = log_time_ns if publish_time_ns < 0 else publish_time_ns
        sequence = self.channel_counts[channel_id] & 0xFFFFFFFF
        self._writer.add_message(channel_id, log_time_ns, bytes(data), publish_time_ns, sequence)
        self._pending += _MESSAGE + len(data)
        self._pending_messages += _MESSAGE + len(data)
        self._pending_index[channel_id] = self._pending_index.get(channel_id, 0) + 1
        self.start_ns = min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        self.channel_counts[channel_id] += 1
        self.message_count += 1

    def write_messages(self, channel_id: int, first_ns: int, messages: Sequence[bytes]) -> None:
        """Buffer ``messages`` of one channel, in order, each logged (and published) at ``first_ns`` (the
        batch's receive time): :meth:`write_message` with the bookkeeping done once for all."""
        if channel_id not in self.channel_counts:
            raise KeyError(f"unknown channel id {channel_id}")
        if not messages:
            return
        add = self._writer.add_message
        sequence = self.channel_counts[channel_id]
        for i, data in enumerate(messages):
            add(channel_id, first_ns, data, first_ns, (sequence + i) & 0xFFFFFFFF)
        n = len(messages)
        size = n * _MESSAGE + sum(map(len, messages))
        self._pending += size
        self._pending_messages += size
        self._pending_index[channel_id] = self._pending_index.get(channel_id, 0) + n
        self.start_ns = min(self.start_ns, first_ns)
        self.end_ns = max(self.end_ns, first_ns)
        self.channel_counts[channel_id] += n
        self.message_count += n

    def flush(self) -> None:
        """Write the buffered messages as one chunk and hand everything to the OS (fsync if asked)."""
        self._writer.flush()
        if self._pending_index:  # the library writes a chunk only if it holds a message
            self._summary += _CHUNK_INDEX + _string(self._compression_name) + 10 * len(self._pending_index)
            self._pending = self._pending_messages = 0
            self._pending_index = {}
        if self._fsync:
            os.fsync(self._file.fileno())

    def size_if_closed(self, channel_id: int | None = None, size: int = 0, metadata_bytes: int = 0) -> int:
        """The file size :meth:`close` would leave after one more message of ``size`` bytes on
        ``channel_id`` (none if None) and Metadata records of ``metadata_bytes``
        (:func:`metadata_record_bytes`): exact without compression, an upper bound with zstd."""
        index = dict(self._pending_index)
        pending = self._pending
        counts = sum(1 for n in self.channel_counts.values() if n)
        if channel_id is not None:
            index[channel_id] = index.get(channel_id, 0) + 1
            pending += _MESSAGE + size
            counts += not self.channel_counts.get(channel_id)
        name = _string(self._compression_name)
        chunk = 0
        if index:
            chunk = _CHUNK + name + _compressed_bound(pending, self.compression)
            chunk += _MESSAGE_INDEX * len(index) + 16 * sum(index.values())
            chunk += _CHUNK_INDEX + name + 10 * len(index)
        summary = self._summary + _STATISTICS + 10 * counts + _SUMMARY_OFFSETS + _FOOTER + len(MAGIC)
        return self._file.tell() + chunk + metadata_bytes + _DATA_END + summary

    def close(self) -> None:
        """Flush, then write the summary section and footer."""
        if self.closed:
            return
        self._writer.finish()
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._file.close()
        self.closed = True
