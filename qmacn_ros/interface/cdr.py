"""Bounded peeks into raw CDR messages, without deserializing them (no rclpy here).

A node that subscribes a topic anyone on the domain can publish to takes the message raw (the CDR bytes
the publisher sent) and checks it here before rclpy converts it (docs/fleet.md "Bounded cost per
message"): :func:`check` walks a message's :data:`Layout` reading only the lengths of its strings and
sequences, so its cost is one step per string or sequence and one per run of fixed-size fields (and
per element of a string sequence, whose count is checked first), never per byte or per number. A
message longer than its layout allows at the limits, or with a sequence longer than its limit, or
truncated, or not CDR, raises :class:`CdrError` with the reason the node counts.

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

    ``limit_bytes`` (default :func:`max_bytes`) is checked first, on the length alone. The walk follows
    ``layout``'s plan (:func:`_plan`, made once per layout and limits): each run of fixed-size fields is
    one step, whatever alignment it starts at.
    """
    limit_bytes = max_bytes(layout, limits) if limit_bytes is None else limit_bytes
    if len(data) > limit_bytes:
        raise CdrError(SIZE_LIMIT, f"{len(data)} bytes (at most {limit_bytes})")
    u32 = _U32[_endian(data)]
    end = len(data) - HEADER_BYTES
    pos = _run(data, u32, 0, end, _plan_of(layout, limits))
    if end - pos > TRAILING_SLACK:
        raise CdrError(CDR_MALFORMED, f"{end - pos} bytes after the last field")


_U32 = {"<": struct.Struct("<I"), ">": struct.Struct(">I")}
# the steps of a plan: (_FIXED, deltas) a run of fixed-size fields, its length from each position modulo 8;
# (_STRING, name, limit); (_SEQ, name, element size, count limit, elements per counted item);
# (_STRINGS, name, count limit, string limit); (_STRUCTS, name, count limit, plan); (_STRUCT, plan) a
# struct holding an appended field; (_APPENDED,) before an appended field
_FIXED, _STRING, _SEQ, _STRINGS, _STRUCTS, _STRUCT, _APPENDED = range(7)
_PLANS: dict[tuple[int, int], tuple[Layout, Limits, tuple]] = {}
_MAX_PLANS = 256


def _plan_of(layout: Layout, limits: Limits) -> tuple:
    """``layout``'s plan for ``limits``, kept for these very objects (at most :data:`_MAX_PLANS`)."""
    key = (id(layout), id(limits))
    kept = _PLANS.get(key)
    if kept is not None and kept[0] is layout and kept[1] is limits:
        return kept[2]
    if len(_PLANS) >= _MAX_PLANS:
        _PLANS.clear()
    plan = _plan(layout, limits, "")
    _PLANS[key] = (layout, limits, plan)
    return plan


def _has_appended(fields: tuple[Field, ...]) -> bool:
    return any(f.appended or _has_appended(f.fields) for f in fields)


def _plan(layout: Layout, limits: Limits, prefix: str) -> tuple:
    """The steps that check a message of ``layout``: what a field-by-field walk does, with a struct
    without appended fields walked as its fields and consecutive fixed-size fields merged into one step."""
    steps: list[tuple] = []
    fixed: list[int] = []

    def close_fixed() -> None:
        if fixed:
            steps.append((_FIXED, _fixed_deltas(tuple(fixed))))
            fixed.clear()

    def add(fields: tuple[Field, ...], prefix: str) -> None:
        for f in fields:
            name = prefix + f.name
            if f.appended:
                close_fixed()
                steps.append((_APPENDED,))
            if f.kind in PRIMITIVES:
                fixed.append(PRIMITIVES[f.kind])
            elif f.kind == "struct" and not _has_appended(f.fields):
                add(f.fields, name + ".")  # a flat struct is its primitives, one after another
            else:
                close_fixed()
                steps.append(_step(f, name, limits))

    add(layout, prefix)
    close_fixed()
    return tuple(steps)


