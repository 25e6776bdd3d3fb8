"""The rosbags typestore used to write and decode the fleet's bags.

It holds ROS 2 Jazzy's standard types (std_msgs, geometry_msgs, visualization_msgs, ...) that rosbags
ships, plus the ``qmacn_msgs`` interfaces parsed from their ``.msg`` text.  The ``.msg`` files are
looked up in the source tree (``msg_defs/msg``) and then in the ROS prefixes of ``AMENT_PREFIX_PATH``
(``share/qmacn_msgs/msg``, where rosidl installs them).
"""

from __future__ import annotations

import os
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


def message_definition(store: Typestore, msgtype: str) -> tuple[str, str]:
    """(ros2msg definition text with its dependencies, RIHS01 type hash) of ``msgtype``."""
    if msgtype not in store.fielddefs:
        raise KeyError(f"message type {msgtype!r} is not known to the typestore")
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)
