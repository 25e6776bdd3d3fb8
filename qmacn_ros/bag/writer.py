""":class:`BagWriter`: a rosbag2 bag (format version 9, MCAP storage) written from raw CDR messages.

A bag is a directory ``NAME/`` holding ``NAME_0.mcap``, ``NAME_1.mcap``, ... and, once closed,
``metadata.yaml`` (the file ``ros2 bag info`` and rosbags read).  Every MCAP file carries what rosbag2
Jazzy's MCAP storage writes into it: for each topic the full ``ros2msg`` definition of its type (the
``.msg`` text with comments and dependencies) and a channel with metadata ``offered_qos_profiles`` and
``topic_type_hash`` (RIHS01), and a Metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag's
metadata (as in ``metadata.yaml``, ``ros_distro`` included), written when the file is opened and again
when it is closed.  So any MCAP or rosbag2 reader decodes a file on its own, without ``metadata.yaml``
and without qmacn_msgs installed.  Chunks are compressed with ``compression`` (``none`` or ``zstd``).

Splitting: a new file starts before a message that would make the current one exceed
``max_file_bytes`` or span more than ``max_file_duration_s`` (0 disables either).

Continuing (``append=True``): a bag directory that exists already (a recorder was restarted) is
continued in a new file ``NAME_<n>.mcap``. An earlier file left without footer (its writer was killed) is
first rewritten, in place and atomically, as a closed MCAP file holding every message that could be read
from it (:func:`qmacn_ros.bag.salvage.salvage_mcap`); ``metadata.yaml`` on close lists every file.

Flushing: messages are buffered and written as one MCAP chunk when ``flush_interval_s`` has passed
since the last flush or ``flush_bytes`` are pending, whichever comes first (checked on every write and
on :meth:`BagWriter.tick`, which an idle recorder calls from a timer).  A recorder killed with SIGKILL
loses only the messages received since its last flush: at most ``flush_interval_s`` of data (plus
what was still queued in DDS).  With ``fsync`` false the flushed bytes are in the OS page cache,
which survives the death of the process but not of the machine.
"""

from __future__ import annotations

import contextlib
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Literal

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys.store import Typestore

from qmacn_ros.bag.mcap import McapFile, metadata_record_bytes
from qmacn_ros.bag.salvage import SalvageResult, salvage_mcap
from qmacn_ros.bag.typestore import fleet_typestore, message_definition, normalize_type_name, text_type_hash
from qmacn_ros.schema import ConfigError, bounded

ROSBAG2_VERSION = 9
ROS_DISTRO = "jazzy"
METADATA_RECORD = "rosbag2"  # the MCAP Metadata record rosbag2's MCAP storage writes


@dataclass(frozen=True)
class BagWriterConfig:
    """How a bag is split and flushed (section ``recorder`` of the recorder's parameters)."""

    max_file_bytes: int = bounded(0, ge=0, doc="split when a file would exceed this size, bytes; 0 = never")
    max_file_duration_s: float = bounded(0.0, ge=0.0, doc="split when a file would span longer, s; 0 = never")
    flush_interval_s: float = bounded(1.0, gt=0.0, le=3600.0, doc="longest time between flushes, s")
    flush_bytes: int = bounded(1 << 20, gt=0, doc="flush once this many message bytes are pending")
    fsync: bool = bounded(False, doc="fsync every flush (durable against a power cut, slow)")
    compression: Literal["none", "zstd"] = bounded("zstd", doc="chunk compression: none | zstd")

    def __post_init__(self) -> None:
        if 0 < self.max_file_bytes < 4096:
            raise ConfigError("max_file_bytes", f"must be 0 or at least 4096, got {self.max_file_bytes}")


def qos_profile(reliability: str = "reliable", durability: str = "volatile", depth: int = 10) -> Qos:
    """A rosbags QoS description (what the bag records as a topic's offered QoS)."""
    try:
        rel = QosReliability[reliability.upper()]
        dur = QosDurability[durability.upper()]
    except KeyError as exc:
        raise ValueError(f"unknown QoS value {exc.args[0]!r}") from None
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, int(depth), rel, dur, zero, zero, QosLiveliness.AUTOMATIC, zero, False)


@dataclass
class _Topic:
    name: str
    msgtype: str
    msgdef: str
    digest: str
    qos: tuple[Qos, ...]


@dataclass
class _FileInfo:
    path: str
    start_ns: int
    end_ns: int
    count: int


