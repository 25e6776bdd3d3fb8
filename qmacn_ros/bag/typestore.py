"""The rosbags typestore used to write and decode the fleet's bags.

It holds ROS 2 Jazzy's standard types (std_msgs, geometry_msgs, visualization_msgs, ...) that rosbags
ships, plus the ``qmacn_msgs`` interfaces parsed from their ``.msg`` text.  The ``.msg`` files are
looked up in the source tree (``msg_defs/msg``) and then in the ROS prefixes of ``AMENT_PREFIX_PATH``
(``share/qmacn_msgs/msg``, where rosidl installs them).

:func:`message_definition` gives a type's schema text as ``ros2 bag record`` (rosbag2 Jazzy's
``LocalMessageDefinitionSource``) writes it: the installed ``.msg`` files verbatim, comments included,
each dependency appended once, depth first in sorted order, after a ``====`` line and ``MSG: pkg/Name``.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

PACKAGE = "qmacn_msgs"
SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def find_msg_dir() -> Path:
    """The folder holding ``qmacn_msgs``'s ``.msg`` files; FileNotFoundError naming where it looked."""
    candidates = [SOURCE_MSG_DIR]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / PACKAGE / "msg")
    for candidate in candidates:
        if any(candidate.glob("*.msg")):
            return candidate
    raise FileNotFoundError(f"no {PACKAGE} .msg files in any of: {', '.join(map(str, candidates))}")


def custom_types(msg_dir: Path | None = None) -> dict:
    """rosbags field definitions of every ``qmacn_msgs/msg/<Name>`` in ``msg_dir``."""
    msg_dir = find_msg_dir() if msg_dir is None else msg_dir
    types: dict = {}
    for path in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{PACKAGE}/msg/{path.stem}"))
    return types


@lru_cache(maxsize=1)
def fleet_typestore() -> Typestore:
    """ROS 2 Jazzy's standard types plus ``qmacn_msgs`` (cached; do not register into it)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(custom_types())
    return store


def normalize_type_name(name: str) -> str:
    """``pkg/Name`` or ``pkg/msg/Name`` → ``pkg/msg/Name`` (the form rosbag2 metadata uses)."""
    parts = name.strip("/").split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg":
        return "/".join(parts)
    raise ValueError(f"message type {name!r}: expected 'pkg/Name' or 'pkg/msg/Name'")


# rosbag2_cpp/src/rosbag2_cpp/message_definitions/local_message_definition_source.cpp (Jazzy)
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
                         "int32", "uint32", "int64", "uint64", "string"})
_DELIMITER = "=" * 80 + "\n"


def _msg_file(package: str, name: str) -> Path | None:
    """The installed ``.msg`` file of ``package/name`` (the ament prefixes, then this Python's prefix)."""
    folders = []
    if package == PACKAGE:
        with contextlib.suppress(FileNotFoundError):
            folders.append(find_msg_dir())
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    folders += [Path(prefix) / "share" / package / "msg" for prefix in prefixes]
    return next((f / f"{name}.msg" for f in folders if (f / f"{name}.msg").is_file()), None)


@lru_cache(maxsize=256)
def rosbag2_full_text(msgtype: str) -> str | None:
    """``msgtype``'s definition as rosbag2 Jazzy stores it (``.msg`` text with comments and every
    dependency), or None when a ``.msg`` file of it or of a dependency is not installed."""
    seen: set[str] = set()

    def append(name: str) -> str:
        package, _, short = name.partition("/")
        file = _msg_file(package, short.rpartition("/")[2])
        if file is None:
            raise FileNotFoundError(name)
        text = file.read_text()
        deps = set()
        for match in _FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type not in _PRIMITIVES:
                deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                text += "\n" + _DELIMITER + f"MSG: {dep}\n" + append(dep)
        return text

    try:
        return append(msgtype)
    except FileNotFoundError:
        return None


@lru_cache(maxsize=256)
def text_type_hash(text: str, msgtype: str) -> str:
    """The RIHS01 hash of ``msgtype`` as the ``ros2msg`` text ``text`` (with dependencies) defines it."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, msgtype))
    return store.hash_rihs01(msgtype)


def message_definition(store: Typestore, msgtype: str) -> tuple[str, str]:
    """(ros2msg definition text with its dependencies, RIHS01 type hash) of ``msgtype``.

    The text is :func:`rosbag2_full_text` when the installed ``.msg`` files define the type as
    ``store`` does (same hash); otherwise (no ``.msg`` files here, or ``store`` holds another version
    of the type, e.g. an older one to re-record an old bag) rosbags' text generated from ``store``,
    which has no comments.
    """
    if msgtype not in store.fielddefs:
        raise KeyError(f"message type {msgtype!r} is not known to the typestore")
    digest = store.hash_rihs01(msgtype)
    text = rosbag2_full_text(msgtype)
    try:
        if text is not None and text_type_hash(text, msgtype) == digest:
            return text, digest
    except Exception:  # rosbags cannot parse the installed text: use its own
        pass
    return store.generate_msgdef(msgtype, ros_version=2)[0], digest
