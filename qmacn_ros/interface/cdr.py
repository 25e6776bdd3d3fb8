"""Bounded peeks into raw CDR messages, without deserializing them (no rclpy here).

A node that subscribes a topic anyone on the domain can publish to takes the message raw (the CDR bytes
the publisher sent) and checks it here before rclpy converts it (docs/fleet.md "Bounded cost per
message"): :func:`check` walks a message's :data:`Layout` reading only the lengths of its strings and
sequences, so its cost is one step per field (and per element of a string sequence, whose count is
checked first), never per byte or per number. A message longer than its layout allows at the limits, or
with a sequence longer than its limit, or truncated, or not CDR, raises :class:`CdrError` with the
reason the node counts.

The layouts follow the CDR (XCDR1) that Fast DDS writes for rclpy: a 4-byte encapsulation header
(``00 01`` little endian, ``00 00`` big endian, two option bytes), then the fields, each primitive
aligned to its size (8 at most) counted from the byte after the header; a string is a ``uint32`` length
(with its NUL) and its bytes; a sequence a ``uint32`` count and its elements.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping
from dataclasses import dataclass

CDR_MALFORMED = "cdr_malformed"  # truncated, not CDR, a string without its NUL, bytes after the end
SIZE_LIMIT = "size_limit"  # longer than the topic's byte limit: rejected by its length alone
SHAPE_LIMIT = "shape_limit"  # a string or sequence longer than the profile allows

HEADER_BYTES = 4  # the encapsulation header
TRAILING_SLACK = 7  # bytes a writer may leave after the last field (alignment padding)

PRIMITIVES = {"bool": 1, "u8": 1, "i16": 2, "u32": 4, "i32": 4, "f32": 4, "u64": 8, "f64": 8}


class CdrError(ValueError):
    """A raw message fails its check; ``reason`` is the drop-counter key."""

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(f"{reason}: {message}")


@dataclass(frozen=True)
class Field:
    """One field of a layout: ``kind`` a primitive name of :data:`PRIMITIVES`, ``string``, ``seq`` (of
    primitive ``element``), ``strings`` or ``struct``/``structs`` (one or a sequence of ``fields``).
    ``appended``: a field added to the end of the message type since bags were first recorded
    (:data:`qmacn_ros.bag.older.APPENDED`): bytes that end where it begins are the older definition's."""

    name: str
    kind: str
    element: str = ""
    fields: tuple[Field, ...] = ()
    appended: bool = False


Layout = tuple[Field, ...]


def prim(name: str, kind: str) -> Field:
    return Field(name, kind)


def string(name: str) -> Field:
    return Field(name, "string")


def seq(name: str, element: str) -> Field:
    return Field(name, "seq", element)


def strings(name: str) -> Field:
    return Field(name, "strings")


def appended(f: Field) -> Field:
    """``f`` as a field appended since bags were first recorded (the last fields of a layout only)."""
    return Field(f.name, f.kind, f.element, f.fields, appended=True)


def struct_of(name: str, *fields: Field) -> Field:
    return Field(name, "struct", fields=fields)


def structs(name: str, *fields: Field) -> Field:
    return Field(name, "structs", fields=fields)


HEADER = struct_of("header", prim("sec", "i32"), prim("nanosec", "u32"), string("frame_id"))


@dataclass(frozen=True)
class Limits:
    """The longest each string and sequence of a layout may be: ``counts`` by dotted field name (a
    sequence's elements; a string's characters, its NUL not counted); ``string`` for every string not
    named there. A sequence not named there must be empty."""

    counts: Mapping[str, int]
    string: int = 256

    def count(self, name: str, is_string: bool) -> int:
        return int(self.counts.get(name, self.string if is_string else 0))


def _align(pos: int, size: int) -> int:
    return (pos + size - 1) & ~(size - 1)


def max_bytes(layout: Layout, limits: Limits) -> int:
    """An upper bound of the serialized size of any message of ``layout`` within ``limits`` (with the
    encapsulation header and the slack after the last field)."""
    return HEADER_BYTES + _max_fields(layout, limits, "") + TRAILING_SLACK