class BagWriter:
    """Write raw CDR messages to a new rosbag2 directory; use as a context manager or call close()."""

    def __init__(
        self,
        path: str | Path,
        config: BagWriterConfig | None = None,
        *,
        typestore: Typestore | None = None,
        clock: Callable[[], float] = time.monotonic,
        append: bool = False,
    ) -> None:
        self.path = Path(path)
        if self.path.exists() and not append:
            raise FileExistsError(f"bag {self.path} exists already, not overwriting")
        self.config = config or BagWriterConfig()
        self.typestore = typestore or fleet_typestore()
        self._clock = clock
        self._topics: dict[str, _Topic] = {}
        self._channels: dict[str, int] = {}
        self._closed_files: list[_FileInfo] = []
        self._counts: dict[str, int] = {}
        self._prior: dict[str, dict] = {}  # topics of the files continued (append): metadata entries
        self._next_index = 0
        self.continued: list[str] = []  # what was done to the earlier files (append)
        self.earlier_files = 0  # files of the bag before this writer (append)
        if self.path.exists():
            self._adopt_files()
        else:
            self.path.mkdir(parents=True)
        self._file: McapFile | None = None
        self._final_record_bytes = 0  # at most what closing the current file adds (its rosbag2 record)
        self._last_flush = clock()
        self.written = 0  # messages written by this writer
        self.flushed = 0  # ... of which on disk as of the last flush
        self.closed = False
        self._open_file()

    # -- continuing a bag ------------------------------------------------------------------------------
    def _adopt_files(self) -> None:
        """Take over the bag's existing files (closing any unclosed one) before writing a new file."""
        pattern = re.compile(re.escape(self.path.name) + r"_(\d+)\.mcap$")
        found = sorted((int(m.group(1)), p) for p in self.path.iterdir() if (m := pattern.match(p.name)))
        for index, file in found:
            result = salvage_mcap(file)
            if not result.complete:
                self._rewrite_closed(file, result)
                self.continued.append(f"{file.name}: closed again with the {len(result.messages)} messages "
                                      f"readable ({'; '.join(result.problems)})")
            stamps = [t for _, t, _ in result.messages]
            self._closed_files.append(_FileInfo(file.name, min(stamps, default=0), max(stamps, default=0),
                                                len(result.messages)))
            for channel_id, channel in result.channels.items():
                entry = self._prior.setdefault(channel.topic, {
                    "type": normalize_type_name(result.schemas[channel.schema_id].name),
                    "qos": yaml.safe_load(channel.metadata.get("offered_qos_profiles", "[]")) or [],
                    "count": 0})
                entry["count"] += sum(1 for c, _, _ in result.messages if c == channel_id)
            self._next_index = index + 1
        self.earlier_files = len(self._closed_files)
        (self.path / "metadata.yaml").unlink(missing_ok=True)  # rewritten on close, listing every file

    def _rewrite_closed(self, file: Path, result: SalvageResult) -> None:
        """Rewrite ``file`` closed, with a ``rosbag2`` record of its own (and type hashes filled in)."""
        tmp = file.with_name(file.name + ".tmp")
        out = McapFile(tmp, compression=self.config.compression)
        schemas = {sid: out.add_schema(s.name, s.encoding, s.data) for sid, s in result.schemas.items()}
        channels: dict[int, int] = {}
        topics: list[dict] = []
        for cid, c in result.channels.items():
            if c.schema_id not in schemas:
                continue
            schema = result.schemas[c.schema_id]
            msgtype = normalize_type_name(schema.name)
            metadata = dict(c.metadata)
            if not metadata.get("topic_type_hash") and schema.encoding == "ros2msg":
                with contextlib.suppress(Exception):  # a definition rosbags cannot parse: hash unknown
                    metadata["topic_type_hash"] = text_type_hash(schema.data, msgtype)
            channels[cid] = out.add_channel(schemas[c.schema_id], c.topic, c.message_encoding, metadata)
            topics.append(_topic_entry(c.topic, msgtype,
                                       yaml.safe_load(metadata.get("offered_qos_profiles", "[]")) or [],
                                       metadata.get("topic_type_hash", ""),
                                       sum(1 for m, _, _ in result.messages if m == cid)))
        for channel_id, stamp, data in result.messages:
            if channel_id in channels:
                out.write_message(channels[channel_id], stamp, data)
        stamps = [t for c, t, _ in result.messages if c in channels]
        info = _FileInfo(file.name, min(stamps, default=0), max(stamps, default=0), len(stamps))
        out.add_metadata(METADATA_RECORD, _metadata_record(_bag_info([info], topics)))
        out.close()
        tmp.replace(file)

    # -- files ---------------------------------------------------------------------------------------
    def _open_file(self) -> None:
        index, self._next_index = self._next_index, self._next_index + 1
        cfg = self.config
        self._file = McapFile(self.path / f"{self.path.name}_{index}.mcap", compression=cfg.compression,
                              fsync=cfg.fsync)
        self._channels = {}
        self._schemas: dict[str, int] = {}
        self._add_record(self._file)
        for topic in self._topics.values():
            self._add_channel(topic)
        self._final_record_bytes = self._final_record_bound()
        self._file.flush()

    def _add_channel(self, topic: _Topic) -> None:
        assert self._file is not None
        if topic.msgtype not in self._schemas:
            self._schemas[topic.msgtype] = self._file.add_schema(topic.msgtype, "ros2msg", topic.msgdef)
        qos = yaml.safe_dump(dump_qos_v9(list(topic.qos)), default_flow_style=False).strip()
        self._channels[topic.name] = self._file.add_channel(
            self._schemas[topic.msgtype], topic.name, "cdr",
            {"offered_qos_profiles": qos, "topic_type_hash": topic.digest},
        )

    def _close_file(self) -> None:
        assert self._file is not None
        current = self._file
        self._add_record(current)
        current.close()
        self._closed_files.append(self._info(current))
        self._file = None

    def _add_record(self, file: McapFile) -> None:
        """Write the ``rosbag2`` record: the bag's metadata so far, ``file`` included (as rosbag2 does on
        opening and closing a file)."""
        file.add_metadata(METADATA_RECORD, _metadata_record(self._metadata_info(self._info(file))))

    def _final_record_bound(self) -> int:
        """Bytes of the ``rosbag2`` record that closing the current file will add, at most: the record
        with every number at its widest (only numbers change as messages come); 0 if not splitting by size."""
        assert self._file is not None
        if not self.config.max_file_bytes:
            return 0
        widest = _widen(self._metadata_info(self._info(self._file)))
        return metadata_record_bytes(METADATA_RECORD, _metadata_record(widest))

    @staticmethod
    def _info(file: McapFile) -> _FileInfo:
        start = file.start_ns if file.message_count else 0
        return _FileInfo(file.path.name, start, file.end_ns, file.message_count)

    # -- public API ----------------------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, str]:
        """Registered topics and their message types."""
        return {name: t.msgtype for name, t in self._topics.items()}

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Register ``topic`` of ``msgtype`` (``pkg/Name`` or ``pkg/msg/Name``) before writing to it."""
        self._check_open()
        if not topic.startswith("/"):
            raise ValueError(f"topic {topic!r} must be an absolute name starting with '/'")
        msgtype = normalize_type_name(msgtype)
        if topic in self._topics:
            if self._topics[topic].msgtype != msgtype:
                raise ValueError(f"topic {topic} is already recorded as {self._topics[topic].msgtype}")
            return
        msgdef, digest = message_definition(self.typestore, msgtype)
        self._topics[topic] = _Topic(topic, msgtype, msgdef, digest, tuple(qos))
        self._counts[topic] = 0
        self._add_channel(self._topics[topic])
        self._final_record_bytes = self._final_record_bound()
        self._file.flush()

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message received at ``timestamp_ns``."""
        self._check_open()
        if topic not in self._topics:
            raise KeyError(f"topic {topic} was not registered with add_topic")
        if timestamp_ns < 0:
            raise ValueError(f"timestamp must be >= 0 ns, got {timestamp_ns}")
        if self._must_split(topic, timestamp_ns, len(data)):
            self._close_file()
            self._open_file()
        assert self._file is not None
        self._file.write_message(self._channels[topic], int(timestamp_ns), data)
        self._counts[topic] += 1
        self.written += 1
        self.tick()

    def write_batch(self, topic: str, timestamp_ns: int, messages: Sequence[bytes]) -> None:
        """Append serialized messages of ``topic`` received together, in order, each stamped
        ``timestamp_ns`` (one clock read for a batch, as a clock read per message gives messages taken at
        once; on simulated time every message of a step has its step's time anyway): as many :meth:`write`
        calls, with the checks and the flush check done once for the batch, message by message only where
        the bag is split. Readers keep the order of equal stamps (the file order)."""
        self._check_open()
        if topic not in self._topics:
            raise KeyError(f"topic {topic} was not registered with add_topic")
        if timestamp_ns < 0:
            raise ValueError(f"timestamp must be >= 0 ns, got {timestamp_ns}")
        if self.config.max_file_bytes or self.config.max_file_duration_s:
            for data in messages:
                self.write(topic, timestamp_ns, data)
            return
        assert self._file is not None
        self._file.write_messages(self._channels[topic], int(timestamp_ns), messages)
        self._counts[topic] += len(messages)
        self.written += len(messages)
        self.tick()

    def _must_split(self, topic: str, timestamp_ns: int, size: int) -> bool:
        file = self._file
        assert file is not None
        if not file.message_count:
            return False
        cfg = self.config
        too_big = cfg.max_file_bytes and (
            file.size_if_closed(self._channels[topic], size, self._final_record_bytes) > cfg.max_file_bytes
        )
        too_long = cfg.max_file_duration_s and (timestamp_ns - file.start_ns) > cfg.max_file_duration_s * 1e9
        return bool(too_big or too_long)

    def tick(self) -> None:
        """Flush if the flush interval has passed or enough bytes are pending."""
        assert self._file is not None
        now = self._clock()
        if (
            self._file.pending_bytes >= self.config.flush_bytes
            or now - self._last_flush >= self.config.flush_interval_s
        ):
            self.flush()

    def flush(self) -> None:
        """Write everything buffered to the file now."""
        self._check_open()
        assert self._file is not None
        self._file.flush()
        self._last_flush = self._clock()
        self.flushed = self.written

    @property
    def pending_bytes(self) -> int:
        """Message bytes written since the last flush (not yet on disk)."""
        return self._file.pending_bytes if self._file is not None else 0

    def flush_age(self) -> float:
        """Seconds of the writer's clock since the last flush."""
        return self._clock() - self._last_flush

    def close(self) -> None:
        """Finish the current file and write ``metadata.yaml``; idempotent."""
        if self.closed:
            return
        self._close_file()
        tmp = self.path / "metadata.yaml.tmp"
        info = {"rosbag2_bagfile_information": self._metadata_info()}
        tmp.write_text(yaml.safe_dump(info, sort_keys=False))
        tmp.replace(self.path / "metadata.yaml")
        self.closed = True

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError(f"bag {self.path} is closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # -- metadata ------------------------------------------------------------------------------------
    def _prior_entry(self, name: str, prior: dict) -> dict:
        try:
            digest = message_definition(self.typestore, prior["type"])[1]
        except Exception:  # a type this typestore does not know: rosbags reads the file's schema anyway
            digest = ""
        return _topic_entry(name, prior["type"], prior["qos"], digest, prior["count"])

    def _metadata_info(self, current: _FileInfo | None = None) -> dict:
        """The bag's metadata (``rosbag2_bagfile_information``) over the closed files and ``current``."""
        topics = [
            _topic_entry(t.name, t.msgtype, dump_qos_v9(list(t.qos)), t.digest,
                         self._counts[t.name] + self._prior.get(t.name, {}).get("count", 0))
            for t in self._topics.values()
        ] + [self._prior_entry(name, p) for name, p in self._prior.items() if name not in self._topics]
        return _bag_info(self._closed_files + ([current] if current else []), topics)


def _topic_entry(name: str, msgtype: str, qos: list, digest: str, count: int) -> dict:
    return {"topic_metadata": {"name": name, "type": msgtype, "serialization_format": "cdr",
                               "offered_qos_profiles": qos, "type_description_hash": digest},
            "message_count": count}


def _bag_info(files: list[_FileInfo], topics: list[dict]) -> dict:
    """rosbag2 (version 9) metadata of a bag of ``files`` holding ``topics`` (:func:`_topic_entry`)."""
    counted = [f for f in files if f.count]
    start = min((f.start_ns for f in counted), default=0)
    end = max((f.end_ns for f in counted), default=0)
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [f.path for f in files],
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": topics,
        # chunk compression is the MCAP storage's own (as rosbag2's storage presets): not rosbag2_compression
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": {"writer": "qmacn_ros.bag.BagWriter"},
        "ros_distro": ROS_DISTRO,
    }


def _metadata_record(info: dict) -> dict[str, str]:
    """The ``rosbag2`` record's content: ``serialized_metadata``, the metadata without its top-level key
    (rosbag2_storage's YAML encoding of BagMetadata)."""
    return {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)}


def _widen(value: object) -> object:
    """``value`` with every integer replaced by one of 20 digits (the widest uint64)."""
    if isinstance(value, dict):
        return {k: _widen(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_widen(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool):
        return 10**19
    return value