def _step(f: Field, name: str, limits: Limits) -> tuple:
    if f.kind == "string":
        return (_STRING, name, limits.count(name, True))
    if f.kind == "seq":
        return (_SEQ, name, PRIMITIVES[f.element], limits.count(name, False), 1)
    if f.kind == "strings":
        return (_STRINGS, name, limits.count(name, False), limits.string)
    if f.kind == "struct":  # holding an appended field
        return (_STRUCT, _plan(f.fields, limits, name + "."))
    flat = _flat(f.fields)  # structs
    if flat is not None:  # one step for all of them (a sequence of points, of colours)
        return (_SEQ, name, flat[0], limits.count(name, False), flat[1])
    return (_STRUCTS, name, limits.count(name, False), _plan(f.fields, limits, name + "."))


def _fixed_deltas(sizes: tuple[int, ...]) -> tuple[int, ...]:
    """The bytes fields of ``sizes`` take (each aligned to its size) from each starting position modulo 8."""
    deltas = []
    for start in range(8):
        pos = start
        for size in sizes:
            pos = _align(pos, size) + size
        deltas.append(pos - start)
    return tuple(deltas)


def _run(data: bytes | memoryview, u32: struct.Struct, pos: int, end: int, plan: tuple) -> int:
    """Check the fields of ``plan`` from ``pos`` (after the encapsulation header) up to ``end``; the
    position after them."""
    for step in plan:
        kind = step[0]
        if kind == _FIXED:
            after = pos + step[1][pos & 7]
            if after > end:
                raise CdrError(CDR_MALFORMED, f"truncated at byte {HEADER_BYTES + pos}")
            pos = after
        elif kind == _STRING:
            pos = _string_at(data, u32, pos, end, step[1], step[2])
        elif kind == _SEQ:
            _, name, size, limit, per = step
            pos, n = _count_at(data, u32, pos, end, name, limit)
            if n:
                start = _align(pos, size)
                pos = start + size * per * n
                if pos > end:
                    raise CdrError(CDR_MALFORMED, f"truncated at byte {HEADER_BYTES + start}")
        elif kind == _STRINGS:
            _, name, limit, string_limit = step
            pos, n = _count_at(data, u32, pos, end, name, limit)
            for _ in range(n):
                pos = _string_at(data, u32, pos, end, name, string_limit)
        elif kind == _STRUCTS:
            _, name, limit, inner = step
            pos, n = _count_at(data, u32, pos, end, name, limit)
            for _ in range(n):
                pos = _run(data, u32, pos, end, inner)
        elif kind == _STRUCT:
            pos = _run(data, u32, pos, end, step[1])
        elif end - _align(pos, 4) < 4:  # _APPENDED: ends before it: the older definition's bytes
            return pos
    return pos


def _u32_at(data: bytes | memoryview, u32: struct.Struct, pos: int, end: int) -> tuple[int, int]:
    start = _align(pos, 4)
    if start + 4 > end:
        raise CdrError(CDR_MALFORMED, f"truncated at byte {HEADER_BYTES + start}")
    return start + 4, u32.unpack_from(data, HEADER_BYTES + start)[0]


def _string_at(data: bytes | memoryview, u32: struct.Struct, pos: int, end: int, name: str,
               limit: int) -> int:
    pos, length = _u32_at(data, u32, pos, end)  # with its NUL
    if length == 0 or length - 1 > limit:
        raise CdrError(SHAPE_LIMIT if length else CDR_MALFORMED,
                       f"{name}: a string of {length} bytes (at most {limit} characters)")
    if pos + length > end:
        raise CdrError(CDR_MALFORMED, f"truncated at byte {HEADER_BYTES + pos}")
    pos += length
    if data[HEADER_BYTES + pos - 1] != 0:
        raise CdrError(CDR_MALFORMED, f"{name}: a string without its NUL")
    return pos


def _count_at(data: bytes | memoryview, u32: struct.Struct, pos: int, end: int, name: str,
              limit: int) -> tuple[int, int]:
    pos, n = _u32_at(data, u32, pos, end)
    if n > limit:
        raise CdrError(SHAPE_LIMIT, f"{name}: {n} elements (at most {limit})")
    return pos, n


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
