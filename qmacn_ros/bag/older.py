"""Decoding a message recorded as the bytes of an older definition under today's one.

``qmacn-play`` republishes a bag's raw CDR bytes as today's type, so a bag recorded from that playback
holds today's definition with the bytes of the older one. Where a field was only appended since (its
absent value has a fixed CDR form), those bytes decode as today's message with the field at that value.
Where a field was only renamed (same place, same type), the bytes are the same: read as today's type they
carry it under today's name, and :func:`field` finds it in a message decoded with its file's own (older)
definition under the name it had there.
"""

from __future__ import annotations

from typing import Any

from rosbags.typesys.store import Typestore

# msgtype -> the CDR of the fields appended since bags were first recorded, at their empty value
APPENDED = {
    "qmacn_msgs/msg/EpisodeMetrics": b"\0\0\0\0",  # uint8[] signature (#26), empty: after a uint64, aligned
}

# today's name of a field -> the name it had in bags recorded before (same place, same type)
RENAMED = {
    "env_digest": "profile_digest",  # Observation, Experience, ActorParameters (#24)
}


def field(decoded: Any, name: str, default: Any = None) -> Any:
    """Field ``name`` (today's name) of a message decoded with its own, possibly older, definition."""
    if hasattr(decoded, name):
        return getattr(decoded, name)
    return getattr(decoded, RENAMED.get(name, name), default)


def deserialize(store: Typestore, data: bytes | memoryview, msgtype: str) -> Any:
    """``store.deserialize_cdr``; bytes that end where an appended field begins read with it empty."""
    try:
        return store.deserialize_cdr(data, msgtype)
    except Exception as first:  # rosbags raises assorted errors on short or corrupt CDR
        tail = APPENDED.get(msgtype)
        if tail is None:
            raise
        try:
            return store.deserialize_cdr(bytes(data) + tail, msgtype)
        except Exception:
            raise first from None
