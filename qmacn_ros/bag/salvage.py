"""Read what is readable from an MCAP file, even one without summary and footer.

A recorder killed mid-run leaves its last file with no summary section, no footer and possibly a
half-written record at the end; standard readers (rosbags included) refuse such a file.  This scanner
walks the data section record by record from the start, keeps every complete Schema, Channel and
Message (inside chunks, whose CRC-32 is checked, or outside them), and stops at the first record that
runs past the end of the file, saying where and why.  A chunk that fails its checks is skipped and
reported; the scan goes on after it (record lengths are intact).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.rosbag2.storage_mcap import decompress

from qmacn_ros.bag.mcap import (
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_SCHEMA,
)


class McapFormatError(ValueError):
    """The file is not an MCAP file at all."""


@dataclass(frozen=True)
class SalvagedSchema:
    name: str
    encoding: str
    data: str


@dataclass(frozen=True)
class SalvagedChannel:
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class SalvageResult:
    """Everything readable from one file; ``complete`` is true when the footer is intact."""

    path: Path
    size_bytes: int
    schemas: dict[int, SalvagedSchema] = field(default_factory=dict)
    channels: dict[int, SalvagedChannel] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # (channel id, log time, data)
    problems: list[str] = field(default_factory=list)
    complete: bool = False
    readable_bytes: int = 0


class _Cursor:
    def __init__(self, data: bytes | memoryview, pos: int = 0) -> None:
        self.data = data
        self.pos = pos

    def take(self, n: int) -> bytes:
        if self.pos + n > len(self.data):
            raise ValueError(f"field of {n} bytes runs past the record end")
        out = bytes(self.data[self.pos : self.pos + n])
        self.pos += n
        return out

    def u16(self) -> int:
        return struct.unpack("<H", self.take(2))[0]

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def u64(self) -> int:
        return struct.unpack("<Q", self.take(8))[0]

    def string(self) -> str:
        return self.take(self.u32()).decode()

    def string_map(self) -> dict[str, str]:
        body = _Cursor(self.take(self.u32()))
        items: dict[str, str] = {}
        while body.pos < len(body.data):
            key = body.string()
            items[key] = body.string()
        return items


def _parse_records(data: bytes | memoryview, start: int, result: SalvageResult, where: str) -> int:
    """Parse consecutive records of ``data`` from ``start``; returns where parsing stopped."""
    pos = start
    while pos < len(data):
        if pos + 9 > len(data):
            result.problems.append(f"{where}: truncated record header at byte {pos}")
            return pos
        opcode, length = struct.unpack_from("<BQ", data, pos)
        end = pos + 9 + length
        if end > len(data):
            result.problems.append(
                f"{where}: record 0x{opcode:02x} at byte {pos} needs {length} bytes, "
                f"only {len(data) - pos - 9} left (file truncated)"
            )
            return pos
        body = _Cursor(memoryview(data)[pos + 9 : end])
        try:
            if opcode == OP_FOOTER:
                return pos
            if opcode == OP_DATA_END:
                result.readable_bytes = max(result.readable_bytes, end)
                return end
            _parse_one(opcode, body, result, where, pos)
        except (ValueError, UnicodeDecodeError, struct.error) as exc:
            result.problems.append(
                f"{where}: record 0x{opcode:02x} at byte {pos} is corrupt ({exc}); skipped"
            )
        pos = end
    return pos


def _parse_one(opcode: int, body: _Cursor, result: SalvageResult, where: str, pos: int) -> None:
    if opcode == OP_HEADER:
        profile = body.string()
        if profile != "ros2":
            result.problems.append(f"{where}: MCAP profile is {profile!r}, not 'ros2'")
    elif opcode == OP_SCHEMA:
        schema_id = body.u16()
        name, encoding = body.string(), body.string()
        result.schemas[schema_id] = SalvagedSchema(name, encoding, body.take(body.u32()).decode())
    elif opcode == OP_CHANNEL:
        channel_id, schema_id = body.u16(), body.u16()
        topic, encoding = body.string(), body.string()
        result.channels[channel_id] = SalvagedChannel(schema_id, topic, encoding, body.string_map())
    elif opcode == OP_MESSAGE:
        channel_id, _sequence, log_time, _publish_time = struct.unpack("<HIQQ", body.take(22))
        result.messages.append((channel_id, log_time, bytes(body.data[body.pos :])))
    elif opcode == OP_CHUNK:
        _start, _end, size, crc = struct.unpack("<QQQI", body.take(28))
        compression = body.string()
        records = body.take(body.u64())
        try:
            raw = decompress(records, compression, size, crc)
        except Exception as exc:  # rosbags raises ReaderError, decompressors their own errors
            result.problems.append(f"{where}: chunk at byte {pos} unreadable ({exc}); its messages are lost")
            return
        _parse_records(raw, 0, result, f"{where} chunk@{pos}")


def salvage_mcap(path: str | Path) -> SalvageResult:
    """Scan ``path`` and return everything readable, with the problems met."""
    path = Path(path)
    data = path.read_bytes()
    result = SalvageResult(path, len(data))
    if not data.startswith(MAGIC):
        raise McapFormatError(f"{path}: not an MCAP file (bad magic)")
    stop = _parse_records(data, len(MAGIC), result, path.name)
    result.readable_bytes = max(result.readable_bytes, stop)
    footer_ok = len(data) > 2 * len(MAGIC) and data.endswith(MAGIC)
    if not footer_ok:
        result.problems.append(f"{path.name}: no MCAP footer (the writer did not close the file)")
    result.complete = footer_ok and not result.problems
    return result