def _max_fields(layout: Layout, limits: Limits, prefix: str) -> int:
    total = 0
    for f in layout:
        name = prefix + f.name
        if f.kind in PRIMITIVES:
            total += 2 * PRIMITIVES[f.kind] - 1  # the value and its worst alignment padding
        elif f.kind == "string":
            total += 3 + 4 + limits.count(name, True) + 1
        elif f.kind == "seq":
            size = PRIMITIVES[f.element]
            total += 3 + 4 + size - 1 + limits.count(name, False) * size
        elif f.kind == "strings":
            total += 3 + 4 + limits.count(name, False) * (3 + 4 + limits.string + 1)
        elif f.kind == "struct":
            total += _max_fields(f.fields, limits, name + ".")
        else:  # structs
            total += 3 + 4 + limits.count(name, False) * _max_fields(f.fields, limits, name + ".")
    return total


class _Reader:
    """Walks the bytes after the encapsulation header; every read is checked against the end."""

    def __init__(self, data: bytes | memoryview, endian: str) -> None:
        self.data, self.endian, self.pos, self.end = data, endian, 0, len(data) - HEADER_BYTES

    def skip(self, size: int, count: int = 1) -> None:
        start = _align(self.pos, size) if count else self.pos
        if start + size * count > self.end:
            raise CdrError(CDR_MALFORMED, f"truncated at byte {HEADER_BYTES + start}")
        self.pos = start + size * count

    def u32(self) -> int:
        self.skip(4)
        return struct.unpack_from(self.endian + "I", self.data, HEADER_BYTES + self.pos - 4)[0]

    def string(self, name: str, limit: int) -> None:
        length = self.u32()  # with its NUL
        if length == 0 or length - 1 > limit:
            raise CdrError(SHAPE_LIMIT if length else CDR_MALFORMED,
                           f"{name}: a string of {length} bytes (at most {limit} characters)")
        self.skip(1, length)
        if self.data[HEADER_BYTES + self.pos - 1] != 0:
            raise CdrError(CDR_MALFORMED, f"{name}: a string without its NUL")

    def count(self, name: str, limit: int) -> int:
        n = self.u32()
        if n > limit:
            raise CdrError(SHAPE_LIMIT, f"{name}: {n} elements (at most {limit})")
        return n


def _walk(r: _Reader, layout: Layout, limits: Limits, prefix: str) -> None:
    for f in layout:
        name = prefix + f.name
        if f.appended and r.end - _align(r.pos, 4) < 4:  # ends before it: the older definition's bytes
            return
        if f.kind in PRIMITIVES:
            r.skip(PRIMITIVES[f.kind])
        elif f.kind == "string":
            r.string(name, limits.count(name, True))
        elif f.kind == "seq":
            r.skip(PRIMITIVES[f.element], r.count(name, limits.count(name, False)))
        elif f.kind == "strings":
            for _ in range(r.count(name, limits.count(name, False))):
                r.string(name, limits.string)
        elif f.kind == "struct":
            flat = _flat(f.fields)
            if flat is not None:
                r.skip(flat[0], flat[1])
            else:
                _walk(r, f.fields, limits, name + ".")
        else:  # structs
            n, flat = r.count(name, limits.count(name, False)), _flat(f.fields)
            if flat is not None:  # one step for all of them (a sequence of points, of colours)
                r.skip(flat[0], n * flat[1])
            else:
                for _ in range(n):
                    _walk(r, f.fields, limits, name + ".")


def _flat(fields: tuple[Field, ...]) -> tuple[int, int] | None:
    """``(size, count)`` when ``fields`` are ``count`` primitives of one size (a Point: three f64), whose
    CDR is that of ``count`` numbers of ``size`` bytes; else None."""
    sizes = {PRIMITIVES.get(f.kind) for f in fields}
    return (sizes.pop(), len(fields)) if len(sizes) == 1 and None not in sizes else None


