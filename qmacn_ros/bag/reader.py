""":func:`read_bag`: all messages of a rosbag2 (MCAP) bag, with a report of what could not be read.

A closed bag (``metadata.yaml`` present, every file with its footer) is read with rosbags'
``AnyReader``, which decodes with the type definitions embedded in the bag.  A bag whose files define a
type differently (an old bag continued by a newer recorder, e.g. ``Experience`` before and after #24's
``terminated``/``truncated``) is read file by file, each message decoded with its own file's
definitions.  If that fails, or the bag
was never closed (no ``metadata.yaml``: the recorder was killed), each ``.mcap`` file is scanned with
:func:`qmacn_ros.bag.salvage.salvage_mcap` and the report says what was lost.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from rosbags.typesys.stores import Stores

from qmacn_ros.bag.older import deserialize
from qmacn_ros.bag.salvage import McapFormatError, SalvageResult, salvage_mcap


class BagReadError(RuntimeError):
    """Nothing at all could be read from the bag."""


@dataclass(frozen=True)
class RawMessage:
    """One recorded message: serialized CDR ``data`` received on ``topic`` at ``timestamp_ns``."""

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes
    # the definitions to decode it with where the bag's files disagree (None: the bag's one typestore)
    typestore: Typestore | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class TopicInfo:
    msgtype: str
    offered_qos: tuple
    count: int


@dataclass
class BagContents:
    """Messages in timestamp order (stable for equal stamps) and how they were obtained."""

    path: Path
    messages: list[RawMessage]
    topics: dict[str, TopicInfo]
    typestore: Typestore
    method: str  # "rosbags" or "salvage"
    complete: bool  # every file closed and read without problems
    problems: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)

    def decode(self, message: RawMessage) -> object:
        """Deserialize ``message`` with the bag's own definitions (``bag.older.deserialize``)."""
        return deserialize(message.typestore or self.typestore, message.data, message.msgtype)

    def report(self) -> str:
        """A human-readable account of the read."""
        lines = [
            f"bag: {self.path}",
            f"read with: {self.method}",
            f"complete: {'yes' if self.complete else 'NO'}",
            f"files: {', '.join(self.files) or '-'}",
            f"messages: {len(self.messages)}",
        ]
        if self.messages:
            span = (self.messages[-1].timestamp_ns - self.messages[0].timestamp_ns) / 1e9
            lines.append(f"time span: {span:.3f} s")
        lines += [f"  {name}: {info.count} x {info.msgtype}" for name, info in sorted(self.topics.items())]
        lines += [f"problem: {p}" for p in self.problems]
        return "\n".join(lines)


def _split_index(path: Path) -> tuple[int, str]:
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    return sorted(path.glob("*.mcap"), key=_split_index)


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> BagContents:
    """Read the bag directory (or single ``.mcap`` file) ``path``; ``topics`` restricts the topics kept."""
    path = Path(path)
    if not path.exists():
        raise BagReadError(f"{path}: no such bag")
    wanted = set(topics) if topics is not None else None
    problems: list[str] = []
    if (path / "metadata.yaml").is_file() or path.is_file():
        try:
            return _read_rosbags(path, wanted)
        except Exception as exc:  # rosbags raises several error types for damaged bags
            failure = exc
        if "hash mismatch" in str(failure) and path.is_dir():  # files with different definitions
            try:
                return _read_rosbags_per_file(path, wanted)
            except Exception:  # a damaged file as well: salvage below
                pass
        problems.append(f"standard reader failed: {type(failure).__name__}: {failure}")
    else:
        problems.append("no metadata.yaml: the recorder did not close the bag (killed?)")
    contents = _read_salvage(path, wanted)
    contents.problems[:0] = problems
    contents.complete = False
    return contents


def _read_rosbags(path: Path, wanted: set[str] | None) -> BagContents:
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        messages = (
            [
                RawMessage(c.topic, c.msgtype, t, bytes(raw))
                for c, t, raw in reader.messages(connections=connections)
            ]
            if connections
            else []
        )
        topics = _topic_infos(
            ((c.topic, c.msgtype, tuple(c.ext.offered_qos_profiles)) for c in connections), messages
        )
        messages.sort(key=lambda m: m.timestamp_ns)
        files = [p.name for p in _mcap_files(path)]
        return BagContents(path, messages, topics, reader.typestore, "rosbags", True, [], files)