def _endian(data: bytes | memoryview) -> str:
    if len(data) < HEADER_BYTES or data[0] != 0 or data[1] not in (0, 1):
        raise CdrError(CDR_MALFORMED, "no CDR encapsulation header")
    return "<" if data[1] == 1 else ">"


def check(data: bytes | memoryview, layout: Layout, limits: Limits, limit_bytes: int | None = None) -> None:
    """Raise :class:`CdrError` unless ``data`` is one whole message of ``layout`` within ``limits``.

    ``limit_bytes`` (default :func:`max_bytes`) is checked first, on the length alone.
    """
    limit_bytes = max_bytes(layout, limits) if limit_bytes is None else limit_bytes
    if len(data) > limit_bytes:
        raise CdrError(SIZE_LIMIT, f"{len(data)} bytes (at most {limit_bytes})")
    reader = _Reader(data, _endian(data))
    _walk(reader, layout, limits, "")
    if reader.end - reader.pos > TRAILING_SLACK:
        raise CdrError(CDR_MALFORMED, f"{reader.end - reader.pos} bytes after the last field")


def header_episode_step(data: bytes | memoryview) -> tuple[int, int]:
    """``(episode, step)`` of a CDR-serialized message that starts with a Header, episode, step.

    Every per-step fleet message (``UavState``, ``UserStates``, ``Observation``, ``Move``,
    ``Experience``) starts so; the recorder reads these two numbers of each ``UserStates`` it writes (a
    few bytes, no decoding) to tell the sim how far it has written (docs/recording.md "Lossless
    recording"). Raises ValueError (:class:`CdrError`) when the bytes are too short or not CDR.
    """
    episode, step = after_header(data, ("u32", "u32"))
    return int(episode), int(step)


_FORMATS = {"bool": "?", "u8": "B", "i16": "h", "u32": "I", "i32": "i", "f32": "f", "u64": "Q", "f64": "d"}
FRAME_ID_AT = 8  # the header's frame_id length, after its stamp (sec, nanosec), from the first field


@functools.lru_cache(maxsize=64)
def _fields_after(kinds: tuple[str, ...], endian: str, start: int) -> tuple[struct.Struct, int]:
    """One ``struct`` for ``kinds`` from field position ``start`` (alignment padding as ``x``), and the
    position after them."""
    fmt, pos = endian, start
    for kind in kinds:
        size = PRIMITIVES[kind]
        aligned = _align(pos, size)
        fmt += "x" * (aligned - pos) + _FORMATS[kind]
        pos = aligned + size
    return struct.Struct(fmt), pos


def after_header(data: bytes | memoryview, kinds: tuple[str, ...]) -> tuple[int | float | bool, ...]:
    """The values of the primitives ``kinds`` (names of :data:`PRIMITIVES`) that follow a message's Header.

    A bounded peek: the header's frame_id length, then one ``struct`` read, whatever the message's length
    (the sim reads a move's episode, step, UAV, action and version so, before any other check:
    docs/fleet.md "Bounded cost per message"). Raises ValueError (:class:`CdrError`) when the bytes are
    too short or not CDR.
    """
    endian = _endian(data)
    end = len(data) - HEADER_BYTES
    if end < FRAME_ID_AT + 4:
        raise CdrError(CDR_MALFORMED, "message too short for a header")
    length = struct.unpack_from(endian + "I", data, HEADER_BYTES + FRAME_ID_AT)[0]  # with its NUL
    start = FRAME_ID_AT + 4 + length
    if length == 0 or start > end:
        raise CdrError(CDR_MALFORMED, f"a header frame_id of {length} bytes in a message of {len(data)}")
    # the padding depends on the position modulo 8 only: one Struct per (kinds, endian, start % 8)
    fields, stop = _fields_after(kinds, endian, start % 8)
    if start - start % 8 + stop > end:
        raise CdrError(CDR_MALFORMED, f"message too short for a header and {', '.join(kinds)}")
    return fields.unpack_from(data, HEADER_BYTES + start)