def _read_rosbags_per_file(path: Path, wanted: set[str] | None) -> BagContents:
    """A closed bag whose files define a type differently: each file read alone by ``AnyReader``; every
    message keeps its file's typestore, the contents the newest file's."""
    messages: list[RawMessage] = []
    entries: dict[str, tuple[str, str, tuple]] = {}
    store = None
    for file in _mcap_files(path):
        with AnyReader([file]) as reader:
            store = reader.typestore
            connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for c in connections:
                entries.setdefault(c.topic, (c.topic, c.msgtype, tuple(c.ext.offered_qos_profiles)))
            if connections:
                messages += [RawMessage(c.topic, c.msgtype, t, bytes(raw), store)
                             for c, t, raw in reader.messages(connections=connections)]
    if store is None:
        raise BagReadError(f"{path}: no .mcap files")
    messages.sort(key=lambda m: m.timestamp_ns)
    files = [p.name for p in _mcap_files(path)]
    return BagContents(path, messages, _topic_infos(entries.values(), messages), store, "rosbags", True, [],
                       files)


def _topic_infos(
    entries: Iterable[tuple[str, str, tuple]], messages: list[RawMessage]
) -> dict[str, TopicInfo]:
    counts: dict[str, int] = {}
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return {topic: TopicInfo(msgtype, qos, counts.get(topic, 0)) for topic, msgtype, qos in entries}


def _read_salvage(path: Path, wanted: set[str] | None) -> BagContents:
    files = _mcap_files(path)
    if not files:
        raise BagReadError(f"{path}: no .mcap files")
    results: list[SalvageResult] = []
    problems: list[str] = []
    for file in files:
        try:
            results.append(salvage_mcap(file))
        except (OSError, McapFormatError) as exc:
            problems.append(str(exc))
    types: dict = {}
    messages: list[RawMessage] = []
    entries: dict[str, tuple[str, str, tuple]] = {}
    for result in results:
        problems += result.problems
        for schema in result.schemas.values():
            try:
                types.update(_schema_types(schema.name, schema.encoding, schema.data))
            except Exception as exc:  # a broken definition must not hide the other topics
                problems.append(f"{result.path.name}: definition of {schema.name} unusable ({exc})")
        for channel in result.channels.values():
            if channel.schema_id not in result.schemas or (
                wanted is not None and channel.topic not in wanted
            ):
                continue
            msgtype = result.schemas[channel.schema_id].name
            qos = tuple(parse_qos(channel.metadata.get("offered_qos_profiles", "")))
            entries.setdefault(channel.topic, (channel.topic, msgtype, qos))
        for channel_id, stamp, data in result.messages:
            channel = result.channels.get(channel_id)
            if channel is None or channel.schema_id not in result.schemas:
                problems.append(f"{result.path.name}: message on unknown channel {channel_id} dropped")
                continue
            if wanted is None or channel.topic in wanted:
                messages.append(
                    RawMessage(channel.topic, result.schemas[channel.schema_id].name, stamp, data)
                )
    if not results:
        raise BagReadError(f"{path}: nothing readable: " + "; ".join(problems))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    messages.sort(key=lambda m: m.timestamp_ns)
    return BagContents(
        path,
        messages,
        _topic_infos(entries.values(), messages),
        store,
        "salvage",
        False,
        problems,
        [r.path.name for r in results],
    )


def _schema_types(name: str, encoding: str, data: str) -> dict:
    if encoding == "ros2msg":
        return get_types_from_msg(data, name)
    if encoding in ("ros2idl", "omgidl"):
        sep = "=" * 80 + "\n"
        if not data.startswith(f"{sep}IDL: "):
            return get_types_from_idl(data)
        types: dict = {}
        for part in data.split(sep)[1:]:
            types.update(get_types_from_idl(part.split("\n", 1)[1]))
        return types
    raise ValueError(f"schema encoding {encoding!r} not supported")
